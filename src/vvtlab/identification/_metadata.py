"""What a model file says about the identification that made it (CLI and app alike)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from vvtlab.identification._identify import Identification
from vvtlab.identification._lti import dc_gain

__all__ = ["identification_metadata"]

#: What the identified ``model`` of every :class:`Identification` is.
MODEL_TEXT = "open-loop plant, discrete at the input rate (sampling delay lumped in)"


def identification_metadata(result: Identification, *, created_by: str, data: str,
                            inputs: Sequence[str], output: str,
                            output_time: str | None = None,
                            output_mode: str = "samples",
                            controller: str | None = None,
                            command: str | None = None,
                            name: str | None = None,
                            units: Mapping[str, str] | None = None,
                            time_column: str | None = None) -> dict[str, Any]:
    """The metadata ``vvtlab identify`` and the workbench store with an identified model.

    Pass it to :func:`vvtlab.io.save_model` as ``metadata``; every field is
    JSON-ready.  The settings the result does not record itself (where the
    data came from, which channels, the controller spec as typed) are the
    keyword arguments; the rest is read from ``result``.

    Parameters
    ----------
    result : Identification
        What :func:`vvtlab.identify` returned.
    created_by : str
        The tool and version, e.g. ``"vvtlab identify (vvtlab 0.1)"``.
    data : str
        Where the record came from (a file name, ``"example: ..."``).
    inputs, output : str
        Channel names of the excitation(s) and of the output.
    output_time : str, optional
        Channel of the output's sample times (an event channel's own name), or
        None when the output is on the fast grid.
    output_mode : {"samples", "held"}
        How an event output was used; stored only with ``output_time``.
    controller : str, optional
        The loop controller's spec as given (``"P:0.5"``, a model file name).
    command : str, optional
        The recorded command channel (controller setup), if used.
    name : str, optional
        The model's name (python-control system name).
    units : mapping of str to str, optional
        The record's channel units; stored for the model's input and output
        labels (``{"inputs": [...], "outputs": [...]}``).
    time_column : str, optional
        The table's time column the record was read with (``vvtlab identify
        --time-column``, :func:`vvtlab.io.read_record`'s ``time_column``), or
        None for the default ``t``; stored so the identification can be
        repeated from the file.

    Returns
    -------
    dict

    Examples
    --------
    >>> from scipy.signal import lfilter
    >>> from vvtlab.identification import PrbsOptions, identify
    >>> from vvtlab.signals import prbs
    >>> u = prbs(7, periods=3)
    >>> y = lfilter([0.0, 0.5], [1.0, -0.5], u)  # y+ = 0.5 y + 0.5 u: DC gain 1
    >>> res = identify(u, y, dt=0.005, q=20, order=1, options=PrbsOptions(prbs_order=7))
    >>> md = identification_metadata(res, created_by="doc", data="x.csv", inputs=["u"],
    ...                              output="y")
    >>> md["setup"], md["markov"], md["order"], round(md["dc_gain"][0][0], 6)
    ('open-loop', 20, 1, 1.0)
    """
    timed = output_time is not None
    md: dict[str, Any] = {
        "created_by": created_by,
        "data": data,
        "time_column": time_column,
        "input": list(inputs), "output": output,
        "output_time": output_time,
        "dt": result.dt, "setup": result.setup, "method": result.method,
        "approach": result.approach,
        "output_mode": output_mode if timed else None,
        "markov": result.q, "order": result.order, "suggested_order": result.suggested_order,
        "loop_method": result.loop_method, "command": command,
        "prbs_order": result.estimate.prbs_order, "prbs_kind": result.estimate.prbs_kind,
        "periods_used": result.estimate.periods_used, "output_ratio": result.output_ratio,
        "controller": controller,
        "cancelled_pairs": [[repr(p), repr(z)] for p, z in result.cancelled],
        "singular_values": [float(x) for x in result.singular_values[:20]],
        "dc_gain": np.asarray(dc_gain(result.model)).tolist(),
        "model": MODEL_TEXT,
        "notes": list(result.notes),
        "name": name,
    }
    if units is not None:
        model = result.model
        md["units"] = {"inputs": [units.get(c) for c in model.input_labels],
                       "outputs": [units.get(c) for c in model.output_labels]}
    return md
