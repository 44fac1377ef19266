"""The ERCI causal module: episodes -> TSCFs -> GFCI PAG -> DAG -> causal strengths.

It knows nothing of RL: it takes action time series with returns (or any table of
variables) and returns factors, graphs and strengths. ``erci.causal.provider`` adapts it
to the replay's strength-provider interface; ERCI/PERCI replay for a training loop of
one's own is :class:`erci.api.CausalReplay` (docs/library.md).

Importing this package (a stage such as ``erci.causal.discovery.gfci``, or
``python -m erci.causal``) imports neither torch nor the replay.
"""

from __future__ import annotations

from erci.config import CausalConfig

__all__ = ["CausalConfig"]
