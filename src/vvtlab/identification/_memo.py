"""The last few results of a costly step, remembered by a digest of its array inputs.

One home for the identification's small memos: the Hankel factorization of a Markov
estimate (:mod:`._cover`, shared by the candidate orders), the FIR regressor and its Gram
factor of the validation (:mod:`._evidence`, shared by a model, its rival and a sweep's
points) and the predictor gain of a start (:mod:`._pem`).  A hit returns the very
object stored (the same floats as recomputing: the same computation), so a caller
stores what must not change read-only or hands out copies.
"""

from __future__ import annotations

import hashlib
import threading
from typing import Generic, TypeVar

import numpy as np

__all__: list[str] = []

V = TypeVar("V")


def digest(*parts: object) -> bytes:
    """A key for arrays (shape, dtype and bytes) and small hashable values (their repr)."""
    h = hashlib.blake2b()
    for x in parts:
        if isinstance(x, np.ndarray):
            a = np.ascontiguousarray(x)
            h.update(repr((a.shape, a.dtype.str)).encode())
            h.update(a.tobytes())
        else:
            h.update(repr(x).encode())
        h.update(b"\0")
    return h.digest()


class Recent(Generic[V]):
    """At most ``size`` entries, the oldest dropped first; safe across threads."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._items: dict[bytes, V] = {}
        self._lock = threading.Lock()

    def get(self, key: bytes) -> V | None:
        with self._lock:
            return self._items.get(key)

    def put(self, key: bytes, value: V) -> None:
        with self._lock:
            while len(self._items) >= self.size:
                self._items.pop(next(iter(self._items)))
            self._items[key] = value

    def clear(self) -> None:
        with self._lock:
            self._items.clear()

    def __len__(self) -> int:
        return len(self._items)

    def values(self) -> list[V]:
        with self._lock:
            return list(self._items.values())
