"""Sweeps over cells: which cells a sweep still has to run (``filter``) and a sweep's
progress and end-of-sweep summary (``progress``, ``python -m erci.sweep.progress``)."""
