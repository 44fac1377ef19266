"""Hydra launcher plugins of the ERCI project (Hydra finds plugins only in this namespace)."""
