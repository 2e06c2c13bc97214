"""The exact periodic PRBS estimator (SPEC §2, thesis §2.2, G. Zhu 2000).

:func:`markov_prbs` is a short sequence of stages: recognize the PRBS
(:func:`~vvtlab.identification._prbs_detect.detect_prbs`), choose the
steady-state window, take the output samples in it, remove the output offset,
check that every residue of the period is visited, and fold the samples onto
one period (:func:`_fold_prbs`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vvtlab._validate import check_choice, check_integer
from vvtlab.identification._data import (
    MarkovEstimate,
    as_2d,
    check_dt,
    check_ticks,
    output_ratio,
)
from vvtlab.identification._prbs_detect import PRBS_ORDERS, PrbsKind, circ_xcorr, detect_prbs
from vvtlab.signals import mseq_period

__all__ = ["markov_prbs"]


def markov_prbs(u: ArrayLike, y: ArrayLike, *, dt: float = 1.0,
                prbs_order: int | None = None, kind: PrbsKind = "auto",
                discard_periods: int | None = None,
                output_ticks: ArrayLike | None = None,
                output_offset: float | ArrayLike | None = None) -> MarkovEstimate:
    """Exact Markov parameters from steady-state periods of PRBS data (SPEC §2).

    Parameters
    ----------
    u : array_like, shape (N,), (N, 1) or (N, 2)
        Fast-rate PRBS input (plain m-sequence or inverse PRBS, any offset).
        Two columns: one inverse and one plain PRBS of the same order applied
        at the same time (e.g. ``r1`` and ``r2`` of the general setup), see Notes.
    y : array_like, shape (N, p), or (K, p) with ``output_ticks``
        Output, at every fast tick or only at ``output_ticks``.
    dt : float, optional
        Fast sample period, s (stored in the result).
    prbs_order : int, optional
        PRBS order ``n``; detected from the input's period when omitted.
    kind : {"auto", "inverse", "plain"}, optional
        PRBS kind; ``"auto"`` tells them apart by ``u(k + m) = -u(k)``.
    discard_periods : int, optional
        Whole input periods dropped at the start as transient.  Default: only
        the measured start-up transient is skipped (see Notes; ``discarded`` says
        how many samples) when the record holds at least two periods, else
        nothing (with a warning).
    output_ticks : array_like of int, shape (K,), optional
        Fast-grid index of each output sample (multi-rate data, see
        :func:`event_ticks`).
    output_offset : float or array_like, shape (p,), optional
        Known output operating point, subtracted before folding.  Default:
        none for the plain PRBS; estimated for the inverse PRBS (see Notes).

    Returns
    -------
    MarkovEstimate
        ``markov`` has ``m = 2**n - 1`` entries (the folded impulse response).

    Raises
    ------
    ValueError
        Record shorter than one period, input not a PRBS, NaN in the data,
        or slow output samples that do not visit every residue of the PRBS
        period (``gcd(p, m) > 1`` for an output every ``p`` ticks).

    Notes
    -----
    With the periodic cross-correlation ``R(tau)`` of one steady-state period
    (``(1/P) sum_k y(k) u(k - tau)``, ``P`` the input period), the plain
    m-sequence of level ``a`` and period ``m`` gives exactly

    ``M_tau = m / (a^2 (m + 1)) [R(tau) + sum_j R(j)]``

    and the inverse PRBS (period ``2m``, ``u(k + m) = -u(k)``)

    ``M_tau = m / (a^2 (m + 1)) [R(tau) + (-1)^tau sum_{j<m} (-1)^j R(j)]``,

    free of the ``O(1/m)`` bias of plain correlation (the correction term ``T``,
    on the one weakly excited harmonic, is taken from the period's tail when the
    two agree within 3 white-noise standard errors, which halves the variance).  What remains is the
    folding of the impulse response beyond one period,
    ``M_tau = g_tau + g_{tau+m} + ...`` (plain) or ``g_tau - g_{tau+m} + ...``
    (inverse), which costs low-frequency gain when ``m`` is short (thesis
    §2.4.5).  Periods are averaged to reduce noise.  The inverse PRBS rejects a
    constant output offset (the output mean is removed); the plain PRBS has a
    DC component, so ``y`` must be given as a deviation from its operating
    point.

    Start-up transient (default): the output of the first period is compared
    with the steady-state period folded from all later samples; the transient
    ends at the first two consecutive blocks of 32 output samples whose mean
    squared deviation is at the noise level (variance of the first period's
    second half; a one-sided 3-sigma test of the block's chi-square mean; on
    noise-free data 1e-12 of the output RMS).  Everything after it is folded,
    a last partial period included, so that no more than the transient is lost
    (issue 22: the whole first period was a sixth of a 6-period record).  A
    transient that reaches the period's second half discards the whole first
    period (note).  What stays below the noise adds a bias of order
    ``sqrt(sum t(k)^2 / (sigma^2 N))`` noise standard errors, small.

    Multi-rate: every slow sample at tick ``k`` is assigned to the residue
    ``k mod m`` of one period (with the sign ``(-1)^(k div m)`` for the inverse
    PRBS, which is antiperiodic); samples of the same residue are averaged.
    This reconstructs one fast-rate steady-state period exactly when every
    residue is visited, which for a regular output every ``p`` ticks requires
    ``gcd(p, m) = 1`` and at least ``p`` periods of ``m`` samples (G. Zhu, 2000).
    Output offset with the inverse PRBS: ``y = y0 + s x_r`` (``s = ±1`` by half
    period), so ``y0`` is exact from any residue sampled in both halves (always
    for single-rate data or odd ``p``).  With an even ``p`` every residue is
    sampled in one half only and ``y0`` is not identifiable from the data; the
    mean of the slow samples is used then, which leaves a bias of order
    ``a |H(-1)| / m`` (negligible for low-pass plants sampled fast) — pass
    ``output_offset`` when it is known.

    Two simultaneous excitations: over the common period ``2m`` an inverse
    PRBS (antiperiodic) has only odd harmonics and a plain PRBS (period ``m``)
    only even ones, so correlating one steady-state ``2m`` period of ``y`` with
    either input cancels the other's response exactly; each column then gets
    its own formula above.  The slow output must visit every residue of ``2m``
    (``p`` odd), and ``y`` must be a deviation from its operating point.

    References
    ----------
    Z. Ren, thesis §2.2, eq. (2.1)-(2.8); G. Zhu, "Weighted multirate q-Markov
    Cover identification using PRBS", Math. Probl. Eng. 6 (2000) 201-224.

    Examples
    --------
    >>> import numpy as np, scipy.signal as sig, vvtlab as v
    >>> from vvtlab.identification import markov_prbs
    >>> u = v.inverse_prbs(7, periods=3)
    >>> y = sig.lfilter([0.0, 0.5], [1.0, -0.5], u)
    >>> est = markov_prbs(u, y, prbs_order=7)
    >>> (np.round(est.markov[:4, 0, 0], 6) + 0.0).tolist()  # + 0.0: no "-0.0"
    [0.0, 0.5, 0.25, 0.125]
    """
    d = check_dt(dt)
    check_choice(kind, "markov_prbs: kind", ("auto", "inverse", "plain"))
    U = as_2d(u, "u")
    Y = as_2d(y, "y")
    ticks = check_ticks(output_ticks, U.shape[0], Y.shape[0])
    if prbs_order is not None:
        prbs_order = check_integer(prbs_order, "markov_prbs: prbs_order",
                                   lo=PRBS_ORDERS[0], hi=PRBS_ORDERS[-1])
    if U.shape[1] == 2:
        return _markov_prbs_pair(U, Y, ticks, d, prbs_order, discard_periods, output_offset)
    if U.shape[1] != 1:
        raise ValueError(f"u: method 'prbs' takes one input channel, or two (an inverse and "
                         f"a plain PRBS of the same order), got {U.shape[1]}; excite the "
                         "inputs in separate records or use method='general'")
    # 1. the input: order, kind, period, level and offset of the PRBS
    u1 = U[:, 0]
    n, kd, period, a, offset = detect_prbs(u1, prbs_order, kind)
    m, sign_fold = mseq_period(n), kd == "inverse"
    # 2. the steady-state window: after the measured start-up transient (default) or
    #    after whole discarded periods
    N = u1.shape[0]
    n_per = N // period
    notes: list[str] = []
    y0: NDArray[np.float64] | None = None
    if discard_periods is None and n_per >= 2:
        start, stop, note, y0, y0_note = _transient_window(Y, ticks, N, period, m,
                                                           sign_fold, output_offset)
        notes += [note] if note else []
    else:
        disc = steady_periods(n_per, discard_periods, period)
        if discard_periods is None and disc == 0:
            msg = ("markov_prbs: only one input period recorded; it is used without "
                   "discarding a transient period (the estimate includes the start-up "
                   "transient)")
            warnings.warn(msg, RuntimeWarning, stacklevel=2)
            notes.append(msg)
        start, stop = disc * period, n_per * period
    # 3. the output samples in the window, their residues and half-period signs (the
    #    phase of the input period is counted from sample 0 whatever the window)
    ys, kk = window_samples(Y, ticks, start, stop)
    res, sgn = _residue_signs(kk, m, sign_fold)
    # 4. the output operating point removed (measured on the steady-state periods)
    per_used = (stop - start) / period
    if y0 is None:
        whole = (kk - start) < int(per_used) * period
        ys, y0_note = _remove_offset(ys, res, sgn, m, output_offset, sign_fold, whole)
    else:
        ys = ys - y0
    notes += [y0_note] if y0_note else []
    # 5. every residue of the period visited (gcd(p, m) = 1 for a regular slow output)
    ratio = output_ratio(ticks)
    _check_residues(res, m, n, ratio)
    # 6. fold onto one period and apply the exact formula (eq. 2.7 / 2.8); whole
    #    periods of the window are the blocks of the per-period estimates (a last
    #    partial period joins the block before it)
    w = (u1[:period] - offset) / a  # unit-level one period (phase 0)
    M, blocks, note = _fold_prbs((kk - start) // period, res, sgn[:, None] * ys, m, w, a,
                                 sign_fold, int(per_used))
    notes += [note] if note else []
    return MarkovEstimate(markov=M, method="prbs", dt=d, prbs_order=n,
                          prbs_kind=kd, period=period, periods_used=float(per_used),
                          discarded=start, amplitude=a, input_offset=np.array([offset]),
                          output_ratio=ratio, notes=tuple(notes), per_period=blocks)


def steady_periods(n_per: int, discard_periods: int | None, period: int) -> int:
    """Input periods discarded as transient: ``discard_periods``, default 1 when the
    record holds two or more whole periods of ``period`` samples, else 0."""
    if discard_periods is None:
        disc = 1 if n_per >= 2 else 0
    else:
        disc = check_integer(discard_periods, "markov_prbs: discard_periods", lo=0)
    if n_per - disc < 1:
        raise ValueError(f"u: record holds {n_per} whole period(s) of {period} samples; "
                         f"with discard_periods={disc} nothing is left")
    return disc


def window_samples(Y: NDArray[np.float64], ticks: NDArray[np.int64] | None, start: int,
                   stop: int) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Output samples whose fast tick lies in ``[start, stop)``, and those ticks."""
    if ticks is None:
        return Y[start:stop], np.arange(start, stop)
    sel = (ticks >= start) & (ticks < stop)
    if not np.any(sel):
        raise ValueError("output_times: no output sample falls in the steady-state "
                         "periods of the input")
    return Y[sel], ticks[sel]


def _residue_signs(kk: NDArray[np.int64], m: int, sign_fold: bool
                   ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Residue ``k mod m`` of each fast tick and its sign ``(-1)^(k div m)`` (inverse
    PRBS, antiperiodic over ``m``; all ones for the plain PRBS)."""
    if kk.size and kk[-1] - kk[0] == kk.size - 1:  # consecutive ticks: tile, no division
        k0 = int(kk[0])
        r0, h0 = k0 % m, (k0 // m) % 2
        reps = (r0 + kk.size) // m + 1
        res = np.tile(np.arange(m, dtype=np.int64), reps)[r0:r0 + kk.size]
        if not sign_fold:
            return res, np.ones(kk.size)
        half = np.where((np.arange(reps) + h0) % 2 == 1, -1.0, 1.0)
        return res, np.repeat(half, m)[r0:r0 + kk.size]
    res = kk % m
    sgn = np.where((kk // m) % 2 == 1, -1.0, 1.0) if sign_fold else np.ones(kk.shape)
    return res, sgn


#: Transient detection: squared deviations of the first period from the steady-state
#: periods, averaged over blocks of this many output samples.
TRANSIENT_BLOCK = 32
#: A block is quiet when its mean squared deviation (in units of the noise variance)
#: is below ``1 + TRANSIENT_Z sqrt(2 / dof)``: a one-sided z-test of a chi-square mean.
TRANSIENT_Z = 3.0
#: Noise-free data: deviations below this fraction of the output's RMS count as none.
TRANSIENT_FLOOR = 1e-12


def _transient_window(Y: NDArray[np.float64], ticks: NDArray[np.int64] | None, N: int,
                      period: int, m: int, sign_fold: bool,
                      output_offset: float | ArrayLike | None
                      ) -> tuple[int, int, str, NDArray[np.float64], str]:
    """``(start, stop, note, y0, y0_note)``: the window of all samples after the
    start-up transient, and the output operating point from the periods after the first.

    The first period's output is compared with the steady-state period folded from
    all later samples; the transient ends at the first two consecutive blocks of
    :data:`TRANSIENT_BLOCK` samples whose mean squared deviation is at the noise
    level (the variance measured over the first period's second half).  A transient
    that reaches the second half, or too few samples to tell, discards the whole
    first period (the default before)."""
    ys, kk = window_samples(Y, ticks, 0, N)
    res, sgn = _residue_signs(kk, m, sign_fold)
    later = kk >= period  # the operating point from the steady-state periods only
    whole = (kk - period) < (N - period) // period * period
    y0, y0_note = _output_offset(ys[later], res[later], sgn[later], m, output_offset,
                                 sign_fold, whole[later])
    ys = ys - y0
    x = sgn[:, None] * ys
    p = x.shape[1]
    cnt = np.bincount(res[later], minlength=m)
    xbar = np.stack([np.bincount(res[later], weights=x[later, j], minlength=m)
                     for j in range(p)], axis=1) / np.maximum(cnt, 1)[:, None]
    first = ~later
    kf = kk[first]
    note = "start-up transient: the first input period discarded ({why})"
    if not np.all(cnt[res[first]] > 0):
        return (period, N, note.format(why="the later periods miss residues of the first"),
                y0, y0_note)
    d = x[first] - xbar[res[first]]
    second = kf >= period // 2
    nb = int(np.sum(~second)) // TRANSIENT_BLOCK
    if nb < 2 or int(np.sum(second)) < TRANSIENT_BLOCK:
        return (period, N, note.format(
            why="too few output samples in the first period to measure the transient"),
            y0, y0_note)
    rms = np.sqrt(np.mean(ys ** 2, axis=0))
    v = np.maximum(np.mean(d[second] ** 2, axis=0), (TRANSIENT_FLOOR * rms) ** 2)
    v = np.where(v > 0, v, 1.0)  # an output identically zero: nothing to detect
    z = np.mean(d[:nb * TRANSIENT_BLOCK] ** 2 / v, axis=1)
    e = z.reshape(nb, TRANSIENT_BLOCK).mean(axis=1)
    quiet = e <= 1.0 + TRANSIENT_Z * np.sqrt(2.0 / (TRANSIENT_BLOCK * p))
    pair = quiet[:-1] & quiet[1:]
    if not np.any(pair):
        return (period, N, note.format(
            why="the transient lasts into the second half of the period"), y0, y0_note)
    b = int(np.argmax(pair))
    return (0 if b == 0 else int(kf[b * TRANSIENT_BLOCK])), N, "", y0, y0_note


def _remove_offset(ys: NDArray[np.float64], res: NDArray[np.int64], sgn: NDArray[np.float64],
                   m: int, output_offset: float | ArrayLike | None, sign_fold: bool,
                   whole: NDArray[np.bool_] | None = None
                   ) -> tuple[NDArray[np.float64], str]:
    """Output samples minus the operating point (given, or estimated for the inverse
    PRBS, see :func:`markov_prbs` Notes), and a note when the estimate is biased.
    ``whole`` marks the samples of whole input periods (the mean is taken over them
    when no residue is sampled in both half periods)."""
    y0, note = _output_offset(ys, res, sgn, m, output_offset, sign_fold, whole)
    return ys - y0, note


def _output_offset(ys: NDArray[np.float64], res: NDArray[np.int64], sgn: NDArray[np.float64],
                   m: int, output_offset: float | ArrayLike | None, sign_fold: bool,
                   whole: NDArray[np.bool_] | None = None
                   ) -> tuple[NDArray[np.float64], str]:
    """The output operating point ``(p,)`` of :func:`_remove_offset` and its note."""
    p = ys.shape[1]
    if output_offset is not None:
        y0 = np.broadcast_to(np.asarray(output_offset, dtype=float), (p,))
        if not np.all(np.isfinite(y0)):
            raise ValueError("output_offset must be finite")
        return y0, ""
    if not sign_fold:
        return np.zeros(p), ""
    # y = y0 + s x_r: y0 is exact from residues sampled in both half periods
    half = res + m * (sgn < 0)  # residue in the positive (0..m-1) or negative half
    cnt = np.bincount(half, minlength=2 * m)
    cp, cn = cnt[:m], cnt[m:]
    both = (cp > 0) & (cn > 0)
    if not np.any(both):
        return (ys if whole is None else ys[whole]).mean(axis=0), (
            "output offset estimated by the mean of the slow samples (every residue is "
            "sampled in one half period only): bias of order a |H(-1)| / m; pass "
            "output_offset if it is known")
    acc = np.stack([np.bincount(half, weights=ys[:, j], minlength=2 * m)
                    for j in range(p)], axis=1)
    sp, sn = acc[:m], acc[m:]
    y0 = 0.5 * (sp[both] / cp[both, None] + sn[both] / cn[both, None]).mean(axis=0)
    return np.asarray(y0, dtype=float), ""


def _check_residues(res: NDArray[np.int64], m: int, n: int, ratio: int | None) -> None:
    """Refuse slow samples that miss a residue of the period, saying why (gcd, length)."""
    missing = int(np.sum(np.bincount(res, minlength=m) == 0))
    if not missing:
        return
    if ratio is None:
        detail = (" The event-based output does not visit every residue of the period; "
                  "record more periods or use method='general'.")
    elif (g := math.gcd(ratio, m)) > 1:
        detail = (f" The output comes every p = {ratio} fast ticks and gcd(p, m) = "
                  f"gcd({ratio}, {m}) = {g}, so only every {g}-th residue is ever "
                  f"sampled; choose a PRBS order with gcd(p, 2**n - 1) = 1 (p = 6 "
                  "needs odd n, p = 5 needs n not a multiple of 4) or another "
                  "output rate.")
    else:
        detail = (f" With an output every p = {ratio} ticks all residues need at "
                  f"least {ratio} periods of m = {m} samples after the discarded "
                  "transient; record more periods.")
    raise ValueError(f"output_times: the slow output samples visit {m - missing} of the "
                     f"{m} residues of the order-{n} PRBS period.{detail}")


#: Pretest of the weakly excited term: the tail estimate replaces the exact one when the
#: two agree within this many standard errors (from the per-period spread).
WEAK_TERM_SE = 3.0


def _fold_prbs(blk: NDArray[np.int64], res: NDArray[np.int64], ys: NDArray[np.float64],
               m: int, w: NDArray[np.float64], a: float, sign_fold: bool, n_blocks: int
               ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, str]:
    """Markov parameters ``(m, p, 1)`` from signed samples folded onto the m residues,
    the per-period estimates ``(k, m, p, 1)`` (``None`` if fewer than two periods or a
    period alone misses a residue) and a note.

    The exact formula's correction term ``T`` (inverse PRBS: ``sum (-1)^j R(j)``, the
    response at the Nyquist frequency; plain: ``sum R(j)``, at DC) is carried by the one
    harmonic the PRBS excites with power ``a^2 / m`` only, so its noise doubles the
    variance of every lag.  Where the response has died out (second half of the period)
    ``M_tau = 0`` gives ``T`` from many lags instead; it is used when it agrees with the
    exact ``T`` within ``WEAK_TERM_SE`` standard errors (white-noise standard error of
    ``T``, from the spread of the samples about their residue's mean: any number of
    periods; never on noise-free data, where the exact value is kept).  Accepted, the
    tail value differs from the exact one by at most ``WEAK_TERM_SE`` times the noise of
    one Markov parameter."""
    p = ys.shape[1]
    k = max(int(n_blocks), 1)
    flat = np.minimum(blk, k - 1) * m + res
    cnt = np.bincount(flat, minlength=k * m).reshape(k, m).astype(float)
    acc = np.stack([np.bincount(flat, weights=ys[:, j], minlength=k * m)
                    for j in range(p)], axis=-1).reshape(k, m, p)
    x_all = acc.sum(axis=0) / cnt.sum(axis=0)[:, None]
    per_ok = k >= 2 and bool(np.all(cnt > 0))
    cols = [x_all] + ([acc[i] / cnt[i][:, None] for i in range(k)] if per_ok else [])
    X = np.concatenate(cols, axis=1)  # (m, p (1 + k))
    yper = np.concatenate([X, -X], axis=0) if sign_fold else X
    R = circ_xcorr(yper, w)[:m]  # unit-level input
    alt = np.where(np.arange(m) % 2 == 0, 1.0, -1.0) if sign_fold else np.ones(m)
    T = alt @ R
    tail = -(alt[m // 2:, None] * R[m // 2:])  # = T + noise where the response has died
    T_tail = tail.mean(axis=0)
    c = m / (m + 1.0)
    note = ""
    T_use = T.copy()
    n_r = cnt.sum(axis=0)  # samples folded onto each residue
    dof = int(n_r.sum()) - m
    if dof > 0:
        # white-noise standard error of T from the spread of the samples about their
        # residue's mean: T = (1/m) sum_r +-X_r, so var T = sum_r var(X_r) / m^2
        dev = ys - x_all[res]
        sigma2 = np.sum(dev ** 2, axis=0) / dof
        se = np.sqrt(sigma2 * np.sum(1.0 / n_r) / m ** 2 * (1.0 + 1.0 / tail.shape[0]))
        dm = (T - T_tail)[:p]
        noisy = se > 1e-9 * np.abs(R[:, :p]).max(axis=0)  # noise-free data: keep exact
        ok = noisy & (np.abs(dm) <= WEAK_TERM_SE * se)
        if np.any(ok):
            T_use[:p] = np.where(ok, T_tail[:p], T[:p])
            what = "Nyquist" if sign_fold else "DC"
            note = (f"the weakly excited {what} term of the exact formula was taken from "
                    f"the second half of the period (agrees with the exact value within "
                    f"{WEAK_TERM_SE:g} standard errors; half the noise variance)")
    M = c * (R + alt[:, None] * T_use[None, :]) / a  # the input had level a, not 1
    main = M[:, :p, None]
    blocks = M[:, p:].reshape(m, k, p).transpose(1, 0, 2)[..., None] if per_ok else None
    return np.asarray(main, dtype=float), blocks, note


def _markov_prbs_pair(U: NDArray[np.float64], Y: NDArray[np.float64],
                      ticks: NDArray[np.int64] | None, d: float, prbs_order: int | None,
                      discard_periods: int | None,
                      output_offset: float | ArrayLike | None) -> MarkovEstimate:
    """Two simultaneous excitations: one inverse and one plain PRBS of the same order.

    Over the common period ``2m`` the inverse PRBS (antiperiodic) lives on the odd
    harmonics and the plain PRBS (period ``m``) on the even ones, so the two
    responses separate exactly: correlating one ``2m`` steady-state period of
    ``y`` with either input cancels the other's contribution identically."""
    N = U.shape[0]
    info = []
    for j in range(2):
        try:
            info.append(detect_prbs(U[:, j], prbs_order, "auto"))
        except ValueError as exc:
            raise ValueError(f"u[:, {j}]: {exc}") from exc
    kinds = [i[1] for i in info]
    orders = [i[0] for i in info]
    if sorted(kinds) != ["inverse", "plain"] or orders[0] != orders[1]:
        raise ValueError("u: two simultaneous PRBS excitations must be one inverse and one "
                         "plain PRBS of the same order (they occupy the odd and the even "
                         f"harmonics of the 2m period); got {kinds[0]} order {orders[0]} "
                         f"and {kinds[1]} order {orders[1]} — use method='general'")
    n = orders[0]
    m = mseq_period(n)
    P = 2 * m
    if N < P:
        raise ValueError(f"u: record of {N} samples is shorter than one common period "
                         f"2m = {P} of the two order-{n} PRBS")
    n_per = N // P
    notes: list[str] = []
    if discard_periods is None and n_per >= 2:  # only the measured start-up transient
        start, stop, note, _, _ = _transient_window(Y, ticks, N, P, P, False,
                                                    output_offset)
        notes += [note] if note else []
    else:
        disc = steady_periods(n_per, discard_periods, P)
        if disc == 0:
            notes.append("only one common period: no transient period discarded")
        start, stop = disc * P, n_per * P
    p = Y.shape[1]
    ys, kk = window_samples(Y, ticks, start, stop)
    res = kk % P  # the phase of the common period counted from sample 0
    ys, _ = _remove_offset(ys, res, np.ones(res.shape), P, output_offset, False)
    count = np.bincount(res, minlength=P)
    missing = int(np.sum(count == 0))
    ratio = output_ratio(ticks)
    if missing:
        extra = ""
        if ratio is not None and math.gcd(ratio, P) > 1:
            extra = (f" The output comes every p = {ratio} ticks and gcd(p, 2m) = "
                     f"{math.gcd(ratio, P)}: with an inverse and a plain PRBS together every "
                     "residue of 2m is needed, so p must be odd and coprime to m.")
        raise ValueError(f"output_times: the slow output samples visit {P - missing} of the "
                         f"{P} residues of the common 2m period.{extra}")
    acc = np.stack([np.bincount(res, weights=ys[:, j], minlength=P) for j in range(p)],
                   axis=1)
    yper = acc / count[:, None]
    c = m / (m + 1.0)
    Ms = []
    for j in range(2):
        _, kd, _, a, off = info[j]
        w = (U[:P, j] - off) / a
        R = circ_xcorr(yper, w)
        if kd == "inverse":
            alt = np.where(np.arange(m) % 2 == 0, 1.0, -1.0)
            Mj = c * (R[:m] + alt[:, None] * (alt @ R[:m])[None, :])
        else:
            Mj = c * (R[:m] + R[:m].sum(axis=0)[None, :])
        Ms.append(Mj / a)
    M = np.stack(Ms, axis=2)
    notes.append("two excitations: inverse and plain PRBS separated on odd/even harmonics; "
                 "the plain PRBS has a DC component, so y must be a deviation from the "
                 "operating point (or pass output_offset)")
    return MarkovEstimate(markov=M, method="prbs", dt=d, prbs_order=n,
                          prbs_kind="+".join(kinds), period=P,
                          periods_used=float((stop - start) / P), discarded=start,
                          amplitude=float(info[0][3]),
                          input_offset=np.array([info[0][4], info[1][4]]),
                          output_ratio=ratio, notes=tuple(notes))
