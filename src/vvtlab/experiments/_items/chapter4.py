"""Reproduction items of thesis chapter 4 (SPEC §8); registered on import."""

from __future__ import annotations
