"""Generic argument checks shared by every layer (numbers, arrays, sizes, messages).

One place for the checks that used to be copied inline: each raises a
``TypeError`` for a wrong type (a float where an integer is expected, a string
where a number is) and a ``ValueError`` for a wrong value (out of range, NaN,
a wrong shape, a choice not offered), with a one-line message that names the
argument and says what was expected (docs/conventions.md, "Errors").  The
``name`` argument carries the ``function: argument`` prefix
(``check_integer(order, "prbs: order", lo=2, hi=20)``).  ``numpy`` scalars are
numbers; ``bool`` is not; complex values are refused rather than silently cast
to real.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from numbers import Integral, Real
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "MAX_MAGNITUDE",
    "MAX_MESSAGE",
    "MAX_SAMPLES",
    "check_bool",
    "check_choice",
    "check_integer",
    "check_magnitude",
    "check_number",
    "check_positive",
    "check_real",
    "check_samples",
    "check_signal",
    "is_discrete",
    "one_line",
    "real_array",
    "renamed_argument",
]

_T = TypeVar("_T")

#: Longest error message vvtlab prints (characters); longer ones are cut with "...".
MAX_MESSAGE = 400
#: Largest number of samples (ticks, PRBS samples, ...) one request may ask for:
#: 5e7 float64 samples is 400 MB per channel.
MAX_SAMPLES = 50_000_000
#: Largest magnitude of a signal value, gain or model coefficient vvtlab computes with
#: (and ``1 / MAX_MAGNITUDE`` the smallest non-zero gain a design can act through).
#: The numerics multiply two such values (covariances ``u y``, Gram matrices in an SVD,
#: ``B R^-1 B^T`` in a Riccati equation, a gain times an error): ``1e150**2 = 1e300``
#: stays below float's largest 1.8e308 even summed over ``MAX_SAMPLES`` = 5e7 terms
#: (5e307), and ``1e-150**2 = 1e-300`` above its smallest normal number 2.2e-308.
MAX_MAGNITUDE = 1e150
#: Integers beyond this cannot be converted to a float (``float(10**400)`` overflows).
_FLOAT_MAX = float(np.finfo(np.float64).max)


def _int_in_float_range(value: Any, name: str) -> None:
    """Refuse an integer too large for a float, before any conversion (no OverflowError)."""
    if isinstance(value, Integral) and not isinstance(value, bool | np.bool_) \
            and abs(int(value)) > _FLOAT_MAX:
        digits = len(str(abs(int(value)))) if abs(int(value)) < 10**4000 else "over 4000"
        raise ValueError(f"{name} must be a finite number, got an integer of {digits} digits "
                         f"(beyond float's range, |x| <= {_FLOAT_MAX:.3g})")


def one_line(text: object, limit: int = MAX_MESSAGE) -> str:
    """``text`` on one line (whitespace runs collapsed), at most ``limit`` characters."""
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[: max(limit - 3, 0)] + "..."


def check_number(value: Any, name: str, *, lo: float | None = None, hi: float | None = None,
                 lo_open: bool = False, what: str = "a number") -> float:
    """A finite real number (numpy scalars accepted, bool and complex refused) in range.

    Examples
    --------
    >>> check_number(np.float32(2), "kappa", lo=0, lo_open=True)
    2.0
    >>> check_number(float("nan"), "--start")
    Traceback (most recent call last):
    ...
    ValueError: --start must be a finite number, got nan
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, Real):
        if isinstance(value, complex | np.complexfloating):
            raise ValueError(f"{name} must be a real number, got the complex {value!r}")
        raise TypeError(f"{name} must be {what}, got {type(value).__name__} {one_line(value, 60)}")
    _int_in_float_range(value, name)
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    low_bad = lo is not None and (v <= lo if lo_open else v < lo)
    if low_bad or (hi is not None and v > hi):
        rng = _range_text(lo, hi, lo_open)
        raise ValueError(f"{name} must be {what} {rng}, got {value!r}")
    return v


def check_real(value: Any, name: str) -> float:
    """A real number, NaN and infinities allowed (a measurement that may be missing);
    bool and complex refused (``TypeError``).

    Examples
    --------
    >>> check_real(np.float32(0.5), "Claim: vvtlab")
    0.5
    >>> check_real(float("nan"), "Claim: vvtlab")
    nan
    >>> check_real(True, "Claim: vvtlab")
    Traceback (most recent call last):
    ...
    TypeError: Claim: vvtlab must be a real number, got bool True
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, Real):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__} "
                        f"{one_line(value, 60)}")
    _int_in_float_range(value, name)
    return float(value)


def _range_text(lo: float | None, hi: float | None, lo_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    return f"<= {hi:g}"


def check_integer(value: Any, name: str, *, lo: int | None = None,
                  hi: int | None = None) -> int:
    """An integer (numpy integers accepted; bool, 2.7 and 1e400 refused) in ``[lo, hi]``.

    Examples
    --------
    >>> check_integer(np.int64(3), "n", lo=0)
    3
    >>> check_integer(2.7, "n")
    Traceback (most recent call last):
    ...
    TypeError: n must be an integer, got float 2.7
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, Integral):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} "
                        f"{one_line(value, 60)}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        bounds = (f"in {lo}..{hi}" if lo is not None and hi is not None
                  else f">= {lo}" if lo is not None else f"<= {hi}")
        raise ValueError(f"{name} must be an integer {bounds}, got {v}")
    return v


def check_samples(count: float, name: str, detail: str, *, limit: int = MAX_SAMPLES) -> int:
    """Refuse a request for more than ``limit`` samples, saying how large it was.

    ``detail`` says where the count comes from (``"duration 1e9 s at dt 0.005 s"``).

    Examples
    --------
    >>> check_samples(1e9 / 0.005, "simulate", "duration 1e9 s at dt 0.005 s")
    Traceback (most recent call last):
    ...
    ValueError: simulate: duration 1e9 s at dt 0.005 s is 2e+11 samples; the limit is 5e+07
    """
    if isinstance(count, Integral) and not isinstance(count, bool) and count > limit:
        count = float("inf") if count > _FLOAT_MAX else float(count)  # no OverflowError
    if not np.isfinite(count) or count > limit:
        raise ValueError(f"{name}: {detail} is {count:.3g} samples; the limit is {limit:.3g}")
    return int(count)


def real_array(values: Any, name: str) -> NDArray[np.float64]:
    """``values`` as a float64 array; complex data is refused, not cast to its real part.

    Examples
    --------
    >>> real_array([1, 2], "u").dtype
    dtype('float64')
    >>> real_array([1 + 2j], "u")
    Traceback (most recent call last):
    ...
    ValueError: u must be real, got complex values
    """
    arr = np.asarray(values)
    if arr.dtype.kind == "c":
        raise ValueError(f"{name} must be real, got complex values")
    if arr.dtype.kind == "O":
        if any(isinstance(v, complex | np.complexfloating) for v in arr.ravel()[:1000]):
            raise ValueError(f"{name} must be real, got complex values")
    try:
        return np.asarray(arr, dtype=np.float64)
    except OverflowError:  # a Python integer beyond float's range (10**400)
        raise ValueError(f"{name} holds an integer beyond float's range (|x| <= "
                         f"{_FLOAT_MAX:.3g})") from None
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers ({one_line(exc, 80)})") from None


def check_magnitude(values: Any, name: str, *, limit: float = MAX_MAGNITUDE,
                    what: str = "values") -> NDArray[np.float64]:
    """Refuse finite values beyond ``limit`` in magnitude (an absurd scale), naming the largest.

    ``values`` is checked as it is (real, finite: :func:`real_array`); the
    limit's reason is that of :data:`MAX_MAGNITUDE`.

    Examples
    --------
    >>> check_magnitude([1.0, -2.0], "identify: y").tolist()
    [1.0, -2.0]
    >>> check_magnitude([1.0, 3e300], "identify: y")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: identify: y is out of range: |values| up to 3e+300 (at index 1), ...
    """
    arr = real_array(values, name)
    if arr.size:
        mag = np.abs(arr)
        k = int(np.argmax(np.where(np.isfinite(mag), mag, -1.0)))
        big = float(mag.ravel()[k])
        if big > limit:
            where = np.unravel_index(k, arr.shape) if arr.ndim > 1 else (k,)
            at = ", ".join(str(int(i)) for i in where)
            raise ValueError(f"{name} is out of range: |{what}| up to {big:.3g} (at index {at}), "
                             f"vvtlab computes with |{what}| <= {limit:.3g} (products of two "
                             "values must stay in float range); rescale the units")
    return arr


def check_positive(value: Any, name: str, *, what: str = "a number") -> float:
    """A finite real number ``> 0`` (a sample period, a duration, a time constant).

    Examples
    --------
    >>> check_positive(0.005, "time_grid: dt")
    0.005
    >>> check_positive(0, "time_grid: dt")
    Traceback (most recent call last):
    ...
    ValueError: time_grid: dt must be a number > 0, got 0
    """
    return check_number(value, name, lo=0.0, lo_open=True, what=what)


def check_bool(value: Any, name: str) -> bool:
    """``True`` or ``False`` (``numpy.bool_`` accepted; 0, 1 and ``"yes"`` refused).

    Examples
    --------
    >>> check_bool(1, "identify: feedthrough")
    Traceback (most recent call last):
    ...
    TypeError: identify: feedthrough must be True or False, got int 1
    """
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be True or False, got {type(value).__name__} "
                        f"{one_line(value, 60)}")
    return bool(value)


def check_choice(value: _T, name: str, allowed: Iterable[object]) -> _T:
    """One of ``allowed`` (a ``Literal`` option checked at run time), else ``ValueError``.

    Examples
    --------
    >>> check_choice("zoh", "discretize: method", ("tustin", "zoh"))
    'zoh'
    >>> check_choice("euler", "discretize: method", ("tustin", "zoh"))
    Traceback (most recent call last):
    ...
    ValueError: discretize: method must be one of 'tustin', 'zoh', got 'euler'
    """
    options = tuple(allowed)
    try:
        ok = value in options
    except TypeError:  # an unhashable / incomparable value is simply not one of them
        ok = False
    if not ok:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, options))}, got "
                         f"{one_line(repr(value), 80)}")
    return value


def check_signal(values: Any, name: str, *, ndim: tuple[int, ...] = (1, 2),
                 min_samples: int = 1) -> NDArray[np.float64]:
    """A real, finite signal as float64, time along axis 0, of rank in ``ndim``.

    Examples
    --------
    >>> check_signal([0.0, 1.0], "steps: levels").shape
    (2,)
    >>> check_signal([[0.0, float("nan")]], "compare: y")
    Traceback (most recent call last):
    ...
    ValueError: compare: y contains NaN or Inf (first at sample 0)
    """
    arr = real_array(values, name)
    if arr.ndim not in ndim:
        shapes = " or ".join({1: "(N,)", 2: "(N, channels)"}.get(k, f"{k}-D") for k in ndim)
        raise ValueError(f"{name} must have shape {shapes}, got shape {arr.shape}")
    if arr.ndim and arr.shape[0] < min_samples:
        raise ValueError(f"{name} must have at least {min_samples} sample(s), got "
                         f"{arr.shape[0]}")
    finite = np.isfinite(arr)
    if not np.all(finite):
        bad = int(np.argmax(~finite.reshape(finite.shape[0], -1).all(axis=1))) if arr.ndim else 0
        raise ValueError(f"{name} contains NaN or Inf (first at sample {bad})")
    return arr


def is_discrete(sys: Any) -> bool:
    """True for a discrete-time python-control model with a sample period (``dt > 0``).

    Continuous models (``dt = 0``) and unspecified time bases (``dt=None``) are not;
    ``dt=True`` (discrete without a period) is not either: the callers refuse it with
    their own message.

    Examples
    --------
    >>> import control
    >>> is_discrete(control.ss([], [], [], [[1.0]], 0.005)), is_discrete(control.tf(1, [1, 1]))
    (True, False)
    """
    dt = getattr(sys, "dt", None)
    return dt is not None and not isinstance(dt, bool) and float(dt) > 0


def renamed_argument(value: Any, old_value: Any, name: str, old_name: str, *,
                     default: Any = None, required: bool = False, why: str = "") -> Any:
    """The value of an argument that was renamed ``old_name`` -> ``name``.

    ``name`` may carry the ``function: `` prefix.  The old keyword still works and warns
    (``DeprecationWarning``, at the caller of the public function); both at once is a
    ``TypeError``, and so is neither when ``required``.

    Examples
    --------
    >>> renamed_argument(10, None, "identify: q", "markov")
    10
    """
    func, _, arg = name.rpartition(": ")
    where = f"{func}: " if func else ""
    if old_value is None:
        if value is None and required:
            raise TypeError(f"{where}{arg} is required")
        return default if value is None else value
    if value is not None:
        raise TypeError(f"{where}give {arg}, not both {arg} and its deprecated name {old_name}")
    warnings.warn(f"{where}{old_name}= is deprecated, pass {arg}={' (' + why + ')' if why else ''}",
                  DeprecationWarning, stacklevel=3)
    return old_value
