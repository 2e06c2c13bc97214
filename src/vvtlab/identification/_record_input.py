"""``identify_record``: deprecated; :func:`identify` takes a record or a response itself."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

from vvtlab.identification._identify import Identification, identify
from vvtlab.identification._labels import label_identification
from vvtlab.identification._sources import is_record_like, record_channels
from vvtlab.io import Record

__all__ = ["identify_record"]


def identify_record(data: Record | Any, *, input: Sequence[str] | str | None = None,
                    output: str | Sequence[str] | None = None, dt: float | None = None,
                    command: Sequence[str] | str | None = None, name: str | None = None,
                    **options: Any) -> Identification:
    """Deprecated: :func:`identify` takes the record itself.

    ``identify_record(data, input=..., output=..., **options)`` is
    ``identify(data, input=..., output=..., **options)``; the labels ``command`` and
    ``name`` are :func:`label_identification`'s.  Warns (``DeprecationWarning``).

    Examples
    --------
    >>> import warnings, numpy as np, control, vvtlab as v
    >>> from vvtlab.identification import identify_record
    >>> g = control.c2d(control.ss(control.tf([1], [0.3, 1])), 0.005)
    >>> r = v.inverse_prbs(8, periods=2)
    >>> resp = control.forced_response(g, T=np.arange(r.size) * 0.005, U=r)
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     res = identify_record(resp, q=10, order=1, prbs_order=8, name="G")
    >>> str(w[0].message).split(";")[0], res.model.name
    ('identify_record is deprecated', 'G')
    """
    labels = command is not None or name is not None
    warnings.warn("identify_record is deprecated; use identify(data, input=..., output=...)"
                  + (" and label_identification(res, command=..., name=...)" if labels
                     else ""), DeprecationWarning, stacklevel=2)
    reserved = sorted({"u", "y", "t0", "output_times"} & set(options))
    if reserved:
        raise TypeError(f"identify_record: {reserved} come from data; pass the channel "
                        "names as input= and output=")
    if not is_record_like(data):
        raise TypeError(f"data must be a vvtlab.io.Record or a control.TimeResponseData, got "
                        f"{type(data).__name__}")
    res = identify(data, input=input, output=output, dt=dt, **options)
    if not labels:
        return res
    ch = record_channels(data, input, output, dt)
    return label_identification(res, inputs=ch.inputs, outputs=ch.outputs, command=command,
                                name=name)
