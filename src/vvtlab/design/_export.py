"""Export of discrete controllers: C (header + source), a JSON model form and MATLAB .mat.

The C pair is what an ECU build includes: ``<name>.h`` declares the state struct and
the ``init`` / ``step`` functions (include-guarded, no other includes, safe to include
from any number of translation units); ``<name>.c`` holds the coefficients with
internal linkage (``static const``) and the two function definitions, so several
exported controllers (different ``name``) link into one program.

Output limits and anti-windup
-----------------------------
With ``limits=(lo, hi)`` the step function clamps ``u`` to ``[lo, hi]`` and feeds the
clamped value back into the state update (observer form of Astrom & Rundqwist, 1989):

    v = C x + D e;  u = clamp(v, lo, hi);  x+ = A x + B e + L (u - v)

The limits live in the state struct (``s->lo``, ``s->hi``, set by ``<name>_init`` to the
exported values), as does the switch ``s->anti_windup`` (1; 0 makes ``L = 0``, a plain
clamp): an application, or the FMU's tunable parameters, may change them between ticks.

While the output is inside the limits ``u = v`` and the controller is the linear one
bit for bit.  ``L`` (computed here, written as a constant) is

- ``B D^-1`` (Hanus conditioning) when ``D`` is square and invertible and the
  controller's zeros ``eig(A - B D^-1 C)`` are inside the unit circle: the state is
  then exactly the state of the linear controller driven by the error that would
  have produced the clamped output (``e' = e + D^-1 (u - v)``, so ``C x + D e' = u``);
- otherwise (e.g. strictly proper LQG/OCC controllers, ``D = 0``) the steady-state
  Kalman gain of the pair ``(A, C)`` with identity weights, which makes ``A - L C``
  Schur stable: in saturation the controller state tracks the clamped output
  instead of integrating the error.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

import control
import numpy as np
import scipy.io
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_choice, is_discrete
from vvtlab.design._discrete import Method, discretize
from vvtlab.io import atomic_path, atomic_write_text, model_to_dict

__all__ = ["CExport", "Language", "Precision", "anti_windup_gain", "c_name", "export_c",
           "export_controller", "export_json", "export_mat"]

Language = Literal["c", "json", "mat"]
Precision = Literal["double", "float"]
_LANGS: tuple[str, ...] = get_args(Language)
_PRECISIONS: tuple[str, ...] = get_args(Precision)
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: float's normal range in magnitude (IEEE 754 binary32): a coefficient outside it is
#: written as an infinite, a zero or a subnormal with a few significant bits.
FLOAT_NORMAL = (float(np.finfo(np.float32).tiny), float(np.finfo(np.float32).max))

DIFFERENCE_EQUATION = "u[k] = C x[k] + D e[k]; x[k+1] = A x[k] + B e[k]; x[0] = 0"
CLAMPED_EQUATION = ("v = C x[k] + D e[k]; u[k] = clamp(v, lo, hi); "
                    "x[k+1] = A x[k] + B e[k] + L (u[k] - v); x[0] = 0")


@dataclass(frozen=True)
class CExport:
    """The generated C pair (see :func:`export_c`).

    Attributes
    ----------
    header, source : str
        Text of ``<name>.h`` and ``<name>.c`` (the source includes ``header_name``).
    header_name : str
        File name the source includes, ``<name>.h`` by default.
    anti_windup : str or None
        ``"conditioning"`` or ``"observer"`` when limits were given (module notes).
    """

    header: str
    source: str
    header_name: str
    anti_windup: str | None = None


def c_name(path: str | os.PathLike[str]) -> str:
    """C identifier prefix derived from an output file's name (its stem).

    Characters that cannot appear in a C identifier become ``_``; a stem that
    starts with a digit gets the prefix ``vvt_``.  Two controllers written to
    different files (``k.c``, ``k_f32.c``) so get different symbols and include
    guards and link into one program.

    Examples
    --------
    >>> from vvtlab.design import c_name
    >>> c_name("out/k_f32.c"), c_name("K.fmu"), c_name("2nd-try.c")
    ('k_f32', 'K', 'vvt_2nd_try')
    """
    stem = Path(os.fspath(path)).name.split(".")[0]
    ident = re.sub(r"[^A-Za-z0-9_]", "_", stem)
    if not ident:
        return "vvt_ctrl"
    return ident if _NAME.match(ident) else f"vvt_{ident}"


def _discrete(controller: Any, dt: float | None, method: Method) -> control.StateSpace:
    if isinstance(controller, control.TransferFunction):
        controller = control.ss(controller)
    if not isinstance(controller, control.StateSpace):
        raise TypeError(f"controller must be a control.StateSpace or TransferFunction, got "
                        f"{type(controller).__name__}")
    if is_discrete(controller):
        if dt is not None and abs(float(controller.dt) - dt) > 1e-12 * dt:
            raise ValueError(f"controller is discrete with dt={controller.dt}, not dt={dt}")
        return controller
    if dt is None:
        raise ValueError("dt is required to export a continuous controller (e.g. 0.005; "
                         "the CLI's --dt)")
    return discretize(controller, dt, method=method)


def _matrices(k: control.StateSpace) -> tuple[NDArray[np.float64], ...]:
    A, B, C, D = (np.asarray(m, dtype=float) for m in (k.A, k.B, k.C, k.D))
    for label, m in (("A", A), ("B", B), ("C", C), ("D", D)):
        if not np.all(np.isfinite(m)):
            raise ValueError(f"controller matrix {label} contains NaN or Inf")
    return A, B, C, D


def anti_windup_gain(controller: control.StateSpace) -> tuple[NDArray[np.float64], str]:
    """Anti-windup gain ``L`` (n, nu) of a discrete controller and the scheme's name.

    Returns ``(B D^-1, "conditioning")`` when ``D`` is invertible and
    ``A - B D^-1 C`` is Schur stable, else ``(L, "observer")`` with ``L`` the
    steady-state Kalman gain of ``(A, C)`` (identity weights).  See the module notes.

    Examples
    --------
    >>> import control
    >>> from vvtlab.design import anti_windup_gain, discretize, pi_controller
    >>> L, scheme = anti_windup_gain(discretize(pi_controller(0.5, 5.0), 0.005))
    >>> scheme, L.shape
    ('conditioning', (1, 1))
    """
    A, B, C, D = _matrices(controller)
    n, nu = A.shape[0], D.shape[0]
    if n == 0:
        return np.zeros((0, nu)), "conditioning"
    if D.shape[0] == D.shape[1] and np.linalg.cond(D) < 1e12:
        L = B @ np.linalg.inv(D)
        if np.max(np.abs(np.linalg.eigvals(A - L @ C))) < 1.0 - 1e-9:
            return L, "conditioning"
    try:
        P = scipy.linalg.solve_discrete_are(A.T, C.T, np.eye(n), np.eye(nu))
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ValueError("limits: no anti-windup gain for this controller (the pair (A, C) "
                         f"is not detectable: {exc}); export it without limits") from exc
    L = A @ P @ C.T @ np.linalg.inv(np.eye(nu) + C @ P @ C.T)
    return L, "observer"


def _limits(limits: tuple[ArrayLike, ArrayLike] | None, nu: int) -> tuple[np.ndarray, ...] | None:
    if limits is None:
        return None
    try:
        lo_in, hi_in = limits
    except (TypeError, ValueError) as exc:
        raise ValueError(f"limits must be a (lo, hi) pair, got {limits!r}") from exc
    lo = np.broadcast_to(np.asarray(lo_in, dtype=float).ravel(), (nu,)) \
        if np.size(lo_in) in (1, nu) else None
    hi = np.broadcast_to(np.asarray(hi_in, dtype=float).ravel(), (nu,)) \
        if np.size(hi_in) in (1, nu) else None
    if lo is None or hi is None:
        raise ValueError(f"limits: lo and hi must be scalars or have {nu} entries (one per "
                         f"output), got {limits!r}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
        raise ValueError(f"limits: need finite lo < hi, got lo={lo.tolist()}, hi={hi.tolist()}")
    return lo, hi


class _Writer:
    """Formats numbers and arrays for one precision."""

    def __init__(self, precision: str, name: str, *, where: str = "export_c") -> None:
        self.real = f"{name}_real"
        self.float = precision == "float"
        self.where = where
        self.prefix = f"{name}_"

    def check(self, label: str, mat: np.ndarray) -> None:
        """Refuse, in float, a coefficient outside float's normal range (zero is fine)."""
        if not self.float:
            return
        arr = np.asarray(mat, dtype=float)
        mag = np.abs(arr)
        bad = np.flatnonzero((mag.ravel() > FLOAT_NORMAL[1])
                             | ((mag.ravel() < FLOAT_NORMAL[0]) & (mag.ravel() != 0.0)))
        if bad.size:
            idx = np.unravel_index(int(bad[0]), arr.shape) if arr.ndim else ()
            at = f"{label}[{', '.join(str(int(i)) for i in idx)}]" if idx else label
            value = float(arr.ravel()[bad[0]])
            raise ValueError(
                f"{self.where}: precision='float': coefficient {at} = {value!r} "
                f"is outside float's normal range ({FLOAT_NORMAL[0]:.3g} to "
                f"{FLOAT_NORMAL[1]:.3g} in magnitude, or 0); it would be written as "
                f"{'an infinity' if mag.ravel()[bad[0]] > 1 else 'zero or a subnormal'}: "
                "export in double, or rescale the signals")

    def num(self, v: float) -> str:
        s = repr(float(v))
        s = s if ("e" in s or "." in s or "n" in s) else s + ".0"
        return s + "f" if self.float else s

    def array(self, name: str, mat: np.ndarray, shape: tuple[int, ...] | None = None) -> str:
        label = name[len(self.prefix):] if name.startswith(self.prefix) else name
        arr = np.asarray(mat, dtype=float)
        self.check(label, arr.reshape(shape) if shape is not None else arr)
        flat = arr.ravel()
        body = ", ".join(self.num(v) for v in flat)
        return f"static const {self.real} {name}[{flat.size}] = {{{body}}};\n"


def _signals(k: control.StateSpace) -> str:
    ins, outs = ", ".join(k.input_labels), ", ".join(k.output_labels)
    return f"{ins} -> {outs}"


def _struct(name: str, nx: int, nu: int, clamped: bool) -> str:
    """The state struct: the state, and with limits the limits (and the anti-windup switch),
    which an application may change between ticks."""
    fields = f"{name}_real x[{max(nx, 1)}];"
    if clamped:
        fields += f" {name}_real lo[{nu}]; {name}_real hi[{nu}];"
        if nx:
            fields += " int anti_windup;"
    return f"typedef struct {{ {fields} }} {name}_state;\n\n"


def _header(name: str, k: control.StateSpace, precision: str, w: _Writer,
            lim: tuple[np.ndarray, ...] | None, what: str) -> str:
    up = name.upper()
    nx, ne, nu = k.nstates, k.ninputs, k.noutputs
    law = CLAMPED_EQUATION if lim is not None else DIFFERENCE_EQUATION
    init_extra = ("; set the limits lo, hi to the exported ones and anti_windup to 1 "
                  "(0: L = 0, a plain clamp)" if lim is not None and nx else
                  "; set the limits lo, hi to the exported ones" if lim is not None else "")
    lines = [
        f"/* {name}.h: {what} generated by vvtlab ({_signals(k)}"
        + ("; e = r - y" if what.endswith("controller") else "") + ").\n",
        f" * dt = {float(k.dt)!r} s; {law}.\n",
        f" * Arithmetic in {precision}; no allocation, no library calls. */\n",
        f"#ifndef {up}_H\n#define {up}_H\n\n",
        "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n",
        f"#define {up}_NX {nx}\n#define {up}_NE {ne}\n#define {up}_NU {nu}\n",
        f"#define {up}_DT {w.num(float(k.dt))}\n\n",
        f"typedef {precision} {name}_real;\n\n",
        _struct(name, nx, nu, lim is not None),
        f"/* zero the state{init_extra} */\nvoid {name}_init({name}_state *s);\n",
        f"/* one tick: u = f(x, e), then the state update */\n"
        f"void {name}_step({name}_state *s, const {name}_real e[{ne}], {name}_real u[{nu}]);\n",
    ]
    if ne == 1 and nu == 1:
        lines.append(f"/* SISO convenience: returns u */\n"
                     f"{name}_real {name}_step1({name}_state *s, {name}_real e);\n")
    lines.append(f"\n#ifdef __cplusplus\n}}\n#endif\n\n#endif /* {up}_H */\n")
    return "".join(lines)


def _step_body(name: str, nx: int, ne: int, nu: int, w: _Writer, clamped: bool) -> list[str]:
    r = w.real
    out = [f"void {name}_step({name}_state *s, const {r} e[{ne}], {r} u[{nu}])\n{{\n",
           "    int i, j;\n"]
    if nx:
        out.append(f"    {r} xn[{nx}];\n")
    track = clamped and nx > 0  # a static gain has no state to keep consistent
    if track:
        out.append(f"    {r} du[{nu}];\n")
    out.append(f"    for (i = 0; i < {nu}; ++i) {{\n        {r} acc = {w.num(0.0)};\n")
    if nx:
        out.append(f"        for (j = 0; j < {nx}; ++j) acc += {name}_C[i * {nx} + j] * s->x[j];\n")
    out.append(f"        for (j = 0; j < {ne}; ++j) acc += {name}_D[i * {ne} + j] * e[j];\n")
    if clamped:
        out.append("        u[i] = acc < s->lo[i] ? s->lo[i] : (acc > s->hi[i] ? s->hi[i] : acc);\n"
                   + (f"        du[i] = s->anti_windup ? u[i] - acc : {w.num(0.0)};\n"
                      if track else "") + "    }\n")
    else:
        out.append("        u[i] = acc;\n    }\n")
    if nx:
        out.append(f"    for (i = 0; i < {nx}; ++i) {{\n        {r} acc = {w.num(0.0)};\n"
                   f"        for (j = 0; j < {nx}; ++j) acc += {name}_A[i * {nx} + j] * s->x[j];\n"
                   f"        for (j = 0; j < {ne}; ++j) acc += {name}_B[i * {ne} + j] * e[j];\n")
        if clamped:
            out.append(f"        for (j = 0; j < {nu}; ++j) "
                       f"acc += {name}_L[i * {nu} + j] * du[j];\n")
        out.append("        xn[i] = acc;\n    }\n"
                   f"    for (i = 0; i < {nx}; ++i) s->x[i] = xn[i];\n")
    elif not clamped:
        out.append("    (void)s;\n")
    out.append("}\n")
    return out


def export_c(controller: control.StateSpace | control.TransferFunction, *,
             dt: float | None = None, method: Method = "tustin", name: str = "vvt_ctrl",
             precision: Precision = "double",
             limits: tuple[ArrayLike, ArrayLike] | None = None,
             header_name: str | None = None,
             what: Literal["controller", "model"] = "controller") -> CExport:
    """C99 header and source of a discrete controller (no allocation, no libm).

    Parameters
    ----------
    controller : control.StateSpace or control.TransferFunction
        ``e -> u`` controller; a continuous one is discretized at ``dt`` by ``method``.
    dt : float, optional
        Tick in s; required for a continuous controller, checked for a discrete one.
    method : {"tustin", "zoh"}
        Discretization method for a continuous controller.
    name : str
        C identifier prefix: the header declares ``<name>_real``, ``<name>_state``,
        ``<name>_init`` and ``<name>_step`` (and ``<name>_step1`` for SISO); the include
        guard is ``<NAME>_H``. ``vvtlab export`` takes it from the output file's name
        (:func:`c_name`), so two exports link into one program.
    precision : {"double", "float"}
        C type of the state, coefficients and arithmetic (``<name>_real``).
    limits : (lo, hi), optional
        Output limits (scalars, or one per output): the output is clamped and the
        state kept consistent with the clamped output (module notes: anti-windup).
    header_name : str, optional
        File name the source ``#include``-s (default ``<name>.h``).
    what : {"controller", "model"}
        What the header's first line calls it: a ``controller`` (``e -> u``) or
        a discrete ``model`` (an identified plant, ``u -> phase``); the code is the same.

    Returns
    -------
    CExport
        ``void <name>_init(<name>_state *s)`` zeroes the state;
        ``void <name>_step(<name>_state *s, const <name>_real e[NE], <name>_real u[NU])``
        computes ``u[k] = C x[k] + D e[k]`` and then ``x[k+1] = A x[k] + B e[k]``
        (same order as :class:`vvtlab.design.DiscreteController`). Coefficients are
        written with ``repr`` precision, so in double they round-trip bit for bit.

    Examples
    --------
    >>> import control
    >>> from vvtlab.design import export_c
    >>> c = export_c(control.tf([0.2, 0.1], [1, 0]), dt=0.005, limits=(0.0, 5.0))
    >>> "vvt_ctrl_step" in c.header, c.anti_windup
    (True, 'conditioning')
    """
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"name must be a C identifier, got {name!r}")
    check_choice(precision, "export_c: precision", _PRECISIONS)
    check_choice(what, "export_c: what", ("controller", "model"))
    what_text = "discrete controller" if what == "controller" else "discrete model"
    k = _discrete(controller, dt, method)
    A, B, C, D = _matrices(k)
    nx, ne, nu = A.shape[0], D.shape[1], D.shape[0]
    lim = _limits(limits, nu)
    w = _Writer(precision, name)
    hname = header_name or f"{name}.h"
    if not re.match(r"^[A-Za-z0-9_.\-]+$", hname):
        raise ValueError(f"header_name must be a plain file name, got {hname!r}")
    src = [f"/* {name}.c: generated by vvtlab; see {hname}. */\n",
           f"#include \"{hname}\"\n\n"]
    if nx:
        src += [w.array(f"{name}_A", A), w.array(f"{name}_B", B), w.array(f"{name}_C", C)]
    src.append(w.array(f"{name}_D", D))
    scheme = None
    if lim is not None:
        L, scheme = anti_windup_gain(k)
        src += [f"/* anti-windup ({scheme}): x+ = A x + B e + L (u - v) */\n",
                w.array(f"{name}_LO", lim[0]), w.array(f"{name}_HI", lim[1])]
        if nx:
            src.append(w.array(f"{name}_L", L))
    init = (f"\nvoid {name}_init({name}_state *s)\n{{\n    int i;\n"
            f"    for (i = 0; i < {max(nx, 1)}; ++i) s->x[i] = {w.num(0.0)};\n")
    if lim is not None:
        init += (f"    for (i = 0; i < {nu}; ++i) {{ s->lo[i] = {name}_LO[i]; "
                 f"s->hi[i] = {name}_HI[i]; }}\n" + ("    s->anti_windup = 1;\n" if nx else ""))
    src.append(init + "}\n\n")
    src += _step_body(name, nx, ne, nu, w, lim is not None)
    if ne == 1 and nu == 1:
        src.append(f"\n{w.real} {name}_step1({name}_state *s, {w.real} e)\n{{\n"
                   f"    {w.real} u;\n    {name}_step(s, &e, &u);\n    return u;\n}}\n")
    return CExport(header=_header(name, k, precision, w, lim, what_text), source="".join(src),
                   header_name=hname, anti_windup=scheme)


def export_json(controller: control.StateSpace | control.TransferFunction, *,
                dt: float | None = None, method: Method = "tustin",
                metadata: dict[str, Any] | None = None) -> dict[str, Any]:
    """The discrete controller as a vvtlab model-file dictionary (``load_model`` reads it).

    The metadata records the difference equation, ``dt``, the discretization
    method (``"given"`` if the controller was already discrete) and the sign
    convention, plus anything in ``metadata``.
    """
    was_discrete = isinstance(controller, control.StateSpace) and is_discrete(controller)
    k = _discrete(controller, dt, method)
    meta = {"kind": "discrete controller", "convention": "e -> u, e = r - y",
            "difference_equation": DIFFERENCE_EQUATION, "dt": float(k.dt),
            "method": "given" if was_discrete else method, **(metadata or {})}
    return model_to_dict(k, metadata=meta)


def export_mat(controller: control.StateSpace | control.TransferFunction, *,
               dt: float | None = None, method: Method = "tustin") -> dict[str, Any]:
    """MATLAB variables of the discrete controller: ``A, B, C, D, Ts`` (``ss(A,B,C,D,Ts)``).

    Also ``InputName`` / ``OutputName`` (cell arrays of the labels).
    """
    k = _discrete(controller, dt, method)
    A, B, C, D = _matrices(k)
    return {"A": A, "B": B, "C": C, "D": D, "Ts": float(k.dt),
            "InputName": np.array(list(k.input_labels), dtype=object),
            "OutputName": np.array(list(k.output_labels), dtype=object)}


def export_controller(controller: control.StateSpace | control.TransferFunction,
                      path: str | os.PathLike[str], *, lang: Language, dt: float | None = 0.005,
                      method: Method = "tustin", name: str | None = None,
                      precision: Precision = "double",
                      limits: tuple[ArrayLike, ArrayLike] | None = None,
                      metadata: dict[str, Any] | None = None) -> Path:
    """Write the controller to ``path`` atomically; returns the path written.

    ``lang="c"``: ``path`` is the ``.c`` file and its header is written beside it
    with the suffix ``.h`` (both or neither); the C symbol prefix and include guard
    are ``name``, by default :func:`c_name` of ``path`` (so controllers written to
    different files link into one program); ``"json"``: a model file
    (:func:`export_json`); ``"mat"``: a MATLAB v5 file (:func:`export_mat`).
    ``precision`` and ``limits`` apply to C only.
    """
    check_choice(lang, "export_controller: lang", _LANGS)
    target = Path(path)
    if lang != "c" and (precision != "double" or limits is not None):
        raise ValueError(f"precision and limits apply to lang='c' only, got lang={lang!r}")
    if lang == "c":
        if target.suffix != ".c":
            raise ValueError(f"path: the C source must end in .c, got {target.name!r}")
        hpath = target.with_suffix(".h")
        code = export_c(controller, dt=dt, method=method,
                        name=c_name(target) if name is None else name, precision=precision,
                        limits=limits, header_name=hpath.name)
        with atomic_path(hpath) as th, atomic_path(target) as tc:
            th.write_text(code.header, encoding="utf-8")
            tc.write_text(code.source, encoding="utf-8")
    elif lang == "mat":
        variables = export_mat(controller, dt=dt, method=method)
        with atomic_path(target, suffix=".mat") as tmp:
            scipy.io.savemat(tmp, variables, format="5", oned_as="column")
    else:
        text = json.dumps(export_json(controller, dt=dt, method=method, metadata=metadata),
                          indent=1, allow_nan=False) + "\n"
        atomic_write_text(target, text)
    return target
