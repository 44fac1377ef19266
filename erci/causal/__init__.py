"""The ERCI causal module: episodes -> TSCFs -> GFCI PAG -> DAG -> causal strengths.

It knows nothing of RL: it takes action time series with returns (or any table of
variables) and returns factors, graphs and strengths. ``erci.causal.provider`` adapts it
to the replay's strength-provider interface and holds :class:`CausalReplay`, ERCI/PERCI
replay for a training loop of your own (docs/library.md)::

    from erci.causal import CausalConfig, CausalReplay

The names below are imported on first use, so that importing a stage of the module
(``erci.causal.discovery.gfci``, ``python -m erci.causal``) does not import torch and the replay.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from erci.causal.provider import CausalProvider, CausalReplay, refresh_capacity
    from erci.config import CausalConfig

__all__ = ["CausalConfig", "CausalProvider", "CausalReplay", "refresh_capacity"]
_HOMES = {"CausalConfig": "erci.config", "CausalProvider": "erci.causal.provider",
          "CausalReplay": "erci.causal.provider", "refresh_capacity": "erci.causal.provider"}


def __getattr__(name: str) -> Any:
    """Import a public name from its module the first time it is asked for (PEP 562)."""
    if name not in _HOMES:
        raise AttributeError(f"module 'erci.causal' has no attribute {name!r}")
    value = getattr(importlib.import_module(_HOMES[name]), name)
    globals()[name] = value
    return value
