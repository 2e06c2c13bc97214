"""Generated arithmetic for small state-space models on Python floats (any layer may use it).

The plants' and the simulator's per-tick state updates of VVT loops (1-8
states) run several times faster unrolled on floats than through numpy, whose
per-call overhead dominates; each kernel is generated once per state count.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["affine_kernel", "dot_kernel", "fused_step_factory"]

_KERNELS: dict[int, Callable[..., list[float]]] = {}


_DOTS: dict[int, Callable[..., float]] = {}


def dot_kernel(n: int) -> Callable[..., float]:
    """``f((c, (d,)), x, u) -> c . x + d u`` unrolled for ``n`` states."""
    f = _DOTS.get(n)
    if f is None:
        terms = " + ".join([f"c[{j}] * x[{j}]" for j in range(n)] + ["d[0] * u"])
        ns: dict[str, Any] = {}
        exec(compile(f"def dot(cd, x, u):\n    c, d = cd\n    return {terms}\n",
                     f"<dot_kernel {n}>", "exec"), ns)
        f = ns["dot"]
        _DOTS[n] = f
    return f


def affine_kernel(n: int) -> Callable[..., list[float]]:
    """``f(M, g, x, u) -> M x + g u`` unrolled for ``n`` states on Python floats.

    ``M`` is the ``n x n`` matrix flattened row-major (a tuple of floats),
    ``g`` a tuple of ``n`` floats, ``x`` a sequence of ``n`` floats, ``u`` a
    float.  For the small models of VVT loops (1-8 states) this is several
    times faster than numpy, whose per-call overhead dominates.
    """
    f = _KERNELS.get(n)
    if f is not None:
        return f
    if n == 0:
        def zero(M: Any, g: Any, x: Any, u: float) -> list[float]:
            return []
        _KERNELS[0] = zero
        return zero
    xs = ", ".join(f"x{j}" for j in range(n))
    rows = []
    for i in range(n):
        terms = " + ".join(f"M[{i * n + j}] * x{j}" for j in range(n))
        rows.append(f"{terms} + g[{i}] * u")
    src = (f"def kernel(M, g, x, u):\n    {xs}{',' if n == 1 else ''} = x\n"
           f"    return [{', '.join(rows)}]\n")
    ns: dict[str, Any] = {}
    exec(compile(src, f"<affine_kernel {n}>", "exec"), ns)  # generated arithmetic only
    f = ns["kernel"]
    _KERNELS[n] = f
    return f


_FUSED: dict[int, Callable[..., Callable[[float], float]]] = {}


def fused_step_factory(n: int) -> Callable[..., Callable[[float], float]]:
    """``factory(ctrl, c_0..c_n-1, d, M_00..M_nn, g_0..g_n-1) -> step(e)``: one tick of
    a linear controller's scalar step (``vvtlab.simulation``) unrolled for ``n >= 1`` states.

    ``u = c_0 x_0 + ... + d e`` and ``x+ = M x + g e`` are written term by term in
    the order of ``dot_kernel`` / ``affine_kernel`` (left to right), so every
    rounding is the same as theirs.
    """
    f = _FUSED.get(n)
    if f is not None:
        return f
    xs = [f"x{j}" for j in range(n)]
    cs, ms, gs = ([f"c{j}" for j in range(n)], [f"m{i}_{j}" for i in range(n) for j in range(n)],
                  [f"g{i}" for i in range(n)])
    out = " + ".join([f"c{j} * x{j}" for j in range(n)] + ["d * e"])
    rows = [" + ".join([f"m{i}_{j} * x{j}" for j in range(n)] + [f"g{i} * e"])
            for i in range(n)]
    src = (f"def factory(ctrl, {', '.join(cs)}, d, {', '.join(ms)}, {', '.join(gs)}):\n"
           f"    def step(e):\n"
           f"        {', '.join(xs)}, = ctrl._xs\n"
           f"        u = {out}\n"
           f"        ctrl._xs = [{', '.join(rows)}]\n"
           f"        return u\n"
           f"    return step\n")
    ns: dict[str, Any] = {}
    exec(compile(src, f"<fused controller {n}>", "exec"), ns)  # generated arithmetic only
    f = ns["factory"]
    _FUSED[n] = f
    return f
