"""Reproduction items of thesis chapter 3 (SPEC §8); registered on import."""

from __future__ import annotations
