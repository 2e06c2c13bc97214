"""The tick loop of the compiled engine, as plain numba-compatible Python on arrays.

:mod:`vvtlab.simulation._jit` compiles these functions with ``numba.njit``; they
are plain Python otherwise (importable and runnable without numba, which is how
their arithmetic can be read and debugged).  The loop is
:func:`vvtlab.simulation._loop.run_loop`'s, step for step: the same ticks, the same
splitting at crank events, the same controller arithmetic in the same order
(``[u; x+] = [[C, D], [A, B]] [x; e]``, each row summed left to right as the
reference's generated float kernels do), the same quantization and saturation.

A plant is one of a few *kinds* (:data:`KIND_LINEAR`, :data:`KIND_DISCRETE`,
:data:`KIND_PHASER`) whose state lives in arrays; :func:`plant_advance` and
:func:`plant_sense` switch on the kind.  The phaser's per-sub-step arithmetic is
:mod:`vvtlab._stepping`'s, the very functions the reference plant calls.
"""

from __future__ import annotations

import math

import numpy as np

#: Plant kinds of the compiled loop.
KIND_LINEAR = 0      # continuous LTI, exact propagators per interval (precomputed table)
KIND_DISCRETE = 1    # discrete LTI at its own sample period

#: Status of :func:`tick_loop`: all ticks done.
DONE = 0


def affine_row_sum(M, i, z, n):
    """``sum_j M[i, j] z[j]`` over ``j < n``, left to right (the reference's order)."""
    acc = M[i, 0] * z[0]
    for j in range(1, n):
        acc += M[i, j] * z[j]
    return acc


def controller_step(Mc, xc, e, u, zbuf):
    """``[u; x+] = Mc [x; e]``; ``u`` (m,) written, ``xc`` updated in place."""
    nc = xc.shape[0]
    p = e.shape[0]
    m = u.shape[0]
    for j in range(nc):
        zbuf[j] = xc[j]
    for j in range(p):
        zbuf[nc + j] = e[j]
    nz = nc + p
    for i in range(m):
        u[i] = affine_row_sum(Mc, i, zbuf, nz)
    for i in range(nc):
        zbuf[nz + i] = affine_row_sum(Mc, m + i, zbuf, nz)
    for i in range(nc):
        xc[i] = zbuf[nz + i]


def linear_output(C, D, x, uh, y, clip, ylo, yhi):
    """``y = C x + D u_held`` (rows left to right, then the command terms), clipped."""
    ns = x.shape[0]
    m = uh.shape[0]
    for i in range(y.shape[0]):
        if ns > 0:
            acc = C[i, 0] * x[0]
            for j in range(1, ns):
                acc += C[i, j] * x[j]
            for j in range(m):
                acc += D[i, j] * uh[j]
        else:
            acc = D[i, 0] * uh[0]
            for j in range(1, m):
                acc += D[i, j] * uh[j]
        if clip:
            if acc < ylo[i]:
                acc = ylo[i]
            elif acc > yhi[i]:
                acc = yhi[i]
        y[i] = acc


def affine_update(Phi, Gam, x, u, tmp):
    """``x <- Phi x + Gam u`` (each row: the state terms left to right, then the inputs)."""
    ns = x.shape[0]
    m = u.shape[0]
    for i in range(ns):
        acc = Phi[i, 0] * x[0]
        for j in range(1, ns):
            acc += Phi[i, j] * x[j]
        for j in range(m):
            acc += Gam[i, j] * u[j]
        tmp[i] = acc
    for i in range(ns):
        x[i] = tmp[i]


def plant_advance(kind, u, ta, tb, x, uh, ist, fst, Phis, Gams, seg, A, B, tmp):
    """Advance the plant from ``ta`` to ``tb`` with ``u`` held.

    ``ist``: int state (``[segment counter, k, latched]``), ``fst``: float state
    (``[T]`` for a discrete plant).
    """
    m = u.shape[0]
    if kind == KIND_LINEAR:
        j = seg[ist[0]]
        ist[0] += 1
        if x.shape[0] > 0:
            affine_update(Phis[j], Gams[j], x, u, tmp)
        for i in range(m):
            uh[i] = u[i]
        return
    # KIND_DISCRETE: sample the command at the plant's own step boundaries
    T = fst[0]
    tol = 1e-9 * T
    if ist[2] == 0 and ta >= ist[1] * T - tol:
        for i in range(m):
            uh[i] = u[i]
        ist[2] = 1
    while tb >= (ist[1] + 1) * T - tol:
        if x.shape[0] > 0:
            affine_update(A, B, x, uh, tmp)
        ist[1] += 1
        ist[2] = 0
        if tb > ist[1] * T + tol:
            for i in range(m):
                uh[i] = u[i]
            ist[2] = 1


def segments(t, ev, i_ev):
    """The lengths of the intervals the loop advances the plant over, in loop order
    (the continuous linear plant's propagator table is built from them)."""
    n = t.shape[0]
    out = np.empty(2 * n + ev.shape[0], dtype=np.float64)
    c = 0
    for k in range(n - 1):
        t_next = t[k + 1]
        ta = t[k]
        while ev[i_ev] <= t_next:
            te = ev[i_ev]
            if te > ta:
                out[c] = te - ta
                c += 1
                ta = te
            i_ev += 1
        if t_next > ta:
            out[c] = t_next - ta
            c += 1
    return out[:c]


def tick_loop(t, ref, ev, i_ev, y_held, closed, delayed, q, bounded, lo, hi,
              Mc, xc, has_ff, bias,
              kind, C, D, clip, ylo, yhi, x, uh, ist, fst, Phis, Gams, seg, A, B,
              phases, meas, cmds, raws, ffs, ev_true, ev_meas, states, record):
    """Run all ticks (semantics: :func:`vvtlab.simulate`, Notes); returns the number
    of events sampled.  Arrays are ``(N, p)`` / ``(N, m)``; the plant's and the
    controller's states are updated in place."""
    n = t.shape[0]
    p = y_held.shape[0]
    m = lo.shape[0]
    nc = xc.shape[0]
    ns = x.shape[0]
    zbuf = np.empty(2 * nc + p + 1)
    tmp = np.empty(ns + 1)
    e = np.empty(p)
    u = np.empty(m)
    y_prev = y_held.copy()
    y_now = np.empty(p)
    y = np.empty(p)
    linear_output(C, D, x, uh, y_now, clip, ylo, yhi)
    for i in range(p):
        y[i] = y_now[i]
    for k in range(n):
        tk = t[k]
        for i in range(p):
            phases[k, i] = y_now[i]
        for i in range(p):
            if delayed:
                meas[k, i] = y_prev[i]
                y_prev[i] = y_held[i]
            else:
                meas[k, i] = y_held[i]
        if record:
            for i in range(ns):
                states[k, i] = x[i]
        if closed:
            for i in range(p):
                e[i] = ref[k, i] - meas[k, i]
            controller_step(Mc, xc, e, u, zbuf)
        else:
            for i in range(m):
                u[i] = ref[k, i]
        if has_ff:
            for i in range(m):
                ffs[k, i] = bias[i]
                u[i] = u[i] + bias[i]
        for i in range(m):
            raws[k, i] = u[i]
            if bounded:
                v = u[i]
                if v < lo[i]:
                    v = lo[i]
                elif v > hi[i]:
                    v = hi[i]
                u[i] = v
            cmds[k, i] = u[i]
        if k == n - 1:
            break
        t_next = t[k + 1]
        ta = tk
        while ev[i_ev] <= t_next:
            te = ev[i_ev]
            if te > ta:
                plant_advance(kind, u, ta, te, x, uh, ist, fst, Phis, Gams, seg, A, B, tmp)
                ta = te
            linear_output(C, D, x, uh, y, clip, ylo, yhi)
            for i in range(p):
                ev_true[i_ev, i] = y[i]
                yq = y[i]
                if q > 0.0:
                    yq = q * math.floor(yq / q + 0.5)
                y_held[i] = yq
                ev_meas[i_ev, i] = yq
            i_ev += 1
        if t_next > ta:
            plant_advance(kind, u, ta, t_next, x, uh, ist, fst, Phis, Gams, seg, A, B, tmp)
            linear_output(C, D, x, uh, y_now, clip, ylo, yhi)
        else:
            for i in range(p):
                y_now[i] = y[i]
    return i_ev
