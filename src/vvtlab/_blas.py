"""One BLAS thread for vvtlab's small dense work (any layer may use it).

Identification solves many tall, skinny least-squares problems and QR
factorizations (hundreds to a few thousand rows, tens of columns) per call.
A threaded BLAS (OpenBLAS, the one numpy and scipy wheels ship) splits each of
them across its threads and spends more time waking and waiting on them than
computing: on a 2-core machine a general-input ``identify`` of the DaISy heat
exchanger at order 6 took 0.27 s wall (0.53 s CPU) with two BLAS threads and
0.053 s with one (``benchmarks/identification_general.py`` prints both).

:func:`one_blas_thread` runs a block or a function with the BLAS limited to one
thread (``threadpoolctl``) and restores the caller's setting afterwards.  The limit
is process-wide (BLAS has no per-thread setting), and OpenBLAS does not reliably
take a new count from a thread other than the main one (measured with OpenBLAS
0.3.31: a worker thread's change was ignored once the main thread had set one), so
the limit is applied in the main thread only; elsewhere (an app callback, a
threaded scheduler) the BLAS is left as it is.  Dask's worker processes already
start with ``OPENBLAS_NUM_THREADS=1``.  Nested uses keep the limit until the
outermost one ends.  ``VVTLAB_BLAS_THREADS=keep`` in the environment (read at
import) leaves the BLAS alone everywhere.
"""

from __future__ import annotations

import functools
import os
import threading
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["one_blas_thread", "one_blas_thread_for_this_process"]

T = TypeVar("T", bound=Callable[..., Any])

_LOCK = threading.Lock()
_STATE: dict[str, Any] = {"depth": 0, "ctx": None, "controller": None}


def _controller() -> Any:
    """The threadpoolctl controller of the BLAS libraries loaded now (made once, after
    numpy and scipy.linalg are imported, so both wheels' OpenBLAS copies are in it);
    None when threadpoolctl is missing."""
    if _STATE["controller"] is None:
        try:
            import scipy.linalg  # noqa: F401  (its BLAS is loaded before the scan)
            from threadpoolctl import ThreadpoolController
        except ImportError:  # pragma: no cover - threadpoolctl is a dependency
            _STATE["controller"] = False
        else:
            _STATE["controller"] = ThreadpoolController()
    return _STATE["controller"] or None


def _enter() -> None:
    if threading.current_thread() is not threading.main_thread():
        return
    with _LOCK:
        _STATE["depth"] += 1
        if _STATE["depth"] == 1:
            c = _controller()
            if c is not None:
                ctx = c.limit(limits=1, user_api="blas")
                ctx.__enter__()
                _STATE["ctx"] = ctx


def _leave() -> None:
    if threading.current_thread() is not threading.main_thread():
        return
    with _LOCK:
        _STATE["depth"] -= 1
        if _STATE["depth"] == 0 and _STATE["ctx"] is not None:
            ctx, _STATE["ctx"] = _STATE["ctx"], None
            ctx.__exit__(None, None, None)


class one_blas_thread:  # lower case: used like a function, as a context manager or decorator
    """Run a block (``with one_blas_thread():``) or a function (``@one_blas_thread()``)
    with the BLAS limited to one thread; see the module text.

    As a context manager it adds no stack frame, so the ``stacklevel`` of warnings issued
    in the block still points at the caller (``identify`` uses it that way).

    Examples
    --------
    >>> import numpy as np
    >>> from vvtlab._blas import one_blas_thread
    >>> with one_blas_thread():
    ...     g = np.ones((500, 4)).T @ np.ones((500, 4))
    >>> float(g[0, 0])
    500.0
    >>> @one_blas_thread()
    ... def gram(a):
    ...     return a.T @ a
    >>> float(gram(np.eye(3)).trace())
    3.0
    """

    def __enter__(self) -> None:
        if not _KEEP:
            _enter()

    def __exit__(self, *exc: object) -> None:
        if not _KEEP:
            _leave()

    def __call__(self, fn: T) -> T:
        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            with self:
                return fn(*args, **kwargs)

        return wrapper  # type: ignore[return-value]


#: ``VVTLAB_BLAS_THREADS=keep`` (read at import): leave the BLAS thread count alone.
_KEEP = os.environ.get("VVTLAB_BLAS_THREADS", "").strip().lower() == "keep"


def one_blas_thread_for_this_process() -> None:
    """Limit the BLAS to one thread for the rest of the process (a server that runs
    identifications in worker threads, where :class:`one_blas_thread` cannot act; call it
    from the main thread before the threads start).  ``VVTLAB_BLAS_THREADS=keep``
    leaves the BLAS alone."""
    if _KEEP or threading.current_thread() is not threading.main_thread():
        return
    c = _controller()
    if c is not None:
        c.limit(limits=1, user_api="blas")  # kept: the context is never exited
