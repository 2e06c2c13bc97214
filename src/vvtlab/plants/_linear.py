"""LTI plant wrapper: any python-control LTI model whose input is the command.

Continuous models are integrated exactly over arbitrary intervals with a held
input (matrix exponential of the augmented matrix, cached per interval
length); discrete models advance one step at each multiple of their own sample
period and hold their output in between.
"""

from __future__ import annotations

from collections.abc import Sequence

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from vvtlab._kernels import affine_kernel, dot_kernel
from vvtlab._validate import check_magnitude

__all__ = ["LinearPlant"]

_CACHE_MAX = 4096
def _limits(value: tuple[ArrayLike, ArrayLike] | None, m: int,
            name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if value is None:
        return np.full(m, -np.inf), np.full(m, np.inf)
    try:
        lo_in, hi_in = value
    except (TypeError, ValueError):
        raise ValueError(f"{name}: input_limits must be a pair (low, high), got {value!r}") \
            from None
    lo = np.broadcast_to(np.asarray(lo_in, dtype=float), (m,)).copy()
    hi = np.broadcast_to(np.asarray(hi_in, dtype=float), (m,)).copy()
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
        raise ValueError(f"{name}: input_limits must satisfy low <= high, got {value!r}")
    return lo, hi


class LinearPlant:
    """A python-control LTI model as a :class:`~vvtlab.plants.Plant`.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Model from the command (``m`` inputs) to the cam phase (``p`` outputs,
        °CA).  Continuous (``dt == 0``) or discrete (``dt > 0``, or
        ``dt is True`` which is not allowed here: the sample period must be
        known).
    input_limits : (low, high), optional
        Command saturation applied by the simulator, each broadcastable to
        ``(m,)``.  Default: no saturation.
    phase_limits : (low, high), optional
        Mechanical stops: the reported phase is clipped to this range (the
        linear state is not, so this is only a measurement clip; nonlinear
        plants model real stops).  Default: none.
    name : str
        Used in error messages and metadata.

    Raises
    ------
    TypeError
        If ``sys`` is not a python-control LTI model.
    ValueError
        If its sample period is unspecified (``dt=True``).

    Notes
    -----
    Continuous model ``x' = A x + B u``, ``y = C x + D u`` with ``u`` held
    over ``[t0, t1]``, ``h = t1 - t0``::

        expm([[A, B], [0, 0]] h) = [[Phi, Gamma], [0, I]],
        x(t1) = Phi x(t0) + Gamma u,

    exact to rounding.  ``(Phi, Gamma)`` are cached per interval length
    (rounded to 1e-12 s), so a constant-speed run computes only a handful.
    The output includes the feedthrough of the command currently held,
    ``y = C x + D u_held``.

    A discrete model with period ``T`` updates ``x[k+1] = A x[k] + B u[k]``
    at ``t = (k+1) T``, where ``u[k]`` is the command held just after
    ``t = k T`` (a sampler at the plant's own rate); between updates the
    output ``C x[k] + D u[k]`` is held.

    Examples
    --------
    >>> import control
    >>> p = LinearPlant(control.tf([1.0], [0.3, 1.0]))
    >>> p.reset(rng=np.random.default_rng(0), rpm=1500.0)
    >>> p.advance(np.array([1.0]), 0.0, 10.0, 1500.0)
    >>> round(float(p.phase()[0]), 6)
    1.0
    """

    def __init__(self, sys: control.StateSpace | control.TransferFunction, *,
                 input_limits: tuple[ArrayLike, ArrayLike] | None = None,
                 phase_limits: tuple[ArrayLike, ArrayLike] | None = None,
                 name: str = "linear") -> None:
        if not isinstance(sys, control.StateSpace | control.TransferFunction):
            raise TypeError("LinearPlant: sys must be a control.StateSpace or "
                            f"control.TransferFunction, got {type(sys).__name__}")
        if sys.dt is True:
            raise ValueError("LinearPlant: sys is discrete with an unspecified sample "
                             "period (dt=True); give it a numeric dt in seconds")
        ss = control.ss(sys)
        self.name = name
        self.sys = ss
        self.A = np.asarray(ss.A, dtype=float)
        self.B = np.asarray(ss.B, dtype=float)
        self.C = np.asarray(ss.C, dtype=float)
        self.D = np.asarray(ss.D, dtype=float)
        for k in "ABCD":
            check_magnitude(getattr(self, k), f"LinearPlant: matrix {k}", what="entries")
        self.n_states = int(self.A.shape[0])
        self.n_inputs = int(self.B.shape[1])
        self.n_outputs = int(self.C.shape[0])
        self.dt = float(ss.dt or 0.0)
        self.input_limits = _limits(input_limits, self.n_inputs, "LinearPlant")
        self._phase_limits = (None if phase_limits is None
                              else _limits(phase_limits, self.n_outputs, "LinearPlant"))
        self._cache: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        # small continuous single-input single-output models run on Python floats:
        # numpy's per-call overhead dominates for 1..8 states
        self._small = (self.n_inputs == 1 and self.n_outputs == 1
                       and self.n_states <= 8 and self._phase_limits is None)
        self._scache: dict[int, tuple[tuple[float, ...], tuple[float, ...]]] = {}
        self._kernel = affine_kernel(self.n_states)
        self._ab = (tuple(float(a) for a in self.A.ravel()),
                    tuple(float(b) for b in self.B[:, 0]) if self.n_inputs else ())
        self._c = [float(v) for v in self.C.ravel()] if self._small else []
        self._d = float(self.D[0, 0]) if self._small else 0.0
        self._xs: list[float] = [0.0] * self.n_states
        self._us = 0.0
        self._cd = (tuple(self._c), (self._d,))
        self._out = dot_kernel(self.n_states)
        self._x = np.zeros(self.n_states)
        self._u = np.zeros(self.n_inputs)
        self._k = 0
        self._latched = False

    @property
    def x(self) -> NDArray[np.float64]:
        """Current state, shape ``(n_states,)``."""
        return np.array(self._xs) if self._small else self._x

    @x.setter
    def x(self, value: NDArray[np.float64]) -> None:
        v = np.asarray(value, dtype=float).reshape(self.n_states)
        self._x = v.copy()
        self._xs = [float(a) for a in v]

    def state(self) -> NDArray[np.float64]:
        """Copy of the current state (recorded by ``simulate(record_states=True)``)."""
        return np.array(self.x, dtype=float)

    # -- helpers ---------------------------------------------------------------
    def _propagator(self, h: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        key = round(h * 1e12)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        n, m = self.n_states, self.n_inputs
        aug = np.zeros((n + m, n + m))
        aug[:n, :n] = self.A * h
        aug[:n, n:] = self.B * h
        e = scipy.linalg.expm(aug)
        val = (np.ascontiguousarray(e[:n, :n]), np.ascontiguousarray(e[:n, n:]))
        if len(self._cache) >= _CACHE_MAX:
            self._cache.clear()
        self._cache[key] = val
        return val

    def _small_propagator(self, h: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(Phi, Gamma)`` of an interval ``h`` as float tuples (the float path's cache)."""
        key = round(h * 1e12)
        hit = self._scache.get(key)
        if hit is None:
            phi, gam = self._propagator(h)
            hit = (tuple(float(a) for a in phi.ravel()), tuple(float(g) for g in gam[:, 0]))
            if len(self._scache) >= _CACHE_MAX:
                self._scache.clear()
            self._scache[key] = hit
        return hit

    def propagator_table(self, lengths: NDArray[np.float64]
                         ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
        """The propagators ``advance`` uses over the intervals ``lengths`` (s, > 0), for
        the compiled engine of :mod:`vvtlab.simulation`: ``(index, Phi, Gamma)`` with
        ``Phi[index[i]]`` (``(K, n, n)``) and ``Gamma[index[i]]`` (``(K, n, m)``) the
        very floats ``advance(u, t, t + lengths[i], rpm)`` would apply (its caches,
        keyed by the length rounded to 1e-12 s, are read and filled the same way)."""
        h = np.asarray(lengths, dtype=float)
        n, m = self.n_states, self.n_inputs
        if h.size == 0:
            return (np.zeros(0, dtype=np.int64), np.zeros((0, n, n)), np.zeros((0, n, m)))
        keys = np.rint(h * 1e12).astype(np.int64)         # round(h * 1e12): half to even
        _, first, index = np.unique(keys, return_index=True, return_inverse=True)
        phis = np.empty((first.size, n, n))
        gams = np.empty((first.size, n, m))
        for j, i in enumerate(first):
            if self._small:
                sp, sg = self._small_propagator(float(h[i]))
                phis[j] = np.reshape(sp, (n, n))
                gams[j] = np.reshape(sg, (n, m))
            else:
                phis[j], gams[j] = self._propagator(float(h[i]))
        return index.astype(np.int64).reshape(-1), phis, gams

    def kernel_state(self) -> dict[str, object]:
        """The plant as the compiled engine runs it: matrices, output clip, state ``x``,
        held command ``uh``, discrete step counter ``k`` and latch flag."""
        clip = self._phase_limits is not None
        lim = self._phase_limits or (np.zeros(self.n_outputs), np.zeros(self.n_outputs))
        uh = np.array([self._us]) if self._small else np.array(self._u, dtype=float)
        return {"discrete": self.dt > 0.0, "T": self.dt, "A": self.A, "B": self.B,
                "C": self.C, "D": self.D, "clip": clip, "ylo": lim[0], "yhi": lim[1],
                "x": np.array(self.x, dtype=float), "uh": uh.reshape(self.n_inputs),
                "k": self._k, "latched": self._latched}

    def set_kernel_state(self, x: NDArray[np.float64], uh: NDArray[np.float64], k: int,
                         latched: bool) -> None:
        """Take back the state after a compiled run (see :meth:`kernel_state`)."""
        self.x = x
        self._u = np.array(uh, dtype=float)
        self._us = float(uh[0]) if self.n_inputs else 0.0
        self._k, self._latched = int(k), bool(latched)

    def equilibrium(self, phase: Sequence[float] | NDArray[np.float64]
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """State and constant command ``(x, u)`` at which the output rests at ``phase``.

        Raises
        ------
        ValueError
            If there is no unique equilibrium (not square, or a singular
            ``[A B; C D]``, e.g. a zero at s = 0).  An integrating model rests at
            any phase with zero command.
        """
        y = np.asarray(phase, dtype=float).reshape(self.n_outputs)
        n, m, p = self.n_states, self.n_inputs, self.n_outputs
        if m != p:
            raise ValueError(f"{self.name}: phase: an initial phase needs as many inputs as "
                             f"outputs, got {m} inputs and {p} outputs")
        eye = np.eye(n)
        a = (self.A - eye) if self.dt > 0 else self.A
        # [a B; C D] [x; u] = [0; y]
        big = np.block([[a, self.B], [self.C, self.D]])
        rhs = np.concatenate([np.zeros(n), y])
        if np.linalg.matrix_rank(big) < n + m:
            raise ValueError(f"{self.name}: phase: no unique equilibrium for the initial phase "
                             "(singular DC gain, e.g. a zero at s = 0)")
        sol = np.linalg.solve(big, rhs)
        return sol[:n], sol[n:]

    # -- Plant protocol --------------------------------------------------------
    def reset(self, *, rng: np.random.Generator, rpm: float,
              phase: NDArray[np.float64] | None = None) -> None:
        """Start at rest (``x = 0``), or at the equilibrium giving ``phase``."""
        del rng, rpm  # a linear model is deterministic and speed-independent
        if phase is None:
            self.x = np.zeros(self.n_states)
            self._u = np.zeros(self.n_inputs)
        else:
            self.x, self._u = self.equilibrium(phase)
        self._us = float(self._u[0]) if self.n_inputs else 0.0
        self._k = 0
        self._latched = False

    def advance(self, u: NDArray[np.float64], t0: float, t1: float, rpm: float) -> None:
        """Advance from ``t0`` to ``t1`` (s) with command ``u`` held."""
        h = t1 - t0
        if h < 0:
            raise ValueError(f"{self.name}: advance: t1 must be >= t0, got {t0} -> {t1}")
        if self._small and self.dt > 0.0:
            uu = float(u[0])
            T = self.dt
            tol = 1e-9 * T
            if not self._latched and t0 >= self._k * T - tol:
                self._us = uu
                self._latched = True
            while t1 >= (self._k + 1) * T - tol:
                self._xs = self._kernel(self._ab[0], self._ab[1], self._xs, self._us)
                self._k += 1
                self._latched = False
                if t1 > self._k * T + tol:
                    self._us = uu
                    self._latched = True
            return
        if self._small:
            uu = float(u[0])
            if h > 0:
                hit = self._small_propagator(h)
                self._xs = self._kernel(hit[0], hit[1], self._xs, uu)
            self._us = uu
            return
        if self.dt == 0.0:
            if h > 0:
                phi, gam = self._propagator(h)
                self._x = phi @ self._x + gam @ u
            self._u = u
            return
        # discrete plant: sample the command at its own step boundaries
        T = self.dt
        tol = 1e-9 * T
        if not self._latched and t0 >= self._k * T - tol:
            self._u = np.array(u, dtype=float)
            self._latched = True
        while t1 >= (self._k + 1) * T - tol:
            self._x = self.A @ self._x + self.B @ self._u
            self._k += 1
            self._latched = False
            if t1 > self._k * T + tol:
                self._u = np.array(u, dtype=float)
                self._latched = True

    def phase(self) -> NDArray[np.float64]:
        """Output ``C x + D u_held`` (°CA), clipped to ``phase_limits`` if given."""
        if self._small:
            return np.array([self._out(self._cd, self._xs, self._us)])
        y = self.C @ self._x + self.D @ self._u
        if self._phase_limits is not None:
            y = np.clip(y, self._phase_limits[0], self._phase_limits[1])
        return y
