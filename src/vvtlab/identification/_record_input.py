"""Identification straight from records: :func:`identify_record` by channel name.

A :class:`vvtlab.io.Record` or a python-control ``TimeResponseData`` gives the
arrays, the time base and the signal names; :func:`identify` does the rest and
:func:`label_identification` names the models' signals.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from vvtlab.identification._identify import Identification, identify
from vvtlab.identification._labels import label_identification, vector_labels
from vvtlab.io import Record

__all__ = ["identify_record"]


def _pick(labels: Sequence[str], wanted: Sequence[str] | str | None, what: str) -> list[int]:
    if wanted is None:
        return list(range(len(labels)))
    names = [wanted] if isinstance(wanted, str) else list(wanted)
    missing = [n for n in names if n not in labels]
    if missing:
        raise ValueError(f"{what}: {missing} not among the signals {list(labels)}")
    return [list(labels).index(n) for n in names]


def _from_response(data: Any, input: Sequence[str] | str | None,
                   output: Sequence[str] | str | None, dt: float | None
                   ) -> tuple[np.ndarray, np.ndarray, dict[str, Any], list[str], list[str]]:
    t = np.asarray(data.time, dtype=float).ravel()
    U = np.atleast_2d(np.asarray(data.inputs, dtype=float).reshape(-1, t.size))
    Y = np.atleast_2d(np.asarray(data.outputs, dtype=float).reshape(-1, t.size))
    in_labels = list(getattr(data, "input_labels", None) or vector_labels("u", U.shape[0]))
    out_labels = list(getattr(data, "output_labels", None) or vector_labels("y", Y.shape[0]))
    iu, iy = _pick(in_labels, input, "input"), _pick(out_labels, output, "output")
    if dt is None:
        steps = np.diff(t)
        if t.size < 2 or not np.allclose(steps, steps[0], rtol=1e-9, atol=0.0):
            raise ValueError("data: the TimeResponseData time vector is not uniform; give dt")
        dt = float(steps[0])
    u, y = U[iu].T, Y[iy].T
    opts = {"dt": dt, "t0": float(t[0])}
    return (u[:, 0] if u.shape[1] == 1 else u, y[:, 0] if y.shape[1] == 1 else y, opts,
            [in_labels[i] for i in iu], [out_labels[i] for i in iy])


def _from_record(rec: Record, input: Sequence[str] | str | None,
                 output: Sequence[str] | str | None,
                 dt: float | None
                 ) -> tuple[np.ndarray, np.ndarray, dict[str, Any], list[str], list[str]]:
    if input is None or output is None:
        raise ValueError(f"input and output: name the channels of the record (it has "
                         f"{list(rec.channels)})")
    ins = [input] if isinstance(input, str) else list(input)
    for c in ins:
        if c not in rec.fast:
            raise ValueError(f"input: {c!r} is not a fast channel of the record (fast "
                             f"channels: {list(rec.fast)})")
    if not isinstance(output, str) or output not in rec.channels:
        raise ValueError(f"output: {output!r} is not a channel of the record (channels: "
                         f"{list(rec.channels)})")
    if dt is not None and not np.isclose(dt, rec.dt, rtol=1e-9, atol=0.0):
        raise ValueError(f"dt: {dt} s differs from the record's fast period {rec.dt} s")
    u = np.column_stack([rec.fast[c] for c in ins])
    opts: dict[str, Any] = {"dt": rec.dt, "t0": rec.t0}
    if output in rec.events:
        opts["output_times"] = rec.sample_times(output)
    return u[:, 0] if u.shape[1] == 1 else u, rec[output], opts, ins, [output]


def identify_record(data: Record | Any, *, input: Sequence[str] | str | None = None,
                    output: str | Sequence[str] | None = None, dt: float | None = None,
                    command: Sequence[str] | str | None = None, name: str | None = None,
                    **options: Any) -> Identification:
    """:func:`identify` on a record or a python-control response, by channel name.

    Parameters
    ----------
    data : vvtlab.io.Record or control.TimeResponseData
        A record: ``input`` names fast channels, ``output`` a fast or an event
        channel (an event channel's own times become ``output_times``; ``dt`` and
        ``t0`` come from the record).  A ``TimeResponseData`` (e.g. from
        ``control.forced_response``): ``input`` / ``output`` select signals by
        label (default all); ``dt`` from its uniform time vector.
    input : str or sequence of str
        Excitation channel(s) (``r`` in the controller setup; ``[r1, r2]`` general).
    output : str (or sequence of str for a response)
        Measured output channel.
    dt : float, optional
        Checked against the record's period; for a response, overrides its time step.
    command : str or sequence of str, optional
        Name of the plant input in a closed-loop setup (default ``"u"``).
    name : str, optional
        Name of the identified plant (default ``"G"``).
    **options
        Everything else :func:`identify` takes (``q``, ``order``, ``setup``,
        ``controller``, ...).

    Returns
    -------
    Identification
        With named signals (:func:`label_identification`): e.g. the plant
        ``G: u -> phase`` for the controller setup with ``input="r"``,
        ``output="phase"``, ready for ``control.interconnect``.

    Examples
    --------
    >>> import numpy as np, control, vvtlab as v
    >>> from vvtlab.identification import identify_record
    >>> g = control.c2d(control.ss(control.tf([1], [0.3, 1])), 0.005)
    >>> r = v.inverse_prbs(8, periods=2)
    >>> resp = control.forced_response(g, T=np.arange(r.size) * 0.005, U=r)
    >>> res = identify_record(resp, q=10, order=1, prbs_order=8, name="G")
    >>> res.model.name, res.model.input_labels, res.model.output_labels
    ('G', ['u[0]'], ['y[0]'])
    """
    reserved = sorted({"u", "y", "dt", "t0", "output_times"} & set(options))
    if reserved:
        raise TypeError(f"identify_record: {reserved} come from data; pass the channel "
                        "names as input= and output=")
    if isinstance(data, Record):
        u, y, opts, ins, outs = _from_record(data, input, output, dt)
    elif hasattr(data, "time") and hasattr(data, "inputs") and hasattr(data, "outputs"):
        u, y, opts, ins, outs = _from_response(data, input, output, dt)
    else:
        raise TypeError(f"data must be a vvtlab.io.Record or a control.TimeResponseData, got "
                        f"{type(data).__name__}")
    res = identify(u, y, **opts, **options)
    return label_identification(res, inputs=ins, outputs=outs, command=command, name=name)
