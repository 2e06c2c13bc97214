"""The arrays, time base and signal names of a record or a python-control response.

:func:`~vvtlab.identification.identify` takes a :class:`vvtlab.io.Record` or a
``control.TimeResponseData`` as its data and picks the channels by name here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vvtlab.identification._labels import vector_labels
from vvtlab.io import Record

__all__ = ["Channels", "is_record_like", "record_channels"]


@dataclass(frozen=True)
class Channels:
    """The picked channels: input and output arrays, time base, names."""

    u: np.ndarray
    y: Any
    dt: float
    t0: float
    output_times: np.ndarray | None
    inputs: list[str]
    outputs: list[str]


def is_record_like(data: object) -> bool:
    """A ``Record`` or anything shaped like a ``TimeResponseData``."""
    return isinstance(data, Record) or (
        hasattr(data, "time") and hasattr(data, "inputs") and hasattr(data, "outputs"))


def _pick(labels: Sequence[str], wanted: Sequence[str] | str | None, what: str) -> list[int]:
    if wanted is None:
        return list(range(len(labels)))
    names = [wanted] if isinstance(wanted, str) else list(wanted)
    missing = [n for n in names if n not in labels]
    if missing:
        raise ValueError(f"identify: {what}: {missing} not among the signals {list(labels)}")
    return [list(labels).index(n) for n in names]


def _squeeze(x: np.ndarray) -> np.ndarray:
    return x[:, 0] if x.ndim == 2 and x.shape[1] == 1 else x


def _from_response(data: Any, input: Sequence[str] | str | None,
                   output: Sequence[str] | str | None, dt: float | None) -> Channels:
    t = np.asarray(data.time, dtype=float).ravel()
    U = np.atleast_2d(np.asarray(data.inputs, dtype=float).reshape(-1, t.size))
    Y = np.atleast_2d(np.asarray(data.outputs, dtype=float).reshape(-1, t.size))
    in_labels = list(getattr(data, "input_labels", None) or vector_labels("u", U.shape[0]))
    out_labels = list(getattr(data, "output_labels", None) or vector_labels("y", Y.shape[0]))
    iu, iy = _pick(in_labels, input, "input"), _pick(out_labels, output, "output")
    if dt is None:
        steps = np.diff(t)
        if t.size < 2 or not np.allclose(steps, steps[0], rtol=1e-9, atol=0.0):
            raise ValueError("identify: data: the TimeResponseData time vector is not "
                             "uniform; give dt")
        dt = float(steps[0])
    return Channels(_squeeze(U[iu].T), _squeeze(Y[iy].T), dt, float(t[0]), None,
                    [in_labels[i] for i in iu], [out_labels[i] for i in iy])


def _from_record(rec: Record, input: Sequence[str] | str | None,
                 output: Sequence[str] | str | None, dt: float | None) -> Channels:
    if input is None or output is None:
        raise ValueError(f"identify: input and output: name the channels of the record (it "
                         f"has {list(rec.channels)})")
    ins = [input] if isinstance(input, str) else list(input)
    for c in ins:
        if c not in rec.fast:
            raise ValueError(f"identify: input: {c!r} is not a fast channel of the record "
                             f"(fast channels: {list(rec.fast)})")
    outs = [output] if isinstance(output, str) else list(output)
    for c in outs:
        if not isinstance(c, str) or c not in rec.channels:
            raise ValueError(f"identify: output: {c!r} is not a channel of the record "
                             f"(channels: {list(rec.channels)})")
    if dt is not None and not np.isclose(dt, rec.dt, rtol=1e-9, atol=0.0):
        raise ValueError(f"identify: dt: {dt} s differs from the record's fast period "
                         f"{rec.dt} s")
    u = np.column_stack([rec.fast[c] for c in ins])
    kinds = {c in rec.events for c in outs}
    times = rec.sample_times(outs[0]) if outs[0] in rec.events else None
    if len(kinds) > 1 or (times is not None and any(
            not np.array_equal(rec.sample_times(c), times) for c in outs)):
        raise ValueError(f"identify: output: {outs} must be all fast channels or event "
                         "channels sampled at the same times")
    y = rec[outs[0]] if len(outs) == 1 else np.column_stack([rec[c] for c in outs])
    return Channels(_squeeze(u), y, rec.dt, rec.t0, times, ins, outs)


def record_channels(data: object, input: Sequence[str] | str | None,
                    output: Sequence[str] | str | None, dt: float | None) -> Channels:
    """The channels of ``data`` (a ``Record`` or a ``TimeResponseData``) by name.

    A record: ``input`` names fast channels, ``output`` fast channels or event channels
    sampled at the same times (an event channel's own times are the output times);
    ``dt`` and ``t0`` are the record's.  A response: ``input`` / ``output`` select
    signals by label (default all), ``dt`` from its uniform time vector unless given.
    """
    if isinstance(data, Record):
        return _from_record(data, input, output, dt)
    return _from_response(data, input, output, dt)
