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

from vvtlab._stepping import (
    evvt_bench_substeps,
    evvt_model_substeps,
    phaser_cycle,
    phaser_output,
    phaser_play,
    phaser_step_factors,
    phaser_substeps,
)

#: Plant kinds of the compiled loop.
KIND_LINEAR = 0      # continuous LTI, exact propagators per interval (precomputed table)
KIND_DISCRETE = 1    # discrete LTI at its own sample period
KIND_PHASER = 2      # hydraulic phasers (vvtlab._stepping), one per command and phase
KIND_EVVT_MODEL = 3  # the EVVT physics model: exact steps from a table, cam torque
KIND_EVVT_BENCH = 4  # the EVVT bench: RK4 on the governor
KIND_EVVT_LINEAR = 5  # the linear EVVT model (4.35): input (u - rpm/2, torque), table

#: Feedforward kinds of the compiled loop (``simulate(..., feedforward=...)``): the
#: constant bias only; ``speed_ratio * rpm`` (``HalfSpeedFeedforward``, 4.38); a
#: filtered derivative of the reference plus that (``EVVTFeedforward``, 4.32-4.33).
FF_BIAS = 0
FF_SPEED = 1
FF_DERIVATIVE = 2
#: Entries of the feedforward's parameters ``FP``: gain, speed ratio, the filter's
#: ``D``, 1 when a bias is added.
F_GAIN, F_RATIO, F_D, F_BIASED = range(4)

#: Columns of the EVVT model's parameters ``fst`` (its state ``x``: Φ, ω_e, z, ω_T, θ).
(E_CONST, E_MEAN, E_NCYL, E_FRIC, E_PROF, E_PRE, E_LIFT, E_SPACE, E_CLIP, E_LO,
 E_HI) = range(11)
#: Columns of the EVVT bench's parameters ``fst`` (its state ``x``: Φ, d, v).
B_TOP, B_WN, B_Z, B_KAP, B_LO, B_HI, B_FINE = range(7)

#: Columns of a phaser's parameter row ``PP[j]``.
(P_DELAY, P_HYST, P_NULL, P_G, P_MID, P_K, P_DB, P_IVA, P_IVR, P_KNEE, P_MEXP, P_LO, P_HI,
 P_VG, P_VMAX, P_ONA, P_ONR, P_SGAIN, P_SMAX, P_AMP, P_JIT, P_NOISE, P_DSTD, P_MAXSTEP,
 P_DTIME, P_TAU, P_STIME) = range(27)
#: ... and the coupled cam torque (``PhaserParams.cam_torque``; gain 0: none).
(P_TGAIN, P_TMEAN, P_NCYL, P_FRIC, P_PROF, P_PRE, P_LIFT, P_SPACE) = range(27, 35)
N_P = 35
#: Columns of a phaser's state row ``XS[j]``.
(X_THETA, X_S, X_PLAY, X_DRIFT, X_NOISE, X_JITTER, X_Y, X_PSI, X_CLOCK, X_LASTU, X_UAPP,
 X_VOID, X_VDIR, X_SPEED, X_SAG) = range(15)
#: ... and the engine's own: the interval length of the last step-cache hit.
X_MEMO = 15
N_X = 16
#: Columns of a phaser's int state ``IS[j]``: pending-command queue head and tail,
#: normals left, step-cache entries, "ran out of normals", 1 + the row of the last
#: step-cache hit (0: none; its length is ``XS[j, X_MEMO]``).
I_HEAD, I_TAIL, I_NRM, I_CACHE, I_STARVED, I_MEMO = range(6)
N_I = 6
#: Largest step cache (the reference clears its dict beyond this many entries).
CACHE_MAX = 4096

#: Status of :func:`tick_loop`: all ticks done; a phaser ran out of normals (the
#: caller draws the next block, as the reference plant would, and resumes the tick).
DONE = 0
STARVED = 1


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


def phaser_normal(j, IS, NRM):
    """The phaser's next standard normal (the reference pops its block from the end);
    marks the phaser starved when the block is used up."""
    c = IS[j, I_NRM]
    if c == 0:
        IS[j, I_STARVED] = 1
        return 0.0
    c -= 1
    IS[j, I_NRM] = c
    return NRM[j, c]


def phaser_steps(j, dt_total, PP, XS, IS, CK, CV, out):
    """Sub-steps and decay factors of an interval (the reference's cache, keyed by the
    length rounded to 1e-12 s, so the same floats for the same interval)."""
    r = IS[j, I_MEMO] - 1
    if r >= 0 and dt_total == XS[j, X_MEMO]:      # the same length: the same entry
        for q in range(6):
            out[q] = CV[j, r, q]
        return
    key = round(dt_total, 12)
    c = IS[j, I_CACHE]
    for i in range(c):
        if CK[j, i] == key:
            for q in range(6):
                out[q] = CV[j, i, q]
            IS[j, I_MEMO] = i + 1
            XS[j, X_MEMO] = dt_total
            return
    n_new, h_new, lag, e_d, sd_d, e_sag = phaser_step_factors(
        dt_total, PP[j, P_MAXSTEP], PP[j, P_DTIME], PP[j, P_TAU], PP[j, P_DSTD],
        PP[j, P_STIME])
    out[0] = n_new
    out[1] = h_new
    out[2] = lag
    out[3] = e_d
    out[4] = sd_d
    out[5] = e_sag
    if c > CACHE_MAX:
        c = 0
    IS[j, I_MEMO] = c + 1
    XS[j, X_MEMO] = dt_total
    CK[j, c] = key
    for q in range(6):
        CV[j, c, q] = out[q]
    IS[j, I_CACHE] = c + 1


def phaser_integrate(j, u, dt_total, rpm, PP, XS, IS, NRM, CK, CV, stp):
    """One interval of phaser ``j`` with ``u`` held (``PhaserCore._integrate``)."""
    if dt_total <= 0.0:
        return
    phaser_steps(j, dt_total, PP, XS, IS, CK, CV, stp)
    n = int(stp[0])
    play = phaser_play(u, XS[j, X_PLAY], PP[j, P_HYST])
    drift = XS[j, X_DRIFT]
    if stp[4] > 0.0:
        drift = drift * stp[3] + stp[4] * phaser_normal(j, IS, NRM)
    g = PP[j, P_G]
    theta, s, void, vdir, speed, sag = phaser_substeps(
        n, stp[1], stp[2], stp[5], play - PP[j, P_NULL] - drift + g * PP[j, P_MID], g,
        PP[j, P_K], PP[j, P_DB], PP[j, P_IVA], PP[j, P_IVR], PP[j, P_KNEE], PP[j, P_MEXP],
        PP[j, P_LO], PP[j, P_HI], PP[j, P_VG], PP[j, P_VMAX], PP[j, P_ONA], PP[j, P_ONR],
        PP[j, P_SGAIN], PP[j, P_SMAX], XS[j, X_THETA], XS[j, X_S], XS[j, X_VOID],
        XS[j, X_VDIR], XS[j, X_SPEED], XS[j, X_SAG],
        (PP[j, P_TGAIN], XS[j, X_PSI] * (360.0 / math.pi), 6.0 * rpm * stp[1],
         PP[j, P_TMEAN], int(PP[j, P_NCYL]), PP[j, P_FRIC], PP[j, P_PROF], PP[j, P_PRE],
         PP[j, P_LIFT], PP[j, P_SPACE]))
    XS[j, X_THETA] = theta
    XS[j, X_S] = s
    XS[j, X_PLAY] = play
    XS[j, X_DRIFT] = drift
    XS[j, X_VOID] = void
    XS[j, X_VDIR] = vdir
    XS[j, X_SPEED] = speed
    XS[j, X_SAG] = sag
    psi, new_cycle = phaser_cycle(XS[j, X_PSI], rpm, dt_total)
    if new_cycle:
        if PP[j, P_JIT] > 0.0:
            XS[j, X_JITTER] = PP[j, P_JIT] * phaser_normal(j, IS, NRM)
    XS[j, X_PSI] = psi
    if PP[j, P_NOISE] > 0.0:
        XS[j, X_NOISE] = PP[j, P_NOISE] * phaser_normal(j, IS, NRM)
    else:
        XS[j, X_NOISE] = 0.0


def phaser_update_output(j, PP, H, NH, XS):
    XS[j, X_Y] = phaser_output(XS[j, X_THETA], XS[j, X_PSI], PP[j, P_AMP], H[j, :NH[j]],
                               PP[j, P_LO], PP[j, P_HI], XS[j, X_NOISE], XS[j, X_JITTER])


def phaser_advance(j, u, dt_total, rpm, PP, H, NH, XS, IS, PQ, NRM, CK, CV, stp):
    """``PhaserCore.advance``: the command reaches the phaser ``transport_delay`` s
    later (a queue of pending commands ``PQ[j]``: rows time, command).  Written with
    one integration site (numba inlines the sub-steps once, not once per branch)."""
    if dt_total <= 0.0:
        return
    direct = PP[j, P_DELAY] <= 0.0
    t0 = XS[j, X_CLOCK]
    t1 = t0 + dt_total
    if not direct and u != XS[j, X_LASTU]:
        tail = IS[j, I_TAIL]
        PQ[j, 0, tail] = t0 + PP[j, P_DELAY]
        PQ[j, 1, tail] = u
        IS[j, I_TAIL] = tail + 1
        XS[j, X_LASTU] = u
    seg = t0
    while True:
        head = IS[j, I_HEAD]
        pending = (not direct) and head < IS[j, I_TAIL] and PQ[j, 0, head] < t1 - 1e-12
        if direct:                     # no delay: the command over the whole interval
            uu = u
            length = dt_total
            t_end = t1
        else:                          # the applied command up to the next change, or t1
            uu = XS[j, X_UAPP]
            t_end = PQ[j, 0, head] if pending else t1
            length = t_end - seg
        if pending:
            IS[j, I_HEAD] = head + 1
        if length > 0.0:               # (the reference: t_eff > seg; _integrate's guard)
            phaser_integrate(j, uu, length, rpm, PP, XS, IS, NRM, CK, CV, stp)
        if not pending:
            break
        if t_end > seg:
            seg = t_end
        XS[j, X_UAPP] = PQ[j, 1, head]
    XS[j, X_CLOCK] = t1
    phaser_update_output(j, PP, H, NH, XS)


def segments(t, ev, i_ev, out, mids):
    """The lengths of the intervals the loop advances the plant over, in loop order
    (the continuous linear plant's propagator table is built from them), into ``out``,
    and their midpoints into ``mids`` (where the reference evaluates a varying engine
    speed), each at least ``2 N + len(ev)`` long; returns how many."""
    n = t.shape[0]
    c = 0
    for k in range(n - 1):
        t_next = t[k + 1]
        ta = t[k]
        while ev[i_ev] <= t_next:
            te = ev[i_ev]
            if te > ta:
                out[c] = te - ta
                mids[c] = 0.5 * (ta + te)
                c += 1
                ta = te
            i_ev += 1
        if t_next > ta:
            out[c] = t_next - ta
            mids[c] = 0.5 * (ta + t_next)
            c += 1
    return c


def speed_switch(kind, i, VC, PPT, fst, PP, H, NH, XS, IS):
    """The plant at a new engine speed: the phasers (``PhaserCore.set_params``) take
    the speed's parameter columns ``VC`` from row ``i`` of ``PPT``, their step cache
    emptied and their output evaluated again; the EVVT bench its governor (``fst``
    columns ``VC``); the other plants take the speed as it comes."""
    if kind == KIND_EVVT_BENCH:
        for q in range(VC.shape[0]):
            fst[VC[q]] = PPT[i, 0, q]
        return
    for j in range(PP.shape[0]):
        for q in range(VC.shape[0]):
            PP[j, VC[q]] = PPT[i, j, q]
        IS[j, I_CACHE] = 0
        IS[j, I_MEMO] = 0
        phaser_update_output(j, PP, H, NH, XS)


def interval_speed(kind, rpm, rpms, ridx, VC, PPT, rs, ivl, fst, PP, H, NH, XS, IS):
    """The engine speed of the next interval: ``rpm`` when constant, else the next of
    ``rpms`` (the plant switched to it when it differs from the last, ``rs[0]``)."""
    if rpms.shape[0] == 0:
        return rpm
    c = ivl[0]
    r = rpms[c]
    ivl[0] = c + 1
    if r != rs[0]:
        rs[0] = r
        speed_switch(kind, ridx[c], VC, PPT, fst, PP, H, NH, XS, IS)
    return r


def evvt_step(kind, u, ta, tb, rpm, x, ist, fst, seg, EN, EH, ECO):
    """The EVVT model's or the EVVT bench's advance over ``[ta, tb]``."""
    if kind == KIND_EVVT_MODEL:
        j = seg[ist[0]]
        ist[0] += 1
        x[0], x[1], x[2], x[3], x[4] = evvt_model_substeps(
            EN[j], ECO[j], u[0], 0.5 * rpm, fst[E_CONST] != 0.0, fst[E_MEAN],
            int(fst[E_NCYL]), fst[E_FRIC], fst[E_PROF], fst[E_PRE], fst[E_LIFT],
            fst[E_SPACE], 6.0 * rpm * EH[j], fst[E_CLIP] != 0.0, fst[E_LO], fst[E_HI],
            x[0], x[1], x[2], x[3], x[4])
        return
    h_total = tb - ta
    top = fst[B_TOP]
    c = min(max(u[0], -top), top) - 0.5 * rpm
    n = max(1, math.ceil(h_total / fst[B_FINE] - 1e-9))
    h = h_total / n
    d, v, phi = evvt_bench_substeps(n, h, c, fst[B_WN] * fst[B_WN],
                                    2.0 * fst[B_Z] * fst[B_WN], fst[B_KAP], fst[B_LO],
                                    fst[B_HI], x[1], x[2], x[0])
    x[0] = phi
    x[1] = d
    x[2] = v


def plant_sense(kind, y, C, D, clip, ylo, yhi, x, uh, XS):
    """The plant's phase now into ``y``."""
    if kind == KIND_PHASER:
        for j in range(y.shape[0]):
            y[j] = XS[j, X_Y]
    elif kind == KIND_EVVT_MODEL or kind == KIND_EVVT_BENCH:
        y[0] = x[0]
    else:
        linear_output(C, D, x, uh, y, clip, ylo, yhi)


def plant_step(kind, u, ta, tb, rpm, x, uh, ist, fst, Phis, Gams, seg, A, B, tmp,
               PP, H, NH, XS, IS, PQ, NRM, CK, CV, stp, EN, EH, ECO):
    """Advance the plant from ``ta`` to ``tb`` with ``u`` held at engine speed ``rpm``."""
    if kind == KIND_EVVT_MODEL or kind == KIND_EVVT_BENCH:
        evvt_step(kind, u, ta, tb, rpm, x, ist, fst, seg, EN, EH, ECO)
    elif kind == KIND_EVVT_LINEAR:
        j = seg[ist[0]]
        ist[0] += 1
        uh[0] = u[0] - 0.5 * rpm                   # (u - rpm/2, torque)
        uh[1] = fst[0]
        affine_update(Phis[j], Gams[j], x, uh, tmp)
    elif kind == KIND_PHASER:
        for j in range(u.shape[0]):
            phaser_advance(j, u[j], tb - ta, rpm, PP, H, NH, XS, IS, PQ, NRM, CK, CV, stp)
    else:
        plant_advance(kind, u, ta, tb, x, uh, ist, fst, Phis, Gams, seg, A, B, tmp)


def feedforward_step(fkind, FP, FA, FB, FC, FX0, fx, ffl, r, rpm_k, bias, ftmp):
    """One tick of a one-command feedforward (``u_ff``; the reference's ``step``: the
    filter started in steady state at ``r`` on the first tick, ``ffl[0] = 1``)."""
    if fkind == FF_BIAS:
        return bias[0]
    if fkind == FF_SPEED:
        extra = FP[F_RATIO] * rpm_k
    else:
        nf = fx.shape[0]
        if ffl[0] != 0:
            for i in range(nf):
                fx[i] = FX0[i] * r
            ffl[0] = 0
        rdot = FP[F_D] * r
        if nf > 0:                                   # C x + D r, x+ = A x + B r
            acc = FC[0] * fx[0]
            for j in range(1, nf):
                acc += FC[j] * fx[j]
            rdot = acc + FP[F_D] * r
        for i in range(nf):
            acc = FA[i, 0] * fx[0]
            for j in range(1, nf):
                acc += FA[i, j] * fx[j]
            ftmp[i] = acc + FB[i] * r
        for i in range(nf):
            fx[i] = ftmp[i]
        extra = FP[F_GAIN] * rdot + FP[F_RATIO] * rpm_k
    if FP[F_BIASED] != 0.0:
        return bias[0] + extra
    return extra


def copy1(a, b):
    """``b[:] = a`` (1-d)."""
    for i in range(a.shape[0]):
        b[i] = a[i]


def copy2(a, b):
    """``b[:, :] = a`` (2-d floats)."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            b[i, j] = a[i, j]


def copy2i(a, b):
    """``b[:, :] = a`` (2-d ints)."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            b[i, j] = a[i, j]


def normals_suffice(k, t, ev, i_ev, IS):
    """Whether every phaser has the normals tick ``k`` can take at most: 3 per
    interval integrated (drift, cycle jitter, noise), and a tick integrates at most
    two intervals per advance (one pending command taking effect, the rest) plus one
    per pending command already queued."""
    n_adv = 1
    i = i_ev
    t_next = t[k + 1]
    while ev[i] <= t_next:
        n_adv += 1
        i += 1
    for j in range(IS.shape[0]):
        need = 3 * (2 * n_adv + IS[j, I_TAIL] - IS[j, I_HEAD])
        if IS[j, I_NRM] < need:
            return False
    return True


def tick_loop(k0, t, ref, ev, carry, iev, closed, delayed, q, bounded, lo, hi,
              Mc, xc, MCT, cix, has_ff, bias, rpm, rpms, ridx, VC, PPT, rs, ivl,
              fkind, FP, FA, FB, FC, FX0, fx, ffl, rpm_ticks,
              kind, C, D, clip, ylo, yhi, x, uh, ist, fst, Phis, Gams, seg, A, B,
              PP, H, NH, XS, IS, PQ, NRM, CK, CV, EN, EH, ECO,
              phases, meas, cmds, raws, ffs, ev_true, ev_meas, states, record,
              zbuf, tmp, stp, e, u, s_carry, s_xc, s_XS, s_IS, s_PP, s_CK, s_CV, s_fx):
    """Run the ticks from ``k0`` (semantics: :func:`vvtlab.simulate`, Notes).

    ``carry`` rows: the held reading, the reading one tick ago (next-tick timing),
    the phase at the tick, the last event's sample; ``iev[0]`` the events sampled.
    Arrays are ``(N, p)`` / ``(N, m)``; states are updated in place.  Returns
    ``(k, status)``: :data:`DONE`, or :data:`STARVED` when a phaser ran out of
    normals in tick ``k`` (everything is back as it was at the start of tick ``k``;
    give it the next block and call again from ``k``).  The last arguments are work
    buffers (the compiled loop allocates nothing: no reference counting, no heap).

    A varying engine speed (the phasers and the EVVT plants): ``rpms`` holds the speed
    of every interval in loop order (:func:`segments`), ``PPT[ridx[c]]`` the
    parameter columns ``VC`` at the speed of interval ``c`` (:func:`speed_switch`),
    ``rs[0]`` the plant's speed now and
    ``ivl[0]`` the intervals run; ``rpms`` empty: the constant ``rpm``.

    A gain-scheduled controller (``MCT`` not empty): tick ``k`` runs the controller
    ``[[C, D], [A, B]] = MCT[cix[k]]`` (the coefficients at the tick's operating point,
    on the one state ``xc``), else ``Mc`` at every tick.

    A feedforward (``has_ff``) of kind ``fkind`` (:data:`FF_BIAS`, ...; one command
    unless a bias only): :func:`feedforward_step` at the tick's speed ``rpm_ticks[k]``,
    its filter state ``fx`` and first-tick flag ``ffl`` updated in place.
    """
    n = t.shape[0]
    p = carry.shape[1]
    m = lo.shape[0]
    ns = x.shape[0]
    nco = XS.shape[0]
    y_held = carry[0]
    y_prev = carry[1]
    y_now = carry[2]
    y = carry[3]
    i_ev = iev[0]
    if k0 == 0:
        for i in range(p):
            y_prev[i] = y_held[i]
        plant_sense(kind, y_now, C, D, clip, ylo, yhi, x, uh, XS)
        for i in range(p):
            y[i] = y_now[i]
    # (s_*: the start of a tick, to go back to when a phaser runs out of normals)
    s_iev = i_ev
    varying = rpms.shape[0] > 0
    s_ffl = ffl[0]
    s_rpm = rpm
    s_ivl = 0
    if varying:
        s_rpm = rs[0]
        s_ivl = ivl[0]
    snap = False
    for k in range(k0, n):
        snap = nco > 0 and k < n - 1 and not normals_suffice(k, t, ev, i_ev, IS)
        if snap:                                   # (only phasers draw normals)
            copy2(carry, s_carry)
            copy1(xc, s_xc)
            copy2(XS, s_XS)
            copy2i(IS, s_IS)
            s_iev = i_ev
            copy1(fx, s_fx)
            s_ffl = ffl[0]
            if varying:                            # a new speed empties the step cache
                copy2(PP, s_PP)
                copy2(CK, s_CK)
                for j in range(nco):
                    copy2(CV[j], s_CV[j])
                s_rpm = rs[0]
                s_ivl = ivl[0]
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
            if kind == KIND_PHASER:
                for j in range(nco):
                    for i in range(4):              # theta, s, play, drift
                        states[k, 4 * j + i] = XS[j, i]
            else:
                for i in range(ns):
                    states[k, i] = x[i]
        if closed:
            for i in range(p):
                e[i] = ref[k, i] - meas[k, i]
            if MCT.shape[0] > 0:
                controller_step(MCT[cix[k]], xc, e, u, zbuf)
            else:
                controller_step(Mc, xc, e, u, zbuf)
        else:
            for i in range(m):
                u[i] = ref[k, i]
        if has_ff and fkind != FF_BIAS:
            v = feedforward_step(fkind, FP, FA, FB, FC, FX0, fx, ffl, ref[k, 0],
                                 rpm_ticks[k], bias, tmp)
            ffs[k, 0] = v
            u[0] = u[0] + v
        elif has_ff:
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
        # each event in the tick, then the rest of it: one plant-step site (numba
        # inlines the plant once), the same intervals in the same order
        moved = False
        while True:
            at_event = ev[i_ev] <= t_next
            tb = ev[i_ev] if at_event else t_next
            moved = tb > ta
            if moved:
                r = interval_speed(kind, rpm, rpms, ridx, VC, PPT, rs, ivl, fst, PP, H, NH,
                                   XS, IS)
                plant_step(kind, u, ta, tb, r, x, uh, ist, fst, Phis, Gams, seg, A, B,
                           tmp, PP, H, NH, XS, IS, PQ, NRM, CK, CV, stp, EN, EH, ECO)
                ta = tb
            if not at_event:
                break
            plant_sense(kind, y, C, D, clip, ylo, yhi, x, uh, XS)
            for i in range(p):
                ev_true[i_ev, i] = y[i]
                yq = y[i]
                if q > 0.0:
                    yq = q * np.floor(yq / q + 0.5)
                y_held[i] = yq
                ev_meas[i_ev, i] = yq
            i_ev += 1
        if moved:
            plant_sense(kind, y_now, C, D, clip, ylo, yhi, x, uh, XS)
        else:                          # the tick ended on an event: its sample is the phase
            for i in range(p):
                y_now[i] = y[i]
        starved = False
        if snap:
            for j in range(nco):
                if IS[j, I_STARVED] != 0:
                    starved = True
        if starved:
            copy2(s_carry, carry)
            copy1(s_xc, xc)
            copy1(s_fx, fx)
            ffl[0] = s_ffl
            for j in range(nco):
                for i in range(N_X):
                    XS[j, i] = s_XS[j, i]
                for i in range(I_CACHE):            # not the step cache: its entries stay
                    IS[j, i] = s_IS[j, i]
                IS[j, I_MEMO] = 0                   # (and may have moved)
                # I_STARVED stays set: the caller refills the phasers that ran out
            if varying:                             # back to the speed and cache then
                copy2(s_PP, PP)
                copy2(s_CK, CK)
                for j in range(nco):
                    copy2(s_CV[j], CV[j])
                    IS[j, I_CACHE] = s_IS[j, I_CACHE]
                rs[0] = s_rpm
                ivl[0] = s_ivl
            iev[0] = s_iev
            return k, STARVED
    iev[0] = i_ev
    return n, DONE



def batch_loop(t, ref, ev, n0, q, delayed, bounded, lo, hi, Mcs, xcs, As, Bs, Cs, Ds, fst,
               xs, uhs, ists, carries, ievs, phases, meas, cmds, raws, ev_true, ev_meas,
               zbuf, tmp, stp, e, u, s_carry, s_xc):
    """:func:`tick_loop` for each of ``B`` discrete linear loops from rest (plant
    ``i``: ``As[i] .. Ds[i]`` at the period ``fst[0]``, controller
    ``[[C, D], [A, B]] = Mcs[i]``), into the ``(N, B, ·)`` buffers (loop ``i`` in
    column ``i``, the batch's layout); ``n0`` events at ``t <= 0`` (sampled at rest)."""
    p = Cs.shape[1]
    f3 = Mcs[:0]              # empty stand-ins for the other plant kinds' arrays
    f2 = s_carry[:0]
    f1 = stp[:0]
    i2 = ists[:0]
    i1 = ists[0, :0]
    for i in range(Mcs.shape[0]):
        carry = carries[i]
        linear_output(Cs[i], Ds[i], xs[i], uhs[i], carry[0], False, lo, hi)
        for j in range(n0):
            for c in range(p):
                ev_true[j, i, c] = carry[0, c]
        if q > 0.0:
            for c in range(p):
                carry[0, c] = q * np.floor(carry[0, c] / q + 0.5)
        for j in range(n0):
            for c in range(p):
                ev_meas[j, i, c] = carry[0, c]
        ievs[i, 0] = n0
        tick_loop(0, t, ref, ev, carry, ievs[i], True, delayed, q, bounded, lo, hi,
                  Mcs[i], xcs[i], f3, i1, False, lo, 0.0, f1, i1, i1, f3, f1, i1,
                  FF_BIAS, f1, f2, f1, f1, f1, f1, i1, f1,
                  KIND_DISCRETE, Cs[i], Ds[i], False, lo, hi, xs[i], uhs[i], ists[i], fst,
                  f3, f3, i1, As[i], Bs[i],
                  f2, f2, i1, f2, i2, f3, f2, f2, f3, i1, f1, f2,
                  phases[:, i], meas[:, i], cmds[:, i], raws[:, i], f2, ev_true[:, i],
                  ev_meas[:, i], f2, False,
                  zbuf, tmp, stp, e, u, s_carry, s_xc, f2, i2, f2, f2, f3, f1)
