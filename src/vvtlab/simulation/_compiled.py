"""The engine switch of :func:`vvtlab.simulate`: the compiled tick loop (numba) or the
pure-Python reference loop, and why.

The compiled engine runs :mod:`vvtlab.simulation._ticks` compiled by numba (an
optional extra: ``pip install vvtlab[fast]``; nothing is compiled at install time,
and the pure-Python loop of :mod:`vvtlab.simulation._loop` stays the reference).  It
runs the plants and controllers whose steps it has (:func:`compiled_plan`); anything
else runs on the reference loop and the result's metadata says why
(``metadata["engine"]``), never silently.
"""

from __future__ import annotations

import importlib
from typing import Any, Literal, TypeAlias, get_args

import numpy as np
from numpy.typing import NDArray

from vvtlab.plants import (
    EngineDyno,
    EVVTBench,
    EVVTLinear,
    EVVTModel,
    HydraulicBench,
    LinearPlant,
    Plant,
)
from vvtlab.simulation._controller import Controller, Feedforward, LinearController
from vvtlab.simulation._engine import SpeedProfile
from vvtlab.simulation._ticks import N_P

__all__ = ["Engine", "EngineUnavailableError", "choose_engine", "compiled_available",
           "run_compiled"]

#: What ``simulate(..., engine=...)`` takes.
Engine: TypeAlias = Literal["auto", "compiled", "python"]
ENGINES: tuple[str, ...] = get_args(Engine)

_F = NDArray[np.float64]
#: Rows of a phaser's step cache: the reference's dict holds at most 4097 entries
#: (cleared when it has more than 4096 before an insertion).
_CACHE_ROWS = 4098


class EngineUnavailableError(RuntimeError):
    """``engine="compiled"`` was asked for but cannot run this loop (the message says why:
    numba is not installed, or a part of the loop has no compiled step).

    Examples
    --------
    >>> from vvtlab.plants import HILPlant
    >>> from vvtlab.simulation import simulate
    >>> class Halving:
    ...     def reset(self): pass
    ...     def step(self, e): return 0.5 * e
    >>> simulate(HILPlant(), Halving(), 1.0, duration=0.1, engine="compiled")
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    vvtlab.simulation._compiled.EngineUnavailableError: simulate: engine='compiled' ...
    >>> simulate(HILPlant(), Halving(), 1.0, duration=0.1).metadata["engine"][:7]
    'python:'
    """


_STATUS: tuple[bool, str] | None = None


def compiled_available() -> tuple[bool, str]:
    """``(True, "numba 0.6x")`` when the compiled engine can run, else
    ``(False, why)``; numba is imported once per process (the kernels load on first use)."""
    global _STATUS
    if _STATUS is None:
        try:
            numba = importlib.import_module("numba")
        except ImportError:
            _STATUS = (False, "numba not installed")
        else:
            _STATUS = (True, f"numba {numba.__version__}")
    return _STATUS


def kernels() -> dict[str, Any]:
    """The compiled kernels (imports :mod:`vvtlab.simulation._jit`; compiles or loads
    the cache on first use of each)."""
    return importlib.import_module("vvtlab.simulation._jit").kernels


def compiled_plan(plant: Plant, ctrl: Controller | None, ff: Feedforward | None,
                  constant_rpm: bool) -> str | None:
    """Why the compiled loop cannot run this loop, or None when it can (``ff``: a
    feedforward other than a constant bias, which the compiled loop adds itself)."""
    if not isinstance(plant, HydraulicBench | EngineDyno | EVVTModel | EVVTBench
                      | EVVTLinear | LinearPlant):
        return f"the plant {type(plant).__name__} has no compiled step"
    del constant_rpm                       # every compiled plant runs at any speed
    if ctrl is not None and not isinstance(ctrl, LinearController):
        mats = _ctrl_matrices(ctrl)
        if mats is None:
            return f"the controller {type(ctrl).__name__} has no compiled step"
        if mats[3].shape != (plant.n_inputs, plant.n_outputs):
            return (f"the controller {type(ctrl).__name__} maps {mats[3].shape[1]} errors to "
                    f"{mats[3].shape[0]} commands, the plant takes {plant.n_inputs} and "
                    f"gives {plant.n_outputs}")
    if ff is not None:
        if _ff_kind(ff) is None:
            return f"the feedforward {type(ff).__name__} has no compiled step"
        if plant.n_inputs != 1 or plant.n_outputs != 1:
            return (f"the feedforward {type(ff).__name__} has a compiled step for one "
                    "command and one phase only")
    return None


def _ctrl_matrices(ctrl: Any) -> tuple[_F, _F, _F, _F, _F] | None:
    """``(A, B, C, D, x)`` of a controller object that states its arithmetic as a
    discrete state space (``kernel_state()["kind"] == "state-space"``: vvtlab.design's
    DiscreteController and GainScheduledController, ``u = C x + D e`` then
    ``x+ = A x + B e``), else None."""
    state = getattr(ctrl, "kernel_state", None)
    if not (callable(state) and callable(getattr(ctrl, "set_kernel_state", None))):
        return None
    st = state()
    if st.get("kind") != "state-space":
        return None
    A, B, C, D, x = (np.atleast_2d(np.asarray(st[k], dtype=float)) for k in "ABCDx")
    n = x.size
    return (A.reshape(n, n), B.reshape(n, -1), C.reshape(-1, n), D, x.reshape(n))


#: The feedforward kinds the compiled loop runs (``kernel_state()["kind"]`` of
#: vvtlab.design's EVVTFeedforward and HalfSpeedFeedforward) and their ``FF_*`` codes.
_FF_KINDS = {"speed": 1, "filtered-derivative": 2}


def _ff_kind(ff: Any) -> int | None:
    """The compiled kind of a feedforward, or None: only a class that states its
    arithmetic (``kernel_state`` and ``set_kernel_state``, vvtlab.design's), never a
    guess from a ``step`` the compiled loop cannot read."""
    state = getattr(ff, "kernel_state", None)
    if not (callable(state) and callable(getattr(ff, "set_kernel_state", None))):
        return None
    kind = state().get("kind")
    return _FF_KINDS.get(kind) if isinstance(kind, str) else None


def _ff_parts(ff: Any, bias: _F | None) -> dict[str, Any]:
    """``tick_loop``'s feedforward arrays (kind 0: the bias alone, or none)."""
    none = {"fkind": 0, "FP": np.zeros(4), "FA": np.zeros((0, 0)), "FB": np.zeros(0),
            "FC": np.zeros(0), "FX0": np.zeros(0), "fx": np.zeros(0),
            "ffl": np.zeros(1, dtype=np.int64)}
    if ff is None:
        return none
    kind = _ff_kind(ff)
    st = ff.kernel_state()
    fp = np.array([float(st.get("gain", 0.0)), float(st["speed_ratio"]),
                   float(st.get("D", 0.0)), 0.0 if bias is None else 1.0])
    parts = {**none, "fkind": kind, "FP": fp,
             "ffl": np.array([1 if st["first"] else 0], dtype=np.int64)}
    if kind == 2:
        parts.update({"FA": np.ascontiguousarray(st["A"], dtype=float),
                      "FB": np.asarray(st["B"], dtype=float).ravel(),
                      "FC": np.asarray(st["C"], dtype=float).ravel(),
                      "FX0": np.asarray(st["x_per_r"], dtype=float).ravel(),
                      "fx": np.array(st["x"], dtype=float).ravel()})
    return parts


def choose_engine(engine: str, plant: Plant, ctrl: Controller | None,
                  ff: Feedforward | None, constant_rpm: bool) -> tuple[bool, str]:
    """``(compiled?, metadata text)`` for ``simulate(..., engine=engine)``.

    Raises
    ------
    EngineUnavailableError
        ``engine="compiled"`` and the compiled engine cannot run this loop.
    """
    if engine == "python":
        return False, "python: asked for (engine='python')"
    ok, version = compiled_available()
    why = compiled_plan(plant, ctrl, ff, constant_rpm) if ok else version
    if why is None:
        return True, f"compiled: {version}"
    if engine == "compiled":
        hint = " (pip install numba)" if not ok else ""
        raise EngineUnavailableError(f"simulate: engine='compiled' cannot run this loop: "
                                     f"{why}{hint}; engine='python' runs it")
    return False, f"python: {why}"


def _intervals(t: _F, ev: _F, i_ev: int) -> tuple[_F, _F]:
    """The lengths and the midpoints of the intervals the loop advances the plant over."""
    out, mids = np.empty(2 * t.size + ev.size), np.empty(2 * t.size + ev.size)
    c = int(kernels()["segments"](t, ev, i_ev, out, mids))
    return out[:c], mids[:c]


def _segments(t: _F, ev: _F, i_ev: int) -> _F:
    return _intervals(t, ev, i_ev)[0]


def _speed_parts(plant: Any, prof: SpeedProfile | None, t: _F, ev: _F, i_ev: int,
                 kind: int, base: _F, rpm: float) -> dict[str, Any]:
    """A varying speed: every interval's speed (the reference's: the profile at the
    interval's midpoint), for the phasers and the EVVT bench the distinct speeds'
    parameter rows and the columns of ``base`` (the rows now) that change
    (``tick_loop``'s ``rpms, ridx, VC, PPT, rs, ivl``); the linear plants take no speed."""
    nco = base.shape[0]
    none = {"rpms": np.zeros(0), "ridx": np.zeros(0, dtype=np.int64),
            "VC": np.zeros(0, dtype=np.int64), "PPT": np.zeros((0, nco, 0)),
            "rs": np.array([float(rpm)]), "ivl": np.zeros(1, dtype=np.int64)}
    if prof is None or prof.constant or kind in (0, 1):
        return none
    rpms = np.asarray(prof(_intervals(t, ev, i_ev)[1]), dtype=float)
    speeds, ridx = np.unique(rpms, return_inverse=True)
    parts = {**none, "rpms": rpms, "ridx": ridx.astype(np.int64).ravel()}
    if kind in (2, 4):                        # phasers, EVVT bench: parameters by speed
        rows = np.asarray(plant.kernel_speed_rows(speeds), dtype=float)  # (n, rows, cols)
        vc = np.flatnonzero(np.any(rows != base[None], axis=(0, 1)))
        parts.update({"VC": vc.astype(np.int64), "PPT": np.ascontiguousarray(rows[:, :, vc])})
    return parts


def _linear_parts(plant: LinearPlant, t: _F, ev: _F, i_ev: int) -> dict[str, Any]:
    st = plant.kernel_state()
    ns, m, p = int(plant.n_states), int(plant.n_inputs), int(plant.n_outputs)
    if st["discrete"]:
        kind = 1
        seg = np.zeros(0, dtype=np.int64)
        phis, gams = np.zeros((0, ns, ns)), np.zeros((0, ns, m))
    else:
        kind = 0
        seg, phis, gams = plant.propagator_table(_segments(t, ev, i_ev))
    return {"kind": kind, "C": np.asarray(st["C"], dtype=float).reshape(p, ns),
            "D": np.asarray(st["D"], dtype=float).reshape(p, m), "clip": bool(st["clip"]),
            "ylo": np.asarray(st["ylo"], dtype=float), "yhi": np.asarray(st["yhi"], dtype=float),
            "x": np.array(st["x"], dtype=float), "uh": np.array(st["uh"], dtype=float),
            "ist": np.array([0, int(st["k"]), int(bool(st["latched"]))],  # type: ignore[call-overload]
                            dtype=np.int64),
            "fst": np.array([float(st["T"])]),  # type: ignore[arg-type]
            "Phis": phis, "Gams": gams, "seg": seg,
            "A": np.asarray(st["A"], dtype=float).reshape(ns, ns),
            "B": np.asarray(st["B"], dtype=float).reshape(ns, m)}


def _no_evvt() -> dict[str, Any]:
    return {"EN": np.zeros(0, dtype=np.int64), "EH": np.zeros(0), "ECO": np.zeros((0, 25))}


def _evvt_parts(plant: EVVTModel | EVVTBench, t: _F, ev: _F, i_ev: int, rpm: float,
                m: int, p: int) -> dict[str, Any]:
    parts = _no_linear(p, m)
    if isinstance(plant, EVVTModel):
        st = plant.kernel_state()
        seg, ns, hs, co = plant.step_table(_segments(t, ev, i_ev))
        parts.update({"kind": 3, "seg": seg, "EN": ns, "EH": hs, "ECO": co})
    else:
        st = plant.kernel_state(rpm)
        parts.update({"kind": 4, **_no_evvt()})
    parts.update({"x": np.array(st["x"], dtype=float),
                  "fst": np.array(st["params"], dtype=float)})
    return parts


def _no_phasers() -> dict[str, Any]:
    return {"PP": np.zeros((0, N_P)), "H": np.zeros((0, 1)), "NH": np.zeros(0, dtype=np.int64),
            "XS": np.zeros((0, 16)), "IS": np.zeros((0, 6), dtype=np.int64),
            "PQ": np.zeros((0, 2, 1)), "NRM": np.zeros((0, 1)), "CK": np.zeros((0, 1)),
            "CV": np.zeros((0, 1, 6))}


def _no_linear(p: int, m: int) -> dict[str, Any]:
    return {"C": np.zeros((p, 0)), "D": np.zeros((p, m)), "clip": False, "ylo": np.zeros(p),
            "yhi": np.zeros(p), "x": np.zeros(0), "uh": np.zeros(m),
            "ist": np.zeros(3, dtype=np.int64), "fst": np.zeros(1),
            "Phis": np.zeros((0, 0, 0)), "Gams": np.zeros((0, 0, m)),
            "seg": np.zeros(0, dtype=np.int64), "A": np.zeros((0, 0)), "B": np.zeros((0, m))}


#: Blocks of normals drawn ahead per phaser at most (64 k normals: a few hundred
#: seconds of a bench run); a run that needs more takes them as it runs out.
_AHEAD_MAX = 64


class _Normals:
    """The normals of one phaser as the reference draws them: what is left of its block,
    then blocks of 1024 from its generator, taken in order.  Blocks are drawn ahead
    (so the compiled loop rarely stops for one); at the end the generator is put back to
    the state after the last block the run took from, so its state is the reference's."""

    def __init__(self, core: Any, left: list[float], ahead: int) -> None:
        self.core, self.left = core, np.asarray(left, dtype=float)
        self.blocks: list[_F] = []
        self.states: list[dict[str, Any]] = []    # the generator before each block
        self.draw(ahead)

    def draw(self, k: int) -> list[_F]:
        new = []
        for _ in range(k):
            self.states.append(self.core.generator_state())
            new.append(self.core.draw_normal_block())
        self.blocks += new
        return new

    @property
    def total(self) -> int:
        return self.left.size + 1024 * len(self.blocks)

    def stack(self) -> _F:
        """Popped from the end: what was left, then block 0, block 1, ..."""
        return np.concatenate([*self.blocks[::-1], self.left])

    def finish(self, remaining: int) -> list[float]:
        """After the run (``remaining`` normals not taken): put the generator back and
        return what is left of the block the reference would be in."""
        taken = self.total - remaining
        if taken <= self.left.size:
            used, rest = 0, self.left[:self.left.size - taken]
        else:
            used = -(-(taken - self.left.size) // 1024)
            r = taken - self.left.size - 1024 * (used - 1)
            rest = self.blocks[used - 1][:1024 - r]
        if used < len(self.blocks):
            self.core.set_generator_state(self.states[used])
        return [float(v) for v in rest]


def _phaser_parts(cores: list[Any], n_calls: int) -> dict[str, Any]:
    """The phasers' arrays; ``n_calls`` bounds the pending-command queue and the
    intervals integrated."""
    st = [c.kernel_state() for c in cores]
    nco = len(st)
    nh = np.array([len(s["harmonics"]) for s in st], dtype=np.int64)
    harm = np.zeros((nco, max(1, int(nh.max()))))
    for j, s in enumerate(st):
        harm[j, :nh[j]] = s["harmonics"]
    cap_q = n_calls + max(len(s["pending"]) for s in st) + 1
    pq = np.zeros((nco, 2, cap_q))
    is_ = np.zeros((nco, 6), dtype=np.int64)
    ck, cv = np.zeros((nco, _CACHE_ROWS)), np.zeros((nco, _CACHE_ROWS, 6))
    normals = []
    for s, core in zip(st, cores, strict=True):
        # about two normals per interval (drift, noise) and one interval per call
        need = 2 * n_calls + 8 - len(s["normals"])
        normals.append(_Normals(core, s["normals"], min(_AHEAD_MAX, max(0, -(-need // 1024)))))
    nrm = np.zeros((nco, max(1, max(nm.total for nm in normals))))
    for j, s in enumerate(st):
        for i, (te, ue) in enumerate(s["pending"]):
            pq[j, 0, i], pq[j, 1, i] = te, ue
        is_[j, 1] = len(s["pending"])
        nrm[j, :normals[j].total] = normals[j].stack()
        is_[j, 2] = normals[j].total
        for i, (key, val) in enumerate(s["cache"].items()):
            ck[j, i], cv[j, i] = key, val
        is_[j, 3] = len(s["cache"])
    return {"PP": np.array([s["params"] for s in st], dtype=float), "H": harm, "NH": nh,
            "XS": np.array([[*s["state"], np.nan] for s in st], dtype=float), "IS": is_,
            "PQ": pq, "NRM": nrm, "CK": ck, "CV": cv, "normals": normals}


def _phasers_back(cores: list[Any], parts: dict[str, Any]) -> None:
    is_, pq, ck, cv = parts["IS"], parts["PQ"], parts["CK"], parts["CV"]
    for j, core in enumerate(cores):
        head, tail = int(is_[j, 0]), int(is_[j, 1])
        cache = {float(ck[j, i]): (int(cv[j, i, 0]), *(float(v) for v in cv[j, i, 1:]))
                 for i in range(int(is_[j, 3]))}
        core.set_kernel_state(parts["XS"][j, :15].tolist(),
                              [(float(pq[j, 0, i]), float(pq[j, 1, i]))
                               for i in range(head, tail)],
                              parts["normals"][j].finish(int(is_[j, 2])), cache)


def _refill(cores: list[Any], parts: dict[str, Any]) -> None:
    """More blocks of normals for each phaser that ran out, below what it had left at
    the start of the tick (popped from the end: what was left, then the blocks)."""
    is_, old = parts["IS"], parts["NRM"]
    more = {j: parts["normals"][j].draw(16) for j in range(len(cores)) if is_[j, 4]}
    size = max(int(is_[j, 2]) + 1024 * len(more.get(j, ())) for j in range(len(cores)))
    nrm = np.zeros((len(cores), max(size, old.shape[1])))
    for j in range(len(cores)):
        left = old[j, :int(is_[j, 2])]
        both = np.concatenate([*more[j][::-1], left]) if j in more else left
        nrm[j, :both.size] = both
        is_[j, 2] = both.size
        is_[j, 4] = 0
    parts["NRM"] = nrm


def _schedule_table(ctrl: Any, schedule: Any, rpm_t: _F) -> tuple[_F, NDArray[np.int64]]:
    """A gain-scheduled controller's ``[[C, D], [A, B]]`` at each distinct tick speed
    (``schedule(rpm)`` then its kernel state, as the reference moves it) and each tick's
    row (``tick_loop``'s ``MCT, cix``); the controller is left at the last tick's point,
    where the reference leaves it."""
    speeds, cix = np.unique(rpm_t, return_inverse=True)
    rows = []
    for r in speeds:
        schedule(float(r))
        A, B, C, D, _ = _ctrl_matrices(ctrl)  # type: ignore[misc]
        rows.append(np.block([[C, D], [A, B]]))
    schedule(float(rpm_t[-1]))
    return np.ascontiguousarray(np.stack(rows), dtype=float), cix.astype(np.int64).ravel()


def run_compiled(plant: Plant, ctrl: Controller | None, bias: _F | None, *,
                 t: _F, ref: _F, ev_t: _F, i_ev: int, y_held: _F, rpm: float,
                 quantization: float, delayed: bool, record_states: bool,
                 out: dict[str, _F], prof: SpeedProfile | None = None,
                 ff: Any = None, rpm_t: _F | None = None, schedule: Any = None) -> int:
    """Run the ticks on the compiled engine, filling ``out``'s ``(N, ·)`` buffers
    (``phase``, ``measured``, ``command``, ``raw``, ``ff``, ``event_phase``,
    ``event_measured``, ``states``); returns the number of events sampled.  ``prof``:
    the engine speed when it varies (phasers and linear plants), else ``rpm``; ``ff``:
    a feedforward with a compiled kind (:func:`compiled_plan`) besides the ``bias``,
    ``rpm_t`` the speed at each tick it takes; ``schedule``: ``schedule(rpm)`` of a
    gain-scheduled controller (:func:`vvtlab.simulation._scheduling.scheduler`), run
    at each tick's speed in ``rpm_t``."""
    kern = kernels()
    m, p = int(plant.n_inputs), int(plant.n_outputs)
    lo = np.asarray(plant.input_limits[0], dtype=float).reshape(m)
    hi = np.asarray(plant.input_limits[1], dtype=float).reshape(m)
    bounded = bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))
    mats = None if ctrl is None or isinstance(ctrl, LinearController) else \
        _ctrl_matrices(ctrl)
    if isinstance(ctrl, LinearController):
        mc = np.ascontiguousarray(ctrl._M, dtype=float)
        xc = np.array(ctrl._xs if ctrl.scalar else ctrl.x, dtype=float)
    elif mats is not None:                 # [[C, D], [A, B]], as LinearController's
        A, B, C, D, x0 = mats
        mc = np.ascontiguousarray(np.block([[C, D], [A, B]]), dtype=float)
        xc = x0.copy()
    else:
        mc, xc = np.zeros((1, 1)), np.zeros(0)
    ticks_rpm = (np.full(t.size, float(rpm)) if rpm_t is None
                 else np.ascontiguousarray(rpm_t, dtype=float))
    mct, cix = np.zeros((0, 1, 1)), np.zeros(0, dtype=np.int64)
    if schedule is not None and mats is not None:
        mct, cix = _schedule_table(ctrl, schedule, ticks_rpm)
    ev = np.concatenate([ev_t, [np.inf]])
    cores: list[Any] = []
    if isinstance(plant, LinearPlant):
        parts = {**_linear_parts(plant, t, ev, i_ev), **_no_phasers(), **_no_evvt()}
    elif isinstance(plant, EVVTModel | EVVTBench):
        parts = {**_evvt_parts(plant, t, ev, i_ev, rpm, m, p), **_no_phasers()}
    elif isinstance(plant, EVVTLinear):
        st = plant.kernel_state()
        seg, phis, gams = plant.propagator_table(_segments(t, ev, i_ev))
        parts = {**_no_linear(p, m), **_no_phasers(), **_no_evvt(), "kind": 5,
                 "C": np.asarray(st["c"], dtype=float).reshape(1, 4), "D": np.zeros((1, 2)),
                 "x": np.array(st["x"], dtype=float), "uh": np.zeros(2),
                 "fst": np.array([float(st["torque"])]),  # type: ignore[arg-type]
                 "seg": seg, "Phis": phis, "Gams": gams}
    else:
        cores = list(plant.phaser_cores())  # type: ignore[attr-defined]
        parts = {**_no_linear(p, m), **_phaser_parts(cores, t.size + ev_t.size),
                 **_no_evvt(), "kind": 2}
    sp = _speed_parts(plant, prof, t, ev, i_ev, parts["kind"],
                      parts["fst"][None] if parts["kind"] == 4 else parts["PP"], float(rpm))
    varying = sp["rpms"].size > 0 and parts["kind"] == 2   # (only phasers draw normals)
    fp = _ff_parts(ff, bias)
    nc, ns = xc.size, parts["x"].size
    states = out["states"] if record_states else np.zeros((0, max(ns, 4 * len(cores))))
    carry = np.zeros((4, p))
    carry[0] = np.asarray(y_held, dtype=float).reshape(p)
    iev = np.array([i_ev], dtype=np.int64)
    work = (np.empty(2 * nc + p + 1), np.empty(max(ns, fp["fx"].size) + 1), np.empty(6),
            np.empty(p), np.empty(m), np.empty((4, p)), np.empty(nc), np.empty_like(parts["XS"]),
            np.empty_like(parts["IS"]),
            *((np.empty_like(parts["PP"]), np.empty_like(parts["CK"]),
               np.empty_like(parts["CV"])) if varying else
              (parts["PP"][:0], parts["CK"][:0], parts["CV"][:0])),
            np.empty_like(fp["fx"]))
    k0, status = 0, 1
    while status != 0:
        k0, status = kern["tick_loop"](
            k0, t, ref, ev, carry, iev, ctrl is not None, delayed, float(quantization),
            bounded, lo, hi, mc, xc, mct, cix, bias is not None or ff is not None,
            np.zeros(m) if bias is None else bias, float(rpm), sp["rpms"], sp["ridx"],
            sp["VC"], sp["PPT"], sp["rs"], sp["ivl"], fp["fkind"], fp["FP"], fp["FA"],
            fp["FB"], fp["FC"], fp["FX0"], fp["fx"], fp["ffl"], ticks_rpm, parts["kind"],
            parts["C"], parts["D"], parts["clip"], parts["ylo"], parts["yhi"], parts["x"],
            parts["uh"], parts["ist"], parts["fst"], parts["Phis"], parts["Gams"],
            parts["seg"], parts["A"], parts["B"], parts["PP"], parts["H"], parts["NH"],
            parts["XS"], parts["IS"], parts["PQ"], parts["NRM"], parts["CK"], parts["CV"],
            parts["EN"], parts["EH"], parts["ECO"], out["phase"], out["measured"],
            out["command"], out["raw"], out["ff"], out["event_phase"], out["event_measured"],
            states, record_states, *work)
        if status != 0:
            _refill(cores, parts)
    if isinstance(plant, LinearPlant):
        plant.set_kernel_state(parts["x"], parts["uh"], int(parts["ist"][1]),
                               bool(parts["ist"][2]))
    elif isinstance(plant, EVVTModel | EVVTBench):
        plant.set_kernel_state(parts["x"].tolist(), float(sp["rs"][0]))
    elif isinstance(plant, EVVTLinear):
        plant.set_kernel_state(parts["x"])
    else:
        if varying:                        # the speed first: it empties the step cache
            plant.set_kernel_speed(float(sp["rs"][0]))  # type: ignore[attr-defined]
        _phasers_back(cores, parts)
    if isinstance(ctrl, LinearController):
        ctrl.x = xc.copy()
        ctrl._xs = [float(v) for v in xc]
    elif ctrl is not None:
        ctrl.set_kernel_state(xc.copy())  # type: ignore[attr-defined]
    if ff is not None:
        ff.set_kernel_state(fp["fx"].copy(), float(t[-1]))
    return int(iev[0])
