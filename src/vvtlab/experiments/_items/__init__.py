"""Reproduction items; each module registers its items on import."""
