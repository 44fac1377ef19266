"""Adapters that plug ERCI's replay into other RL libraries (each behind its optional extra)."""
