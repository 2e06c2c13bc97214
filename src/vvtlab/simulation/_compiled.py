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

from vvtlab.plants import LinearPlant, Plant
from vvtlab.simulation._controller import Controller, Feedforward, LinearController

__all__ = ["Engine", "EngineUnavailableError", "choose_engine", "compiled_available",
           "run_compiled"]

#: What ``simulate(..., engine=...)`` takes.
Engine: TypeAlias = Literal["auto", "compiled", "python"]
ENGINES: tuple[str, ...] = get_args(Engine)

_F = NDArray[np.float64]


class EngineUnavailableError(RuntimeError):
    """``engine="compiled"`` was asked for but cannot run this loop (the message says why:
    numba is not installed, or a part of the loop has no compiled step)."""


_STATUS: tuple[bool, str] | None = None


def compiled_available() -> tuple[bool, str]:
    """``(True, "numba 0.6x")`` when the compiled engine can run, else
    ``(False, why)``; numba is imported (and the kernels loaded) once per process."""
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
    del constant_rpm  # the linear plants do not depend on the speed
    if not isinstance(plant, LinearPlant):
        return f"the plant {type(plant).__name__} has no compiled step"
    if ctrl is not None and not isinstance(ctrl, LinearController):
        return f"the controller {type(ctrl).__name__} has no compiled step"
    if ff is not None:
        return f"the feedforward {type(ff).__name__} has no compiled step"
    return None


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


def run_compiled(plant: Plant, ctrl: LinearController | None, bias: _F | None, *,
                 t: _F, ref: _F, ev_t: _F, i_ev: int, y_held: _F, quantization: float,
                 delayed: bool, record_states: bool, out: dict[str, _F]) -> int:
    """Run the ticks on the compiled engine, filling ``out``'s ``(N, ·)`` buffers
    (``phase``, ``measured``, ``command``, ``raw``, ``ff``, ``event_phase``,
    ``event_measured``, ``states``); returns the number of events sampled."""
    assert isinstance(plant, LinearPlant)
    k = kernels()
    m, p = int(plant.n_inputs), int(plant.n_outputs)
    lo = np.asarray(plant.input_limits[0], dtype=float).reshape(m)
    hi = np.asarray(plant.input_limits[1], dtype=float).reshape(m)
    bounded = bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))
    if ctrl is not None:
        mc = np.ascontiguousarray(ctrl._M, dtype=float)
        xc = np.array(ctrl._xs if ctrl.scalar else ctrl.x, dtype=float)
    else:
        mc, xc = np.zeros((1, 1)), np.zeros(0)
    has_ff = bias is not None
    ev = np.concatenate([ev_t, [np.inf]])
    st = plant.kernel_state()
    ns = int(plant.n_states)
    x = np.array(st["x"], dtype=float)
    uh = np.array(st["uh"], dtype=float)
    ist = np.array([0, int(st["k"]), int(bool(st["latched"]))], dtype=np.int64)  # type: ignore[call-overload]
    fst = np.array([float(st["T"])])  # type: ignore[arg-type]
    if st["discrete"]:
        kind = 1
        seg = np.zeros(0, dtype=np.int64)
        phis, gams = np.zeros((0, ns, ns)), np.zeros((0, ns, m))
    else:
        kind = 0
        seg, phis, gams = plant.propagator_table(k["segments"](t, ev, i_ev))
    states = out["states"] if record_states else np.zeros((0, ns))
    n_ev = k["tick_loop"](
        t, ref, ev, i_ev, np.array(y_held, dtype=float).reshape(p), ctrl is not None,
        delayed, float(quantization), bounded, lo, hi, mc, xc, has_ff,
        np.zeros(m) if bias is None else bias, kind,
        np.asarray(st["C"], dtype=float).reshape(p, ns),
        np.asarray(st["D"], dtype=float).reshape(p, m), bool(st["clip"]),
        np.asarray(st["ylo"], dtype=float), np.asarray(st["yhi"], dtype=float),
        x, uh, ist, fst, phis, gams, seg,
        np.asarray(st["A"], dtype=float).reshape(ns, ns),
        np.asarray(st["B"], dtype=float).reshape(ns, m),
        out["phase"], out["measured"], out["command"], out["raw"], out["ff"],
        out["event_phase"], out["event_measured"], states, record_states)
    plant.set_kernel_state(x, uh, int(ist[1]), bool(ist[2]))
    if ctrl is not None:
        ctrl.x = xc.copy()
        ctrl._xs = [float(v) for v in xc]
    return int(n_ev)
