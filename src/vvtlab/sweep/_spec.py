"""A sweep declared as data: the grid, the per-point job's options and the Monte Carlo draws.

Everything here is a frozen value (hashable, picklable, comparable), so a spec is sent
to worker processes or a Dask cluster as it is, and a resumed sweep can check that it
continues the same spec.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from vvtlab._validate import check_number, one_line

__all__ = ["MAX_POINTS", "Axes", "Controller", "JobOptions", "MonteCarlo", "PlantKind",
           "Point", "SpecError", "SweepSpec", "SweepTooLargeError", "load_spec",
           "point_seed", "spec_from_dict"]

Controller = Literal["OCC", "PI"]
PlantKind = Literal["hydraulic-bench", "linear", "eq3.27"]
DesignKind = Literal["identify", "thesis"]
_CONTROLLERS: tuple[str, ...] = get_args(Controller)
_PLANTS: tuple[str, ...] = get_args(PlantKind)
_DESIGNS: tuple[str, ...] = get_args(DesignKind)


class SpecError(ValueError):
    """A sweep spec that cannot run; the message names the key (``[axes].rpm``), on one
    line of at most 400 characters (``vvtlab._validate.one_line``)."""

    def __init__(self, message: str) -> None:
        super().__init__(one_line(message))


def _key(name: Any) -> str:
    """A key or section name of the file, bounded for a message."""
    return one_line(name, 40)


class SweepTooLargeError(SpecError):
    """A spec whose grid has more than :data:`MAX_POINTS` points (``count``, ``limit``)."""

    def __init__(self, message: str, *, count: int, limit: int) -> None:
        super().__init__(message)
        self.count = count
        self.limit = limit


#: Most points one sweep may have (product of the axes, seeds and Monte Carlo samples).
#: A run keeps every point and its row in memory to write the table (measured: 3.4 KB
#: for a PI row as read back from its file, plus 0.2 KB for its Point: 0.4 GB at 1e5
#: points, 4 GB at 1e6), writes one file per point into one folder, and at about 0.1 s
#: of a core for the cheapest point (a PI step test; an identified OCC point takes
#: seconds) 1e5 points are already hours of work: split a larger study into sweeps.
MAX_POINTS = 100_000
#: Largest ``[sweep].seed`` (``numpy.random.SeedSequence`` takes any integer >= 0;
#: the spec is stored as JSON, whose readers keep integers exact up to 2**63).
MAX_SEED = 2**63 - 1
#: Largest spec file read, bytes (a spec is a few hundred bytes; 1 MiB holds axes of
#: tens of thousands of values, far beyond MAX_POINTS).
MAX_SPEC_BYTES = 2**20


def _check(cond: bool, key: str, expected: str, got: Any) -> None:
    if not cond:
        raise SpecError(f"{key} must be {expected}, got {_shown(got)}")


def _shown(values: Any) -> str:
    """A value for a message, bounded (a 400-digit integer or a 10 000-entry list)."""
    return one_line(repr(values), 120)


def _number(v: Any) -> float | None:
    """``v`` as a finite float, or None (a bool, a string, NaN, an integer beyond float's
    range: checked by :func:`vvtlab._validate.check_number` before any conversion)."""
    try:
        return check_number(v, "value")
    except (TypeError, ValueError):
        return None


def _floats(values: Any, key: str, *, lo: float = -math.inf, hi: float = math.inf,
            positive: bool = False) -> tuple[float, ...]:
    ok = (isinstance(values, tuple | list) and len(values) > 0
          and all(isinstance(v, int | float) and not isinstance(v, bool) for v in values))
    _check(ok, key, "a non-empty list of numbers", values)
    out = tuple(_number(v) for v in values)
    for v in out:
        _check(v is not None and lo <= v <= hi and (v > 0 or not positive), key,
               f"a list of finite numbers in [{lo:g}, {hi:g}]"
               + (", each > 0" if positive else ""), values)
    floats = tuple(float(v) for v in out if v is not None)
    _check(len(set(floats)) == len(floats), key, "a list without repeated values", values)
    return floats


@dataclass(frozen=True)
class Axes:
    """The grid: every combination of these values is one point.

    Attributes
    ----------
    rpm : tuple of float
        Engine speeds, rpm.
    oil_psi : tuple of float
        Oil pressures, psi (45–60 on the virtual bench).
    viscosity : tuple of float
        Oil viscosity relative to the calibration's warm oil (1.0; cold oil > 1).
        ``hydraulic-bench``: the flow-limited phase rates scale with ``1/viscosity``;
        linear plants: the valve's flow gain does (``b`` and ``a0`` of
        ``b/(s^2 + a1 s + a0)`` scale, the DC gain and ``a1`` stay).
    controller : tuple of {"OCC", "PI"}
        OCC (designed per point, or the printed (3.33)) and the PI baseline (3.28).
    seeds : int
        Replicates per point (seed index ``0 .. seeds-1``).
    ybar : tuple of float
        OCC output-variance bounds (thesis (3.33): 200).
    gain, time_constant : tuple of float
        Plant perturbations, relative: gain ``× (1 + g)``; every time constant
        ``× (1 + c)`` (``G(s) -> G((1 + c) s)``). Linear plants only.
    delay : tuple of float
        Added transport delay, s (3rd-order Padé). Linear plants only.
    quantization : tuple of float
        Cam-sensor resolution, °CA (0 = none; the benches' 1 °CA by default).
    """

    rpm: tuple[float, ...] = (1500.0,)
    oil_psi: tuple[float, ...] = (60.0,)
    viscosity: tuple[float, ...] = (1.0,)
    controller: tuple[Controller, ...] = ("OCC", "PI")
    seeds: int = 1
    ybar: tuple[float, ...] = (200.0,)
    gain: tuple[float, ...] = (0.0,)
    time_constant: tuple[float, ...] = (0.0,)
    delay: tuple[float, ...] = (0.0,)
    quantization: tuple[float, ...] = (1.0,)

    def __post_init__(self) -> None:
        k = "[axes]."
        fl = object.__setattr__
        fl(self, "rpm", _floats(self.rpm, k + "rpm", lo=100.0, hi=10000.0))
        fl(self, "oil_psi", _floats(self.oil_psi, k + "oil_psi", lo=0.0, hi=200.0))
        fl(self, "viscosity", _floats(self.viscosity, k + "viscosity", lo=0.05, hi=20.0))
        fl(self, "ybar", _floats(self.ybar, k + "ybar", positive=True))
        fl(self, "gain", _floats(self.gain, k + "gain", lo=-0.9, hi=10.0))
        fl(self, "time_constant", _floats(self.time_constant, k + "time_constant",
                                          lo=-0.9, hi=10.0))
        fl(self, "delay", _floats(self.delay, k + "delay", lo=0.0, hi=1.0))
        fl(self, "quantization", _floats(self.quantization, k + "quantization", lo=0.0,
                                         hi=10.0))
        c = self.controller
        _check(isinstance(c, tuple | list) and len(c) > 0 and len(set(c)) == len(c)
               and all(v in _CONTROLLERS for v in c), k + "controller",
               f"a non-empty list of distinct names from {list(_CONTROLLERS)}", c)
        fl(self, "controller", tuple(c))
        _check(isinstance(self.seeds, int) and not isinstance(self.seeds, bool)
               and 1 <= self.seeds <= 100000, k + "seeds", "an integer 1..100000", self.seeds)


@dataclass(frozen=True)
class MonteCarlo:
    """Random plant perturbations: ``samples`` plants, each drawn uniformly in the ranges.

    Sample ``i`` is drawn from its own generator seeded by the sweep seed and ``i``,
    so the same plants are drawn for every controller (a paired comparison) and any
    subset of samples reruns identically. ``overshoot_bound`` (°CA) is the bound
    the robustness summary counts against.
    """

    samples: int
    gain: tuple[float, float] = (0.0, 0.0)
    time_constant: tuple[float, float] = (0.0, 0.0)
    delay: tuple[float, float] = (0.0, 0.0)
    overshoot_bound: float = 5.0

    def __post_init__(self) -> None:
        k = "[monte_carlo]."
        _check(isinstance(self.samples, int) and not isinstance(self.samples, bool)
               and 1 <= self.samples <= 1000000, k + "samples", "an integer 1..1000000",
               self.samples)
        for name, lo, hi in (("gain", -0.9, 10.0), ("time_constant", -0.9, 10.0),
                             ("delay", 0.0, 1.0)):
            v = getattr(self, name)
            pair = [x for x in (_number(x) if isinstance(x, int | float) else None
                                for x in (v if isinstance(v, tuple | list) else ()))
                    if x is not None]
            ok = (len(pair) == 2 == len(v) and all(lo <= x <= hi for x in pair)
                  and pair[0] <= pair[1])
            _check(ok, k + name, f"a range [low, high] within [{lo:g}, {hi:g}]", v)
            object.__setattr__(self, name, (pair[0], pair[1]))
        b = _number(self.overshoot_bound) if isinstance(self.overshoot_bound, int | float) \
            else None
        _check(b is not None and b >= 0, k + "overshoot_bound",
               "a finite number >= 0 (°CA)", self.overshoot_bound)
        object.__setattr__(self, "overshoot_bound", b)

    def draw(self, sweep_seed: int, sample: int) -> tuple[float, float, float]:
        """``(gain, time_constant, delay)`` of one sample."""
        rng = np.random.default_rng(np.random.SeedSequence(
            [sweep_seed, *_words(("monte-carlo", sample))]))
        return (float(rng.uniform(*self.gain)), float(rng.uniform(*self.time_constant)),
                float(rng.uniform(*self.delay)))


@dataclass(frozen=True)
class JobOptions:
    """What one point runs (the library's own stages, as ``vvtlab demo`` runs them).

    Attributes
    ----------
    plant : {"hydraulic-bench", "linear", "eq3.27"}
        The virtual plant: the nonlinear bench (``make_plant("hydraulic-bench")``), its
        small-signal model at the point (``hydraulic_bench_model``) or the printed
        nominal (3.27), as :class:`~vvtlab.plants.LinearPlant`.
    design : {"identify", "thesis"}
        ``identify``: PRBS experiment -> q-Markov COVER -> multi-input OCC design at each
        point (the demo's stages); ``thesis``: the printed OCC (3.33), no experiment.
    prbs_order, prbs_periods, prbs_amplitude, prbs_center, p_gain, markov, max_order, order
        The identification experiment (demo: 13, 3, 12 °CA, -14 °CA, 0.1 V/°, 60, 6,
        auto). ``order = 0`` picks the order automatically.
    W, V, R
        OCC weights (thesis (3.33): W = I₂, V = 0.01, R = diag(1, 20)).
    step_low, step_high, step_period, step_duration
        The step test (square wave, °CA and s; demo: -20, 0, 4, 10).
    dt, events_per_cycle
        Controller tick (s) and cam samples per engine cycle.
    """

    plant: PlantKind = "hydraulic-bench"
    design: DesignKind = "identify"
    prbs_order: int = 13
    prbs_periods: int = 3
    prbs_amplitude: float = 12.0
    prbs_center: float = -14.0
    p_gain: float = 0.1
    markov: int = 60
    max_order: int = 6
    order: int = 0
    W: float = 1.0
    V: float = 0.01
    R: tuple[float, float] = (1.0, 20.0)
    step_low: float = -20.0
    step_high: float = 0.0
    step_period: float = 4.0
    step_duration: float = 10.0
    dt: float = 0.005
    events_per_cycle: int = 4

    def __post_init__(self) -> None:
        k = "[job]."
        _check(self.plant in _PLANTS, k + "plant", f"one of {list(_PLANTS)}", self.plant)
        _check(self.design in _DESIGNS, k + "design", f"one of {list(_DESIGNS)}",
               self.design)
        for name, lo, hi in (("prbs_order", 2, 20), ("prbs_periods", 2, 50),
                             ("markov", 2, 2000), ("max_order", 1, 20), ("order", 0, 20),
                             ("events_per_cycle", 1, 64)):
            v = getattr(self, name)
            _check(isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi,
                   k + name, f"an integer {lo}..{hi}", v)
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type == "float":
                x = _number(v) if isinstance(v, int | float) else None
                _check(x is not None, k + f.name, "a finite number", v)
                object.__setattr__(self, f.name, x)
        for name in ("W", "V", "p_gain", "prbs_amplitude", "step_period", "step_duration",
                     "dt"):
            _check(getattr(self, name) > 0, k + name, "a number > 0", getattr(self, name))
        object.__setattr__(self, "R", _floats(self.R, k + "R", positive=True))
        _check(len(self.R) == 2, k + "R", "two numbers (diag(R1, R2))", self.R)


@dataclass(frozen=True, order=True)
class Point:
    """One point of a sweep (its coordinates; ``sample`` is -1 off Monte Carlo)."""

    rpm: float
    oil_psi: float
    viscosity: float
    controller: str
    seed: int
    ybar: float
    gain: float
    time_constant: float
    delay: float
    quantization: float
    sample: int = -1

    def plant_coordinates(self) -> tuple[Any, ...]:
        """The coordinates that define the plant run (not the controller or its design)."""
        return (self.rpm, self.oil_psi, self.viscosity, self.seed, self.gain,
                self.time_constant, self.delay, self.quantization, self.sample)

    @property
    def key(self) -> str:
        """Stable file-name key of the point (a hash of every coordinate)."""
        return hashlib.sha256(_canonical(_astuple(self)).encode()).hexdigest()[:20]


def _astuple(p: Point) -> tuple[Any, ...]:
    return tuple(getattr(p, f.name) for f in fields(p))


def _canonical(values: Any) -> str:
    return json.dumps(values, separators=(",", ":"), allow_nan=False)


def _words(values: Any) -> list[int]:
    digest = hashlib.sha256(_canonical(values).encode()).digest()
    return [int.from_bytes(digest[i:i + 4], "little") for i in range(0, 16, 4)]


def point_seed(sweep_seed: int, point: Point) -> int:
    """The point's seed: ``SeedSequence([sweep_seed, *sha256(plant coordinates)])``.

    Only the plant's coordinates enter (speed, pressure, viscosity, seed index,
    perturbations, sample), so OCC and PI at one plant point meet the same
    disturbances and noise (common random numbers: a paired comparison), and a
    point's seed does not depend on which other points the sweep has.

    Examples
    --------
    >>> p = Point(1500.0, 60.0, 1.0, "OCC", 0, 200.0, 0.0, 0.0, 0.0, 1.0)
    >>> point_seed(1, p) == point_seed(1, Point(1500.0, 60.0, 1.0, "PI", 0, 200.0,
    ...                                          0.0, 0.0, 0.0, 1.0))
    True
    """
    ss = np.random.SeedSequence([int(sweep_seed), *_words(point.plant_coordinates())])
    return int(ss.generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True)
class SweepSpec:
    """A declared sweep: name, seed, grid, per-point job and optional Monte Carlo draws.

    Examples
    --------
    >>> s = SweepSpec(axes=Axes(rpm=(900, 1500), oil_psi=(45, 60), seeds=2))
    >>> len(s.points())
    16
    """

    name: str = "sweep"
    seed: int = 0
    axes: Axes = field(default_factory=Axes)
    job: JobOptions = field(default_factory=JobOptions)
    monte_carlo: MonteCarlo | None = None

    def __post_init__(self) -> None:
        _check(isinstance(self.name, str) and 0 < len(self.name) <= 200, "[sweep].name",
               "a non-empty string", self.name)
        _check(isinstance(self.seed, int) and not isinstance(self.seed, bool),
               "[sweep].seed", "an integer >= 0", self.seed)
        _check(0 <= self.seed <= MAX_SEED, "[sweep].seed",
               f"an integer >= 0 and at most 2**63 - 1 = {MAX_SEED}", self.seed)
        linear = self.job.plant != "hydraulic-bench"
        perturbed = (any(v != 0 for v in (*self.axes.gain, *self.axes.time_constant,
                                          *self.axes.delay)) or self.monte_carlo is not None)
        if perturbed and not linear:
            raise SpecError("[axes].gain/time_constant/delay and [monte_carlo] perturb a "
                            "linear plant: set [job].plant to 'linear' or 'eq3.27'")
        if self.monte_carlo is not None and (len(self.axes.gain) > 1
                                             or len(self.axes.time_constant) > 1
                                             or len(self.axes.delay) > 1):
            raise SpecError("[monte_carlo] draws gain/time_constant/delay: leave them out "
                            "of [axes]")
        if self.job.plant in ("hydraulic-bench", "linear"):
            bad = [p for p in self.axes.oil_psi if not 45.0 <= p <= 60.0]
            _check(not bad, "[axes].oil_psi", "within 45..60 psi on the hydraulic bench "
                   "and its small-signal model", list(self.axes.oil_psi))
        count, how = self._count()
        if count > MAX_POINTS:
            raise SweepTooLargeError(
                f"the sweep has {count} points ({how}), over the limit of {MAX_POINTS} "
                "(vvtlab.sweep.MAX_POINTS: a run keeps every row in memory and one file per "
                "point); split it into several sweeps or use fewer values",
                count=count, limit=MAX_POINTS)

    def _count(self) -> tuple[int, str]:
        """The number of points, computed from the axis lengths (no list is built)."""
        a = self.axes
        if self.monte_carlo is None:
            samples, what = len(a.gain) * len(a.time_constant) * len(a.delay), \
                "perturbations"
        else:
            samples, what = self.monte_carlo.samples, "[monte_carlo].samples"
        occ = sum(c == "OCC" for c in a.controller)
        per_plant = occ * len(a.ybar) + (len(a.controller) - occ)  # PI: one, not per ybar
        factors = ((len(a.rpm), "rpm"), (len(a.oil_psi), "oil_psi"),
                   (len(a.viscosity), "viscosity"), (len(a.quantization), "quantization"),
                   (samples, what), (a.seeds, "seeds"),
                   (per_plant, "controller x ybar points"))
        return (math.prod(n for n, _ in factors),
                " x ".join(f"{n} {name}" for n, name in factors))

    @property
    def n_points(self) -> int:
        """The number of points (``len(points())``, without building them)."""
        return self._count()[0]

    def points(self) -> tuple[Point, ...]:
        """Every point, in grid order (speed, pressure, viscosity, ..., controller last)."""
        a = self.axes
        samples: list[tuple[int, float, float, float]]
        if self.monte_carlo is None:
            samples = [(-1, g, c, d) for g, c, d in itertools.product(
                a.gain, a.time_constant, a.delay)]
        else:
            samples = [(i, *self.monte_carlo.draw(self.seed, i))
                       for i in range(self.monte_carlo.samples)]
        out = []
        for rpm, psi, visc, q, (i, g, c, d), seed, ybar, ctrl in itertools.product(
                a.rpm, a.oil_psi, a.viscosity, a.quantization, samples, range(a.seeds),
                a.ybar, a.controller):
            if ctrl == "PI" and ybar != a.ybar[0]:
                continue  # the PI baseline has no bound: one point, not one per ybar
            out.append(Point(rpm, psi, visc, ctrl, seed, ybar, g, c, d, q, i))
        return tuple(out)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-able), as the spec file says it."""
        return asdict(self)


_SECTIONS: dict[str, type] = {"axes": Axes, "job": JobOptions, "monte_carlo": MonteCarlo}


def _section(cls: type, data: Any, name: str) -> Any:
    if not isinstance(data, dict):
        raise SpecError(f"[{name}] must be a table, got {_shown(data)}")
    known = [f.name for f in fields(cls)]
    for key in data:
        if key not in known:
            raise SpecError(f"[{name}].{_key(key)} is not a known key (expected one of "
                            f"{', '.join(known)})")
    if cls is MonteCarlo and "samples" not in data:
        raise SpecError("[monte_carlo].samples is required (the number of plants to draw)")
    kw = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    try:
        return cls(**kw)
    except TypeError as exc:  # a wrong kind of value the checks above did not name
        raise SpecError(f"[{name}]: {one_line(exc, 200)}") from None


def spec_from_dict(data: dict[str, Any]) -> SweepSpec:
    """A :class:`SweepSpec` from the TOML layout (``[sweep]``, ``[axes]``, ``[job]``,
    ``[monte_carlo]``); unknown sections and keys are errors naming them."""
    if not isinstance(data, dict):
        raise SpecError(f"a sweep spec must be a table, got {type(data).__name__}")
    for key in data:
        if key not in ("sweep", *_SECTIONS):
            raise SpecError(f"[{_key(key)}] is not a known section (expected sweep, axes, job, "
                            "monte_carlo)")
    head = data.get("sweep", {})
    if not isinstance(head, dict):
        raise SpecError(f"[sweep] must be a table, got {_shown(head)}")
    for key in head:
        if key not in ("name", "seed"):
            raise SpecError(f"[sweep].{_key(key)} is not a known key (expected one of name, "
                            "seed)")
    parts = {name: _section(cls, data[name], name)
             for name, cls in _SECTIONS.items() if name in data}
    return SweepSpec(name=head.get("name", "sweep"), seed=head.get("seed", 0), **parts)


def load_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read a sweep spec from a TOML file (``vvtlab sweep SPEC.toml``).

    Raises
    ------
    SpecError
        One line naming the key that is wrong and what was expected.
    FileNotFoundError
        If the file does not exist.
    """
    p = Path(path)
    if p.is_file() and p.stat().st_size > MAX_SPEC_BYTES:
        raise SpecError(f"{p}: is {p.stat().st_size / 2**20:.1f} MiB; a sweep spec is at most "
                        f"{MAX_SPEC_BYTES // 2**20} MiB")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{p}: not valid TOML: {one_line(exc, 200)}") from None
    except UnicodeDecodeError:
        raise SpecError(f"{p}: not a UTF-8 text file") from None
    except RecursionError:
        raise SpecError(f"{p}: not valid TOML: nested too deeply") from None
    except ValueError as exc:  # an integer literal of more than 4300 digits
        raise SpecError(f"{p}: not valid TOML: {one_line(exc, 200)}") from None
    return spec_from_dict(data)
