"""Per-step arithmetic of the virtual plants as plain float functions (any layer may use it).

One source for each plant's equations: the plants (:mod:`vvtlab.plants`) call these
functions as they are, on Python floats; the compiled engine of
:mod:`vvtlab.simulation` compiles the very same functions with ``numba.njit``.  So
they use only what numba compiles: floats, ints, tuples or 1-d arrays of floats,
``math``, no objects, no numpy calls.

The equations are those of :mod:`vvtlab.plants._phaser` (the hydraulic phaser of the
bench and the dyno, thesis §3.5, SPEC §5), :mod:`vvtlab.plants._evvt` (the EVVT physics
model, thesis §4.2-4.4) and :mod:`vvtlab.plants._evvt_bench` (the EVVT bench).
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["cam_oscillation", "cam_torque", "evvt_bench_substeps", "evvt_model_substeps",
           "phaser_cycle", "phaser_output", "phaser_play", "phaser_step_factors",
           "phaser_substeps"]


def phaser_play(u: float, play: float, hysteresis: float) -> float:
    """Solenoid hysteresis: the play operator of half width ``hysteresis`` (V)."""
    if u - hysteresis > play:
        return u - hysteresis
    if u + hysteresis < play:
        return u + hysteresis
    return play


def phaser_step_factors(dt_total: float, max_step: float, drift_time: float, tau: float,
                        drift_std: float, sag_time: float
                        ) -> tuple[int, float, float, float, float, float]:
    """Sub-steps of an interval of ``dt_total`` s and their decay factors:
    ``(n, h, spool lag per sub-step, drift decay, drift innovation std, sag decay per
    sub-step)`` (``h = dt_total / n <= max_step``; the drift is an exact OU update)."""
    n_new = max(1, math.ceil(dt_total / max_step - 1e-9))
    h_new = dt_total / n_new
    e_d = math.exp(-dt_total / drift_time)
    return (n_new, h_new, math.exp(-h_new / tau), e_d,
            drift_std * math.sqrt(max(0.0, 1.0 - e_d * e_d)), math.exp(-h_new / sag_time))


def phaser_cycle(psi: float, rpm: float, dt: float) -> tuple[float, bool]:
    """Engine-cycle angle ``psi`` (rad, ``2 pi`` per ``120 / rpm`` s) after ``dt`` s,
    and whether a new cycle began (``x % y`` of positive floats is C's exact ``fmod``)."""
    psi = psi + 2.0 * math.pi * rpm / 120.0 * dt
    if psi >= 2.0 * math.pi:
        return psi % (2.0 * math.pi), True
    return psi, False


def cam_oscillation(psi: float, amplitude: float, harmonics) -> float:
    """Cam-torque phase oscillation ``A sum_j c_j sin(j psi)`` at cycle angle ``psi``
    (rad), °CA."""
    acc = 0.0
    m = 1.0
    for c in harmonics:
        acc += c * math.sin(m * psi)
        m += 1.0
    return amplitude * acc


def phaser_output(theta: float, psi: float, amplitude: float, harmonics,
                  lo: float, hi: float, noise: float, jitter: float) -> float:
    """Measured phase: ``clip(theta + oscillation) + noise + jitter``, °CA."""
    th = theta
    if amplitude > 0.0:
        th += cam_oscillation(psi, amplitude, harmonics)
        if th > hi:
            th = hi
        elif th < lo:
            th = lo
    return th + noise + jitter


def phaser_substeps(n: int, h: float, lag: float, e_sag: float, base: float, g: float,
                    k: float, db: float, iva: float, ivr: float, knee: float, mexp: float,
                    lo: float, hi: float, vg: float, vmax: float, on_a: float, on_r: float,
                    sgain: float, smax: float, theta: float, s: float, void: float,
                    vdir: float, speed: float, sag: float, torque: tuple[Any, ...] = ()
                    ) -> tuple[float, float, float, float, float, float]:
    """``n`` sub-steps of ``h`` s of one phaser with the command held.

    Per sub-step: the exact exponential update of the spool lag with ``theta``
    frozen (factor ``lag``), the dead zone ``db`` and the smooth flow limit
    ``F(x) = x / (1 + (x / V)^knee)^(1/knee)`` (``iva = 1/V_adv``, ``ivr = 1/V_ret``,
    ``mexp = -1/knee``), the void (grow at the flow limit beyond ``on_a`` / ``on_r``,
    coast on it while the valve brakes), the supply sag (decay ``e_sag`` per
    sub-step), explicit Euler for ``theta`` and the stops ``[lo, hi]``.  With
    ``torque = (tgain, crank, dcrank, t_mean, n_cylinders, friction, profile, preload,
    lift, spacing)`` and ``tgain > 0`` the cam torque (:func:`cam_torque`, its cycle
    mean ``t_mean`` removed) slows the vane by ``tgain`` °CA/s per N·m at the cam angle
    ``crank + theta``, the crank advancing ``dcrank`` °CA per sub-step from ``crank``
    (one tuple: a call of more than 30 arguments is one numba cannot inline).

    Returns
    -------
    theta, s, void, vdir, speed, sag : float
    """
    tgain = crank = dcrank = t_mean = friction = profile = preload = 0.0
    n_cylinders = 4
    lift = 240.0
    spacing = 180.0
    if len(torque) == 10:
        (tgain, crank, dcrank, t_mean, n_cylinders, friction, profile, preload, lift,
         spacing) = torque
    for _ in range(n):
        target = base - g * theta
        if sag != 0.0:                           # supply sag after flow-limited motion
            target -= sag
            sag *= e_sag
        s = target + (s - target) * lag          # spool lag, exact for frozen theta
        v = 0.0
        if s > db:                               # dead zone (spool overlap)
            x = k * (s - db)
            v = x * (1.0 + (x * iva) ** knee) ** mexp   # flow limit, advance
        elif s < -db:
            x = k * (s + db)
            v = x * (1.0 + (-x * ivr) ** knee) ** mexp  # flow limit, retard
        if vg > 0.0:                             # void (cavitation) at the flow limit
            if v >= on_a or v <= on_r:           # flow-limited: the void grows
                sg = 1.0 if v > 0.0 else -1.0
                if sg != vdir:
                    void = 0.0
                    vdir = sg
                void += h * vg * sg * v
                if void > vmax:
                    void = vmax
            elif void > 0.0 and vdir * v < speed:  # valve brakes: coast on the void
                extra = speed - vdir * v
                if extra * h > void:
                    extra = void / h
                void -= extra * h
                v += vdir * extra
            speed = vdir * v
        if tgain > 0.0:                          # cam torque at the cam angle
            crank += dcrank
            v -= tgain * (cam_torque(crank + theta, n_cylinders, friction, profile,
                                     preload, lift, spacing) - t_mean)
        if sgain != 0.0 and (v >= on_a or v <= on_r):  # supply sag at the flow limit
            sag += h * sgain * v
            if sag > smax:
                sag = smax
            elif sag < -smax:
                sag = -smax
        theta += h * v
        if theta > hi:                           # mechanical stops
            theta = hi
            void = speed = 0.0
        elif theta < lo:
            theta = lo
            void = speed = 0.0
    return theta, s, void, vdir, speed, sag


def cam_torque(crank_angle: float, n_cylinders: int, friction: float, profile: float,
               preload: float, lift: float, spacing: float) -> float:
    """Four-cylinder camshaft load torque (N·m) at ``crank_angle`` (°CA), thesis
    §4.3.1, Fig. 4-5 (:class:`vvtlab.plants.CamTorque`)."""
    total = n_cylinders * friction
    for i in range(n_cylinders):
        phi = (crank_angle - i * spacing) % 720.0
        if phi < lift:
            s = math.sin(2.0 * math.pi * phi / lift)
            total += profile * s + (preload if s > 0 else -preload if s < 0 else 0.0)
    return total


def evvt_model_substeps(n: int, c, uu: float, wr: float, const_torque: bool,
                        tq: float, n_cylinders: int, friction: float, profile: float,
                        preload: float, lift: float, spacing: float, dth: float,
                        clip: bool, lo: float, hi: float, p: float, we: float, z: float,
                        wt: float, th: float
                        ) -> tuple[float, float, float, float, float]:
    """``n`` exact steps of the EVVT model (:class:`vvtlab.plants.EVVTModel`) with the
    command ``uu`` and ring speed ``wr`` held and the cam torque held at its mid-step
    value; ``c`` = the step's 13 entries of ``A_d`` and 12 of ``B_d``."""
    a00, a01, a02, a03 = c[0], c[1], c[2], c[3]
    a10, a11, a12, a13 = c[4], c[5], c[6], c[7]
    a20, a21, a22, a23 = c[8], c[9], c[10], c[11]
    a33 = c[12]
    b00, b01, b02, b10, b11, b12 = c[13], c[14], c[15], c[16], c[17], c[18]
    b20, b21, b22, b30, b31, b32 = c[19], c[20], c[21], c[22], c[23], c[24]
    half = 0.5 * dth
    for _ in range(n):
        if not const_torque:
            tq = cam_torque(th + half + p, n_cylinders, friction, profile, preload, lift,
                            spacing)
        p, we, z, wt = (
            a00 * p + a01 * we + a02 * z + a03 * wt + b00 * uu + b01 * wr + b02 * tq,
            a10 * p + a11 * we + a12 * z + a13 * wt + b10 * uu + b11 * wr + b12 * tq,
            a20 * p + a21 * we + a22 * z + a23 * wt + b20 * uu + b21 * wr + b22 * tq,
            a33 * wt + b30 * uu + b31 * wr + b32 * tq)
        if clip:
            p = min(max(p, lo), hi)
        th = (th + dth) % 720.0
    return p, we, z, wt, th


def evvt_bench_substeps(n: int, h: float, c: float, w2: float, zw: float, kap: float,
                        lo: float, hi: float, d: float, v: float, phi: float
                        ) -> tuple[float, float, float]:
    """``n`` classical RK4 steps of ``h`` s of the EVVT bench's linear governor
    (speed difference ``d``, its rate ``v``; natural frequency² ``w2``, ``2 zeta
    omega_n`` ``zw``) towards the held target ``c``; the phase integrates ``kap d``
    and stops at ``[lo, hi]`` (:class:`vvtlab.plants.EVVTBench`)."""
    for _ in range(n):
        a1 = w2 * (c - d) - zw * v
        d2, v2 = d + 0.5 * h * v, v + 0.5 * h * a1
        a2 = w2 * (c - d2) - zw * v2
        d3, v3 = d + 0.5 * h * v2, v + 0.5 * h * a2
        a3 = w2 * (c - d3) - zw * v3
        d4, v4 = d + h * v3, v + h * a3
        a4 = w2 * (c - d4) - zw * v4
        phi += h / 6.0 * kap * (d + 2.0 * d2 + 2.0 * d3 + d4)
        d += h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        if phi < lo:
            phi = lo
        elif phi > hi:
            phi = hi
    return d, v, phi
