"""A run's life on disk: its directory contract (``layout``), checkpoints, the per-episode
log (``episodes``), the lock against a second trainer (``lock``), pre-emption signals,
numerics settings and provenance. ``layout``, ``episodes``, ``lock``, ``preemption`` and
``signature`` import without torch (``checkpoint``, ``numerics`` and ``provenance`` need it),
so analysis and sweep tools can read runs cheaply."""
