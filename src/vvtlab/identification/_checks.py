"""Sanity checks on an identification record: warnings that name the problem."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vvtlab.identification._errors import ExcitationError, RecordTooShortError

__all__: list[str] = []

#: The output "barely moves" when its standard deviation is below this fraction of the
#: excitation's (closed-loop setups: reference and output are both in output units).
FLAT_RATIO = 0.002
#: The output "sits at a limit" when its longest run at its minimum or maximum value
#: covers at least this fraction of the samples.
LIMIT_RUN = 0.1
#: A recorded command "disagrees" with ``K (r - y)`` when the best scalar fit of one on
#: the other is off by more than this relative amount (or leaves this relative residual).
COMMAND_RTOL = 0.1


def _longest_run(mask: NDArray[np.bool_]) -> int:
    if not mask.any():
        return 0
    x = np.concatenate([[0], mask.astype(np.int8), [0]])
    d = np.diff(x)
    return int(np.max(np.flatnonzero(d == -1) - np.flatnonzero(d == 1)))


def output_checks(U: NDArray[np.float64], Y: NDArray[np.float64], setup: str) -> list[str]:
    """Warnings for an output that barely moves or sits at a limit."""
    out: list[str] = []
    for j in range(Y.shape[1]):
        y = Y[:, j]
        name = "y" if Y.shape[1] == 1 else f"y[:, {j}]"
        span = float(np.ptp(y))
        sd = float(np.std(y))
        if span == 0.0:
            out.append(f"output {name} never moves (constant {y[0]:.6g}): nothing can be "
                       "identified from it (is the actuator at a stop, or the sensor dead?)")
            continue
        if setup in ("controller", "general") and U.shape[1] >= Y.shape[1]:
            su = float(np.std(U[:, j]))
            if su > 0 and sd < FLAT_RATIO * su:
                out.append(f"output {name} barely moves: std {sd:.3g} is {100 * sd / su:.2g} % "
                           f"of the reference's {su:.3g} (the loop should follow it); the "
                           "identified gain is not trustworthy (actuator saturated, phase "
                           "at a stop, or wrong null duty?)")
        if np.unique(y).size <= 3:
            out.append(f"output {name} takes only {np.unique(y).size} distinct values "
                       f"({span:.3g} from lowest to highest): it barely moves relative to "
                       "the sensor resolution")
        for lim, what in ((float(np.min(y)), "lower"), (float(np.max(y)), "upper")):
            run = _longest_run(np.abs(y - lim) <= 1e-9 * max(1.0, abs(lim)))
            if run >= LIMIT_RUN * y.size and run > 1:
                out.append(f"output {name} sits at its {what} limit {lim:.6g} for {run} "
                           f"consecutive samples ({100 * run / y.size:.0f} % of the record): "
                           "a mechanical stop or a saturated sensor; that part carries no "
                           "information")
    return out


def command_check(u_recorded: NDArray[np.float64], u_from_spec: NDArray[np.float64],
                  start: int = 0) -> list[str]:
    """Compare a recorded command with ``K (r - y_held)`` from the controller spec."""
    out: list[str] = []
    for j in range(u_recorded.shape[1]):
        a = u_recorded[start:, j] - np.mean(u_recorded[start:, j])  # feedforward/bias out
        b = u_from_spec[start:, j] - np.mean(u_from_spec[start:, j])
        bb = float(b @ b)
        if bb == 0.0:
            continue
        gain = float(a @ b) / bb
        resid = float(np.linalg.norm(a - gain * b)) / max(float(np.linalg.norm(a)), 1e-300)
        if abs(gain - 1.0) > COMMAND_RTOL or resid > 2 * COMMAND_RTOL:
            name = "command" if u_recorded.shape[1] == 1 else f"command[:, {j}]"
            out.append(f"the recorded {name} disagrees with the controller spec: it is "
                       f"{gain:.3g} x K(r - y) (residual {100 * resid:.0f} %), so the loop "
                       "ran another controller than the one given (check the gain); the "
                       "plant is identified from the recorded command")
    return out


#: Least-squares rows per unknown the Markov estimate needs at least (the factor
#: :func:`markov_general` uses: fewer rows and the noise fit is as large as the signal's).
ROWS_PER_UNKNOWN = 2
#: Relative singular value of the centred excitation below which an input direction
#: counts as unexcited (round-off of a constant or duplicated column sits near 1e-16).
RANK_TOL = 1e-8


def refuse_record(U: NDArray[np.float64], n_out: int, ticks: NDArray[np.int64] | None,
                  q: int, order: int | None) -> None:
    """Named errors for records nothing can be identified from (issue 21 point 5)."""
    N, m = U.shape
    Uc = U - U.mean(axis=0)
    sd = np.sqrt(np.mean(Uc ** 2, axis=0))
    if np.any(sd == 0.0):
        j = int(np.flatnonzero(sd == 0.0)[0])
        name = "u" if m == 1 else f"u[:, {j}]"
        raise ExcitationError(f"identify: {name} is constant ({U[0, j]:.6g}): a record "
                              "without excitation holds no information about the plant; "
                              "excite it (e.g. vvtlab.inverse_prbs)")
    if m > 1:
        s = np.linalg.svd(Uc / sd, compute_uv=False)
        if s[-1] <= RANK_TOL * s[0]:
            raise ExcitationError(f"identify: u has rank {int(np.sum(s > RANK_TOL * s[0]))} "
                                  f"of {m} columns (the excitations are collinear): the "
                                  "separate input channels cannot be told apart; excite them "
                                  "independently")
    unknowns = q * m + 1  # q Markov parameters per output and an offset
    need = ROWS_PER_UNKNOWN * unknowns
    rows = (N - q + 1) if ticks is None else int(np.sum(ticks >= q - 1))
    if rows < need:
        what = (f"{q - 1 + need} samples" if ticks is None else
                f"{need} output samples after the first {q - 1} ticks")
        o = "" if order is None else f" and order {order}"
        raise RecordTooShortError(
            f"identify: u, y: the record is too short for q = {q}{o}: {q} Markov "
            f"parameters ({unknowns} unknowns per output with the offset) need at least "
            f"{what} ({ROWS_PER_UNKNOWN} equations per unknown), the record has "
            + (f"{N}" if ticks is None else f"{rows} usable of {ticks.size}")
            + "; record longer or lower q")
