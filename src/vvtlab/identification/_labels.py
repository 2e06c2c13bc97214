"""Signal names on identified models.

python-control connects systems by signal name (``control.interconnect``), so the
models :func:`identify` returns carry names: the plant ``G`` maps the command to the
measured output, the closed-loop model ``H`` the excitation to the output, the loop
controller ``K`` the error ``e`` to the command (:func:`identify` on a record takes
them from its channels, :mod:`._sources`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import TYPE_CHECKING

import control

if TYPE_CHECKING:
    from vvtlab.identification._identify import Identification

__all__ = ["label_identification", "signal_names", "vector_labels"]


def vector_labels(base: str, n: int) -> list[str]:
    return [base] if n == 1 else [f"{base}[{i}]" for i in range(n)]


def _names(given: Sequence[str] | str | None, n: int, base: str, what: str) -> list[str]:
    if given is None:
        return vector_labels(base, n)
    names = [given] if isinstance(given, str) else [str(x) for x in given]
    if len(names) != n:
        raise ValueError(f"{what}: {n} name(s) needed, got {names}")
    return names


def signal_names(x: object) -> list[str] | None:
    """Column names of a pandas ``Series`` / ``DataFrame`` (``None`` for plain arrays)."""
    columns = getattr(x, "columns", None)
    if columns is not None:
        return [str(c) for c in columns]
    name = getattr(x, "name", None)
    return [str(name)] if isinstance(name, str) and hasattr(x, "to_numpy") else None


def _relabel(sys: control.StateSpace | None, inputs: list[str], outputs: list[str],
             name: str) -> control.StateSpace | None:
    if sys is None or sys.ninputs != len(inputs) or sys.noutputs != len(outputs):
        return sys
    return control.StateSpace(sys.A, sys.B, sys.C, sys.D, sys.dt, inputs=inputs,
                              outputs=outputs, states=list(sys.state_labels), name=name)


def label_identification(res: Identification, *, inputs: Sequence[str] | str | None = None,
                         outputs: Sequence[str] | str | None = None,
                         command: Sequence[str] | str | None = None,
                         name: str | None = None) -> Identification:
    """The same result with named signals on every model.

    Parameters
    ----------
    res : Identification
        A result of :func:`identify`.
    inputs : str or sequence of str, optional
        Names of the excitation columns (default ``u`` for the open-loop setup,
        else ``r`` / ``r[i]``).
    outputs : str or sequence of str, optional
        Names of the measured outputs (default ``y`` / ``y[i]``).
    command : str or sequence of str, optional
        Names of the plant inputs in a closed-loop setup (default ``u`` / ``u[i]``);
        for the open-loop setup the plant inputs are ``inputs``.
    name : str, optional
        Name of the plant (default ``"G"``); the closed-loop model is ``name + "_cl"``
        and the loop controller ``"K"``.

    Returns
    -------
    Identification
        ``model`` and ``continuous``: ``command -> outputs``; ``closed_loop``:
        ``inputs -> outputs``; ``controller``: ``e -> command``.
    """
    m_cl = res.closed_loop.ninputs if res.closed_loop is not None else res.model.ninputs
    p = res.model.noutputs
    open_loop = res.setup == "open-loop"
    ins = _names(inputs, m_cl, "u" if open_loop else "r", "inputs")
    outs = _names(outputs, p, "y", "outputs")
    cmd = ins if open_loop else _names(command, res.model.ninputs, "u", "command")
    g = name or "G"
    errors = vector_labels("e", res.controller.ninputs) if res.controller is not None else []
    return dataclasses.replace(
        res, model=_relabel(res.model, cmd, outs, g),
        continuous=_relabel(res.continuous, cmd, outs, f"{g}_c"),
        open_loop_raw=_relabel(res.open_loop_raw, cmd, outs, f"{g}_raw"),
        closed_loop=_relabel(res.closed_loop, ins, outs, f"{g}_cl"),
        controller=_relabel(res.controller, errors, cmd, "K"))
