"""Small shared helpers: argument coercion and PBH tests (private)."""

from __future__ import annotations

from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_magnitude, real_array
from vvtlab.design._errors import NotDetectableError, NotStabilizableError

__all__ = [
    "as_matrix",
    "as_psd",
    "check_detectable",
    "check_stabilizable",
    "plant_matrices",
    "signal_labels",
]


def signal_labels(base: str, n: int) -> list[str]:
    """python-control signal names: ``[base]`` for one signal, ``base[i]`` for several
    (so a SISO controller is ``e -> u`` and connects by name in ``control.interconnect``)."""
    return [base] if n == 1 else [f"{base}[{i}]" for i in range(n)]


def plant_matrices(plant: Any, name: str = "plant", *,
                   allow_static: bool = False) -> tuple[NDArray[np.float64], ...]:
    """(A, B, C, D) of a StateSpace / TransferFunction, validated; returns float arrays."""
    if isinstance(plant, control.TransferFunction):
        plant = control.tf2ss(plant)
    if not isinstance(plant, control.StateSpace):
        raise TypeError(f"{name} must be a control.StateSpace or TransferFunction, got "
                        f"{type(plant).__name__}")
    if plant.dt is True:
        raise ValueError(f"{name}: dt must be 0 (continuous) or a sample period in s, got True")
    A, B, C, D = (real_array(x, f"{name}: matrix {k}")
                  for k, x in zip("ABCD", (plant.A, plant.B, plant.C, plant.D), strict=True))
    if A.shape[0] == 0 and not allow_static:
        raise ValueError(f"{name} must have at least one state")
    for label, arr in (("A", A), ("B", B), ("C", C), ("D", D)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name}: matrix {label} contains NaN or Inf")
        check_magnitude(arr, f"{name}: matrix {label}", what="entries")
    return A, B, C, D


def as_matrix(value: ArrayLike, shape: tuple[int, int], name: str) -> NDArray[np.float64]:
    """Coerce to a float matrix of exactly ``shape`` (a (k,) vector is taken as a row if
    shape[0] == 1, a column if shape[1] == 1)."""
    arr = real_array(value, name)
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        arr = arr.reshape(1, -1) if shape[0] == 1 else arr.reshape(-1, 1)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or Inf")
    return arr


def as_psd(value: ArrayLike, size: int, name: str, *, definite: bool) -> NDArray[np.float64]:
    """A symmetric (semi)definite weight of order ``size``.

    A scalar means ``value * I``, a vector of length ``size`` a diagonal matrix.
    """
    arr = real_array(value, name)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(size)
    elif arr.ndim == 1:
        if arr.shape[0] != size:
            raise ValueError(f"{name}: expected a scalar, {size} diagonal entries or a "
                             f"{size}x{size} matrix, got {arr.shape[0]} entries")
        arr = np.diag(arr)
    if arr.shape != (size, size):
        raise ValueError(f"{name} must be {size}x{size}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or Inf")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-14 * max(1.0, np.abs(arr).max())):
        raise ValueError(f"{name} must be symmetric")
    arr = 0.5 * (arr + arr.T)
    ev = np.linalg.eigvalsh(arr) if size else np.zeros(0)
    scale = max(1.0, float(np.abs(ev).max())) if size else 1.0
    if definite and size and ev.min() <= 1e-14 * scale:
        raise ValueError(f"{name} must be positive definite, smallest eigenvalue {ev.min():.3g}")
    if size and ev.min() < -1e-12 * scale:
        raise ValueError(f"{name} must be positive semidefinite, smallest eigenvalue "
                         f"{ev.min():.3g}")
    return arr


def _bad_modes(A: NDArray[np.float64], discrete: bool, margin: float) -> NDArray[np.complex128]:
    ev = np.asarray(np.linalg.eigvals(A), dtype=complex)
    if discrete:
        return ev[np.abs(ev) >= 1.0 - margin]
    return ev[ev.real >= -margin]


def check_stabilizable(A: NDArray[np.float64], B: NDArray[np.float64], *, discrete: bool,
                       what: str, margin: float = 1e-9) -> None:
    """PBH test: raise :class:`NotStabilizableError` if an unstable or marginal mode of A is
    not reachable from B (``rank [A - lam I, B] < n``)."""
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(A, 2)), float(np.linalg.norm(B, 2)) if B.size else 0.0)
    for lam in _bad_modes(A, discrete, margin):
        mat = np.hstack([A - lam * np.eye(n), B])
        sv = np.linalg.svd(mat, compute_uv=False)
        if sv[-1] <= 1e-10 * scale:
            raise NotStabilizableError(
                f"{what} is not stabilizable: mode {complex(lam):.6g} "
                f"({'|z|' if discrete else 'Re s'} not stable) cannot be moved")


def check_detectable(A: NDArray[np.float64], C: NDArray[np.float64], *, discrete: bool,
                     what: str, margin: float = 1e-9) -> None:
    """PBH test on the dual: raise :class:`NotDetectableError` if an unstable or marginal
    mode of A is unobservable from C."""
    try:
        check_stabilizable(A.T, C.T, discrete=discrete, what=what, margin=margin)
    except NotStabilizableError as exc:
        raise NotDetectableError(str(exc).replace("not stabilizable", "not detectable")
                                 .replace("cannot be moved", "is not observed")) from None
