"""The public replay API: ERCI/PERCI replay for a training loop of one's own, and the one
builder of every run's replay (docs/library.md)::

    from erci.api import CausalConfig, CausalReplay

It composes replay/ and causal/, so it sits above both; ``erci.integrations`` (the SB3
buffer) builds on it.
"""

from __future__ import annotations

from erci.api.replay import (
    CausalReplay,
    ProviderFactory,
    Replay,
    build_replay,
    never_fills,
    refresh_capacity,
)
from erci.config import BufferConfig, CausalConfig

__all__ = ["BufferConfig", "CausalConfig", "CausalReplay", "ProviderFactory", "Replay", "build_replay",
           "never_fills", "refresh_capacity"]
