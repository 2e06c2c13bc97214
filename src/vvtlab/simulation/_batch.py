"""Many linear loops of one structure simulated together (issue 14 point 6).

:func:`simulate_batch` runs the tick loop of :func:`vvtlab.simulate` once for a
batch of discrete LTI plants and LTI controllers that share their sizes (a Monte
Carlo over plant parameters, a grid of controller gains): every quantity of the
loop is a ``(B,)`` array, one entry per loop, and each tick is a few dozen numpy
operations whatever ``B`` is.  The matrix products are summed term by term in the
order of the single-loop float path (``dot_kernel`` / ``affine_kernel``), so a
single-channel loop of up to 8 plant states gives the same floats as
:func:`vvtlab.simulate`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_integer, check_number, check_samples
from vvtlab.plants import LinearPlant
from vvtlab.signals import parse_reference
from vvtlab.simulation._compiled import (
    ENGINES,
    Engine,
    EngineUnavailableError,
    compiled_available,
    kernels,
)
from vvtlab.simulation._controller import LinearController
from vvtlab.simulation._loop import Sensor
from vvtlab.simulation._simulate import (
    _TIMINGS,
    MAX_TICKS,
    ControllerLike,
    ReferenceLike,
    SimulationResult,
    SpeedLike,
    Timing,
    _controller_for,
    _event_times,
    _first_rpm,
    _reference_channel,
    _sensor_of,
    _signal_on_grid,
    _speed,
)

__all__ = ["BatchResult", "simulate_batch"]

_F = NDArray[np.float64]
#: Largest batch simulate_batch accepts (loops).
MAX_BATCH = 100_000
#: Largest loops x ticks of one batch: six float64 buffers of 2e7 are ~1 GB.
MAX_BATCH_SAMPLES = 20_000_000


@dataclass(frozen=True)
class BatchResult:
    """Outcome of :func:`simulate_batch`: ``B`` loops on one tick grid.

    Per-loop signals keep time on axis 0 and the loop on axis 1 (``(N, B)``
    for one channel, ``(N, B, ch)`` otherwise; events ``(K, B)`` /
    ``(K, B, ch)``); :meth:`result` gives loop ``i`` as a
    :class:`SimulationResult`.  Fields mean what they mean there.

    Attributes
    ----------
    time, reference, rpm, event_times, event_tick
        Shared by every loop (the reference is ``(N,)`` or ``(N, p)``).
    command, measured, phase, controller_output : ndarray
    event_measured, event_phase : ndarray
    dt, events_per_cycle, quantization, timing
        The run's settings.
    metadata : mapping
        Shared description (controller adaptation, timing, ...).
    """

    time: _F
    reference: _F
    rpm: _F
    command: _F
    measured: _F
    phase: _F
    controller_output: _F
    event_times: _F
    event_measured: _F
    event_phase: _F
    event_tick: NDArray[np.int64]
    dt: float
    events_per_cycle: int
    quantization: float
    timing: str
    metadata: dict[str, str] = field(default_factory=dict)

    @property
    def size(self) -> int:
        """Number of loops ``B``."""
        return int(self.command.shape[1])

    def result(self, i: int) -> SimulationResult:
        """Loop ``i`` as :func:`vvtlab.simulate` returns it (strided views into the batch)."""
        i = check_integer(i, "BatchResult.result: i", lo=-self.size, hi=self.size - 1)
        return SimulationResult(
            time=self.time, reference=self.reference, command=self.command[:, i],
            measured=self.measured[:, i], phase=self.phase[:, i], rpm=self.rpm,
            event_times=self.event_times, event_measured=self.event_measured[:, i],
            event_phase=self.event_phase[:, i], event_tick=self.event_tick,
            controller_output=self.controller_output[:, i], feedforward=None, states=None,
            dt=self.dt, events_per_cycle=self.events_per_cycle,
            quantization=self.quantization, closed_loop=True,
            metadata={**self.metadata, "batch_index": str(i % self.size)})


class _Stack:
    """``x+ = A x + B v``, ``w = C x + D v`` for every loop, as two generated functions of
    the ``(B,)`` arrays of the states and inputs: ``output(*x, *v) -> w`` and
    ``advance(*x, *v) -> x+`` (tuples of ``(B,)`` arrays).

    Each row is written term by term, states then inputs, left to right: the order of
    the single-loop float path (``c . x + d v``, ``M x + g v``), so a one-input loop gets
    the same floats.  A coefficient that is zero in every loop is left out (its term
    adds an exact zero).
    """

    def __init__(self, mats: Sequence[tuple[_F, _F, _F, _F]]) -> None:
        a, bm, c, d = (np.stack([mm[i] for mm in mats], axis=-1) for i in range(4))
        self.n, self.k, self.r = a.shape[0], bm.shape[1], c.shape[0]
        self.output = self._function("out", c, d)
        self.advance = self._function("adv", a, bm)

    def _function(self, tag: str, mx: _F, mv: _F) -> Any:
        names = [f"x{j}" for j in range(self.n)] + [f"v{j}" for j in range(self.k)]
        full = np.concatenate([mx, mv], axis=1)            # (rows, n + k, B)
        coef: list[_F] = [np.zeros(full.shape[-1])]        # "zero": a row with no terms
        rows = []
        for i in range(full.shape[0]):
            terms: list[str] = []
            for j, name in enumerate(names):
                if np.any(full[i, j] != 0.0):
                    coef.append(np.ascontiguousarray(full[i, j]))
                    terms.append(f"c{len(coef) - 1} * {name}")
            rows.append(" + ".join(terms) if terms else "c0")
        src = (f"def make({', '.join(f'c{i}' for i in range(len(coef)))}):\n"
               f"    def f({', '.join(names)}):\n"
               f"        return ({', '.join(rows)}{',' if len(rows) == 1 else ''})\n"
               f"    return f\n")
        ns: dict[str, Any] = {}
        exec(compile(src, f"<batch {tag}>", "exec"), ns)  # generated arithmetic only
        return ns["make"](*coef)


def _plant_matrices(plants: Sequence[Any], dt: float) -> tuple[list[tuple[_F, _F, _F, _F]],
                                                                 tuple[_F, _F] | None]:
    """Discrete state-space matrices of each plant, and the plants' common input limits."""
    mats, limits = [], None
    for i, p in enumerate(plants):
        if isinstance(p, LinearPlant):
            if p._phase_limits is not None:
                raise ValueError(f"simulate_batch: plants[{i}] has phase_limits; the batch "
                                 "runs linear loops only")
            lim = (np.asarray(p.input_limits[0], float), np.asarray(p.input_limits[1], float))
            if limits is not None and not all(np.array_equal(a, b) for a, b in
                                              zip(lim, limits, strict=True)):
                raise ValueError("simulate_batch: the plants' input_limits differ; give "
                                 "them once as input_limits=")
            limits, sys = lim, p.sys
        elif isinstance(p, control.StateSpace | control.TransferFunction):
            sys = control.ss(p)
        else:
            raise TypeError(f"simulate_batch: plants[{i}] must be a discrete "
                            f"control.StateSpace/TransferFunction or a LinearPlant, got "
                            f"{type(p).__name__}")
        pdt = sys.dt
        if pdt is None or pdt is True or pdt == 0 or abs(float(pdt) - dt) > 1e-12 * dt:
            raise ValueError(f"simulate_batch: plants[{i}] must be discrete at the tick "
                             f"dt={dt} s (control.sample_system(G, dt)), got dt={pdt!r}")
        mats.append(tuple(np.atleast_2d(np.asarray(getattr(sys, k), dtype=float))
                          for k in "ABCD"))
    return mats, limits  # type: ignore[return-value]


def _check_structure(what: str, mats: Sequence[tuple[_F, ...]]) -> None:
    shapes = {tuple(m.shape for m in mm) for mm in mats}
    if len(shapes) != 1:
        raise ValueError(f"simulate_batch: every {what} must have the same state, input and "
                         f"output sizes, got {len(shapes)} different structures")
    if not all(np.all(np.isfinite(m)) for mm in mats for m in mm):
        raise ValueError(f"simulate_batch: the {what} matrices contain NaN or Inf")


def _controllers(controllers: ControllerLike | Sequence[ControllerLike], b: int, dt: float,
                 m: int, p: int) -> tuple[list[tuple[_F, _F, _F, _F]], str]:
    many = isinstance(controllers, list | tuple)
    items = list(controllers) if many else [controllers]  # type: ignore[arg-type]
    if many and len(items) != b:
        raise ValueError(f"simulate_batch: controllers must be one controller or {b} "
                         f"(one per plant), got {len(items)}")
    mats, hows = [], set()
    for i, c in enumerate(items):
        if c is None:
            raise ValueError(f"simulate_batch: controllers[{i}] is None; the batch runs "
                             "closed loops only")
        k, how = _controller_for(c, dt, m, p)
        if not isinstance(k, LinearController):
            raise TypeError(f"simulate_batch: controllers[{i}] must be LTI or a gain, got "
                            f"{type(c).__name__}")
        mats.append((k.A, k.B, k.C, k.D))
        hows.add(how)
    return (mats if many else mats * b), "/".join(sorted(hows))


def _tick_events(ev_t: _F, t: _F) -> tuple[list[int], list[bool]]:
    """For each tick, how many events fall in ``(t_k, t_k+1]`` and whether the last of
    them is at ``t_k+1`` (an event at ``t <= 0`` is counted before the loop)."""
    n = t.size
    counts = [0] * n
    at_end = [False] * n
    k = 0
    for te in ev_t.tolist():
        if te <= 0.0:
            continue
        while k + 1 < n and t[k + 1] < te:
            k += 1
        if k + 1 >= n:
            break
        counts[k] += 1
        at_end[k] = at_end[k] or te == t[k + 1]
    return counts, at_end


def simulate_batch(plants: Sequence[Any], controllers: ControllerLike | Sequence[ControllerLike],
                   reference: ReferenceLike, *, duration: float, dt: float = 0.005,
                   rpm: SpeedLike = 1500.0, sensor: Sensor | None = None,
                   events_per_cycle: int | None = None, quantization: float | None = None,
                   event_offset: float | None = None,
                   input_limits: tuple[ArrayLike, ArrayLike] | None = None,
                   timing: Timing = "same-tick", engine: Engine = "auto") -> BatchResult:
    """Simulate many linear loops of one structure together, vectorised over the batch.

    Each loop is what :func:`vvtlab.simulate` runs for ``simulate(plants[i],
    controllers[i], reference, ...)`` with the same keywords: the multi-rate loop
    (5 ms ticks, zero-order hold, crank-event samples, quantization, saturation,
    controller timing), from rest.

    Parameters
    ----------
    plants : sequence of control.StateSpace / TransferFunction or LinearPlant
        ``B`` plants, discrete at the tick ``dt`` (``control.sample_system(G, dt)``),
        all with the same numbers of states, inputs and outputs.
    controllers : LTI, number, array, or a sequence of ``B`` of them
        One controller for every loop, or one per plant (same structure); as
        :func:`vvtlab.simulate` takes them (continuous ones by Tustin at ``dt``).
    reference : array (N,) or (N, p), number, str, or callable of t
        The reference shared by every loop (as :func:`vvtlab.simulate`).
    duration, dt, rpm, sensor, events_per_cycle, quantization, event_offset, timing
        As :func:`vvtlab.simulate`; engine speed and sensor are shared.
    input_limits : (low, high), optional
        Command saturation shared by every loop; default the ``LinearPlant``s'
        (unbounded for LTI models).
    engine : {"auto", "compiled", "python"}
        ``"compiled"``: the compiled tick loop of :func:`vvtlab.simulate` (numba) run
        once per loop, in one call; ``"python"``: the tick loop on ``(B,)`` numpy
        arrays (the batch's reference); ``"auto"`` (default): compiled when numba is
        installed.  ``metadata["engine"]`` says which ran.

    Returns
    -------
    BatchResult

    Raises
    ------
    ValueError
        Plants not discrete at ``dt``, different structures, a controller count
        that is not 1 or ``B``, and what :func:`vvtlab.simulate` refuses.
    TypeError
        A plant or controller of another kind (nonlinear plants: use ``simulate``).
    EngineUnavailableError
        ``engine="compiled"`` without numba.

    Notes
    -----
    Single-channel loops with at most 8 plant and 12 controller states give the
    same floats as :func:`vvtlab.simulate` (products and sums in the same order);
    multichannel ones agree to rounding (``simulate`` uses numpy's matrix product
    there).  Cost per tick is independent of ``B`` up to numpy's per-call overhead,
    so the batch pays from a few dozen loops on (``benchmarks/simulation_batch.py``).

    Examples
    --------
    >>> import control
    >>> G = [control.sample_system(control.tf([k], [0.1, 1.0]), 0.005) for k in (20, 45)]
    >>> res = simulate_batch(G, control.tf([0.02, 0.01], [1.0, 0.0]), 10.0, duration=1.0)
    >>> res.size, res.phase.shape
    (2, (200, 2))
    >>> from vvtlab.simulation import simulate
    >>> one = simulate(G[1], control.tf([0.02, 0.01], [1.0, 0.0]), 10.0, duration=1.0)
    >>> bool(np.array_equal(res.result(1).phase, one.phase))
    True
    """
    if engine not in ENGINES:
        raise ValueError(f"simulate_batch: engine must be one of "
                         f"{', '.join(map(repr, ENGINES))}, got {engine!r}")
    if timing not in _TIMINGS:
        raise ValueError(f"simulate_batch: timing must be one of "
                         f"{', '.join(map(repr, _TIMINGS))}, got {timing!r}")
    dt = check_number(dt, "simulate_batch: dt", lo=0.0, lo_open=True)
    duration = check_number(duration, "simulate_batch: duration", lo=0.0, lo_open=True)
    if not isinstance(plants, Sequence) or isinstance(plants, str) or not plants:
        raise TypeError("simulate_batch: plants must be a non-empty sequence of LTI models")
    b = check_integer(len(plants), "simulate_batch: number of plants", lo=1, hi=MAX_BATCH)
    sens = _sensor_of(sensor, events_per_cycle, quantization, event_offset)
    check_samples(duration / dt, "simulate_batch", f"duration {duration:g} s at dt {dt:g} s",
                  limit=MAX_TICKS)
    check_samples(duration / dt * b, "simulate_batch", f"{b} loops of {duration:g} s",
                  limit=MAX_BATCH_SAMPLES)
    n = int(np.floor(duration / dt + 1e-9))
    if n < 1:
        raise ValueError(f"simulate_batch: duration must cover at least one tick of dt={dt} s, "
                         f"got {duration}")
    pm, limits = _plant_matrices(plants, dt)
    _check_structure("plant", pm)
    m, p = pm[0][1].shape[1], pm[0][2].shape[0]
    km, how = _controllers(controllers, b, dt, m, p)
    _check_structure("controller", km)
    t: _F = np.asarray(np.arange(n) * dt, dtype=np.float64)
    if isinstance(reference, str):
        reference = parse_reference(reference, t, rpm=_first_rpm(rpm, t),
                                    read_file=_reference_channel)
    ref = _signal_on_grid(reference, t, p, "reference")
    prof = _speed(rpm, t, duration, sens)
    rpm_t = prof(t) if not prof.constant else np.full(n, prof.knot_rpm[0])
    ev_t, ev_tick = _event_times(prof, t, dt, sens)
    lo, hi = _limits(input_limits, limits, m)
    ok, version = compiled_available()
    if engine == "compiled" and not ok:
        raise EngineUnavailableError(f"simulate_batch: engine='compiled' cannot run: "
                                     f"{version} (pip install numba); engine='python' runs it")
    if engine != "python" and ok:
        out = _run_compiled(pm, km, ref, ev_t, t, dt, lo, hi, sens.quantization,
                            timing == "next-tick")
        engine_text = f"compiled: {version}"
    else:
        out = _run(_Stack(pm), _Stack(km), ref, ev_t, t, b, lo, hi, sens.quantization,
                   timing == "next-tick")
        engine_text = ("python: asked for (engine='python')" if engine == "python"
                       else f"python: {version}")
    meta = {"plant": "LinearPlant", "controller": how, "seed": "0", "dt": repr(dt),
            "events_per_cycle": str(sens.events_per_cycle),
            "quantization_degCA": repr(sens.quantization), "command_unit": "unknown",
            "timing": timing, "engine": engine_text}
    if prof.constant:
        meta["rpm"] = repr(float(rpm_t[0]))
    k_ev = out["event_phase"].shape[0]
    return BatchResult(
        time=t, reference=ref[:, 0].copy() if p == 1 else ref, rpm=rpm_t,
        event_times=ev_t[:k_ev], event_tick=(ev_tick + (timing == "next-tick"))[:k_ev],
        dt=dt, events_per_cycle=sens.events_per_cycle, quantization=sens.quantization,
        timing=timing, metadata=meta, **out)


def _limits(given: tuple[ArrayLike, ArrayLike] | None, plants: tuple[_F, _F] | None,
            m: int) -> tuple[_F, _F]:
    if given is None:
        return plants if plants is not None else (np.full(m, -np.inf), np.full(m, np.inf))
    try:
        lo = np.broadcast_to(np.asarray(given[0], dtype=float), (m,)).copy()
        hi = np.broadcast_to(np.asarray(given[1], dtype=float), (m,)).copy()
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"simulate_batch: input_limits must be a pair (low, high) of numbers "
                         f"or {m} numbers each, got {given!r}") from None
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
        raise ValueError(f"simulate_batch: input_limits must satisfy low <= high, got {given!r}")
    return lo, hi


class _Buffer:
    """A per-tick (or per-event) signal of every loop: ``(rows, B)`` for one channel,
    ``(rows, B, ch)`` otherwise (time on axis 0, loops on axis 1)."""

    def __init__(self, rows: int, b: int, ch: int) -> None:
        self.data = np.empty((rows, b) if ch == 1 else (rows, b, ch))
        self.one = ch == 1

    def put(self, i: int | slice, v: tuple[_F, ...]) -> None:
        if self.one:
            self.data[i] = v[0]
        else:
            for c, vc in enumerate(v):
                self.data[i, ..., c] = vc


def _run(P: _Stack, K: _Stack, ref: _F, ev_t: _F, t: _F, b: int, lo: _F, hi: _F, q: float,
         delayed: bool) -> dict[str, _F]:
    """The tick loop of :func:`vvtlab.simulation._loop.run_loop` for discrete LTI plants,
    on tuples of ``(B,)`` arrays (one per state or channel)."""
    n, p, m = t.size, P.r, K.r
    zero = np.zeros(b)
    x, xc = (zero,) * P.n, (zero,) * K.n
    bounds = [(float(lo[i]), float(hi[i])) for i in range(m)]
    bounded = bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))
    ctrl_out, ctrl_adv, plant_out, plant_adv = K.output, K.advance, P.output, P.advance

    def quantize(y: tuple[_F, ...]) -> tuple[_F, ...]:
        return tuple(q * np.floor(v / q + 0.5) for v in y) if q > 0 else y

    counts, at_end = _tick_events(ev_t, t)
    n0 = int(np.count_nonzero(ev_t <= 0.0))
    k_ev = n0 + sum(counts)
    phase, meas, cmd, raw = (_Buffer(n, b, p), _Buffer(n, b, p), _Buffer(n, b, m),
                             _Buffer(n, b, m))
    ev_true, ev_meas = _Buffer(k_ev, b, p), _Buffer(k_ev, b, p)
    y_now = plant_out(*x, *(zero,) * m)                   # at rest, no command held yet
    held = quantize(y_now)
    ev_true.put(slice(0, n0), y_now)
    ev_meas.put(slice(0, n0), held)
    i_ev, prev, rows = n0, held, ref.tolist()
    for k in range(n):
        phase.put(k, y_now)
        if delayed:
            use, prev = prev, held
        else:
            use = held
        meas.put(k, use)
        rk = rows[k]
        e = [rk[c] - use[c] for c in range(p)]
        u = ctrl_out(*xc, *e)
        xc = ctrl_adv(*xc, *e)
        raw.put(k, u)
        us = tuple(np.minimum(np.maximum(u[i], bounds[i][0]), bounds[i][1])
                   for i in range(m)) if bounded else u
        cmd.put(k, us)
        if k == n - 1:
            break
        inside = counts[k] - at_end[k]
        if inside:                                          # the plant holds x_k mid-tick
            y_in = plant_out(*x, *us)
            held = quantize(y_in)
            ev_true.put(slice(i_ev, i_ev + inside), y_in)
            ev_meas.put(slice(i_ev, i_ev + inside), held)
            i_ev += inside
        x = plant_adv(*x, *us)
        y_now = plant_out(*x, *us)
        if at_end[k]:
            held = quantize(y_now)
            ev_true.put(i_ev, y_now)
            ev_meas.put(i_ev, held)
            i_ev += 1
    return {"phase": phase.data, "measured": meas.data, "command": cmd.data,
            "controller_output": raw.data, "event_phase": ev_true.data[:i_ev],
            "event_measured": ev_meas.data[:i_ev]}


def _run_compiled(pm: Sequence[tuple[_F, _F, _F, _F]], km: Sequence[tuple[_F, _F, _F, _F]],
                  ref: _F, ev_t: _F, t: _F, dt: float, lo: _F, hi: _F, q: float,
                  delayed: bool) -> dict[str, _F]:
    """Every loop on the compiled tick loop of :func:`vvtlab.simulate` (one call): each
    loop is the run ``simulate`` gives for its plant and controller."""
    b, n = len(pm), t.size
    A, B, C, D = (np.ascontiguousarray(np.stack([mm[i] for mm in pm]), dtype=float)
                  for i in range(4))
    ns, m, p = A.shape[1], B.shape[2], C.shape[1]
    mcs = np.ascontiguousarray(np.stack([np.block([[kc, kd], [ka, kb]])
                                         for ka, kb, kc, kd in km]), dtype=float)
    nc = mcs.shape[2] - p
    n0 = int(np.count_nonzero(ev_t <= 0.0))
    k_ev = ev_t.size
    phase, meas = np.empty((n, b, p)), np.empty((n, b, p))   # every entry is written
    cmd, raw = np.empty((n, b, m)), np.empty((n, b, m))
    ev_true, ev_meas = np.empty((k_ev, b, p)), np.empty((k_ev, b, p))
    ievs = np.zeros((b, 1), dtype=np.int64)
    bounded = bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))
    kernels()["batch_loop"](
        t, ref, np.concatenate([ev_t, [np.inf]]), n0, float(q), delayed, bounded,
        np.asarray(lo, dtype=float).reshape(m), np.asarray(hi, dtype=float).reshape(m),
        mcs, np.zeros((b, nc)), A, B, C, D, np.array([dt]), np.zeros((b, ns)),
        np.zeros((b, m)), np.zeros((b, 3), dtype=np.int64), np.zeros((b, 4, p)), ievs,
        phase, meas, cmd, raw, ev_true, ev_meas,
        np.empty(2 * nc + p + 1), np.empty(ns + 1), np.empty(6), np.empty(p), np.empty(m),
        np.empty((4, p)), np.empty(nc))
    i_ev = int(ievs[0, 0])

    def table(a: _F) -> _F:
        return a[..., 0] if a.shape[-1] == 1 else a

    return {"phase": table(phase), "measured": table(meas), "command": table(cmd),
            "controller_output": table(raw), "event_phase": table(ev_true)[:i_ev],
            "event_measured": table(ev_meas)[:i_ev]}
