"""Bundled robot descriptions, each built from a parameter set (JSON)."""
