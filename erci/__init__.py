"""ERCI reproduction."""
