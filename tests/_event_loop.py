"""A self-contained crank-event loop for identification tests (nothing from vvtlab.simulation).

A continuous linear plant driven by a zero-order-held command ``u(k) = K (r(k) - y_held)``
at every 5 ms tick; the output is sampled at crank events (``events_per_cycle`` per engine
cycle of ``120 / rpm`` s, the engine speed rippling randomly, each event ``lateness`` s
late on average, uniformly jittered in ``[0, 2 lateness]``); the controller uses the latest
sample at or before its tick.  The plant is integrated exactly between ticks and events
(matrix exponential of the augmented ``[[A, B], [0, 0]]``).
"""

from __future__ import annotations

import control
import numpy as np
import scipy.linalg as sla

DT = 0.005


def event_times(n_ticks, rpm, *, rng, events_per_cycle=4, ripple=0.01, lateness=0.0015):
    """Crank-event instants (s) over ``n_ticks * DT``: the crank angle integrates a speed
    ``rpm (1 + ripple * w)`` (``w`` smoothed white noise in [-1, 1], ~50 ms correlation);
    each event is ``uniform(0, 2 lateness)`` s late (mean ``lateness``)."""
    T_end = n_ticks * DT
    fine = 1e-4
    t = np.arange(0.0, T_end + 0.1, fine)
    w = np.convolve(rng.standard_normal(t.size // 50 + 2), np.ones(3) / np.sqrt(3), "same")
    w = np.clip(np.repeat(w, 50)[:t.size], -1.0, 1.0)
    rev = np.cumsum(rpm * (1.0 + ripple * w) / 60.0) * fine  # crank revolutions
    step = 2.0 / events_per_cycle                           # revolutions between events
    phase = rng.uniform(0.0, step)
    targets = np.arange(phase, rev[-1], step)
    te = np.interp(targets, rev, t)
    te = te + rng.uniform(0.0, 2.0 * lateness, te.size)
    return np.sort(te[te < T_end])


def event_loop(plant, Kp, r, te):
    """Sampled output at the event times ``te`` of the loop ``u = Kp (r - y_held)``.

    ``plant``: continuous ``control`` LTI (SISO; a direct term sees the held command).
    Returns ``(te, ye, u)``:
    the events inside the record, their samples and the command at every tick."""
    g = control.ss(plant)
    A, B, C = (np.asarray(x, dtype=float) for x in (g.A, g.B, g.C))
    B, C, D = B[:, 0], C[0], float(np.asarray(g.D, dtype=float)[0, 0])
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, B

    def phi(tau):
        E = sla.expm(M * tau)
        return E[:n, :n], E[:n, n]

    Ad, Bd = phi(DT)
    N = r.size
    te = np.asarray(te, dtype=float)
    kk = np.ceil(te / DT - 1e-9).astype(int)  # the tick at which the controller sees it
    keep = kk < N
    te, kk = te[keep], kk[keep]
    # state at event = Phi(tau) x(k-1) + Gam(tau) u(k-1), tau = te - (k-1) DT
    mats = [phi(float(t - (k - 1) * DT)) for t, k in zip(te, kk, strict=True)]
    ye = np.empty(te.size)
    u = np.empty(N)
    x = np.zeros(n)
    yh = 0.0
    j = 0
    u_prev = 0.0
    x_prev = x.copy()
    for k in range(N):
        while j < te.size and kk[j] == k:
            Ea, Eb = mats[j]
            ye[j] = float(C @ (Ea @ x_prev + Eb * u_prev)) + D * u_prev
            yh = ye[j]
            j += 1
        uk = Kp * (r[k] - yh)
        u[k] = uk
        x_prev, u_prev = x, uk
        x = Ad @ x + Bd * uk
    return te[:j], ye[:j], u


def resonant_plant(zeta=0.05, f_n=3.0, pole=8.0):
    """``pole wn^2 / ((s^2 + 2 zeta wn s + wn^2)(s + pole))`` (DC gain 1), issue 21."""
    wn = 2 * np.pi * f_n
    return control.tf([pole * wn ** 2], np.polymul([1.0, 2 * zeta * wn, wn ** 2], [1.0, pole]))
