"""A run's life on disk: its directory contract (``layout``), checkpoints, the per-episode
log (``episodes``), the lock against a second trainer (``lock``), pre-emption signals,
numerics settings and provenance. Everything here but ``checkpoint`` and ``provenance``
imports without torch, so analysis and sweep tools can read runs cheaply."""
