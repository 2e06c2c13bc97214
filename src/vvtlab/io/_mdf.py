"""MDF4 bench logs (INCA, CANape, ...): channels found by name and group, read selectively.

Only the channels asked for are read (``MDF.select`` by group and index), so
a 300-channel log costs what its three channels cost.  A name found in
several groups is an error listing them, resolved with ``NAME@GROUP`` (the
group's index, acquisition name or comment).  INCA's ``NAME\\DEVICE`` names
are found by the full name or by ``NAME`` alone.  Text channels are skipped
(or refused, when asked for); values are physical (conversions applied).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

import numpy as np

from vvtlab.io._errors import RecordReadError
from vvtlab.io._grid import Series, build_record
from vvtlab.io._limits import ReadLimits
from vvtlab.io._record import Record, check_channel_count
from vvtlab.io._select import ImportOptions, check_alias, split_group

__all__ = ["read_foreign_mdf"]

_MASTER_TYPES = (2, 3)  # master, virtual master
_TEXT_TYPES = range(6, 15)  # strings, byte arrays, MIME, CANopen date/time
_TAG = re.compile(r"<[^>]*>")


def _fail(path: Any, problem: str) -> RecordReadError:
    return RecordReadError(path, "mdf", problem)


def _group_names(group: Any) -> list[str]:
    cg = group.channel_group
    names = []
    for attr in ("comment", "acq_name"):
        text = _TAG.sub(" ", str(getattr(cg, attr, "") or "")).strip()
        if text:
            names.append(text)
    return names


def _label(gi: int, group: Any) -> str:
    names = _group_names(group)
    return f"group {gi} '{names[0]}'" if names else f"group {gi}"


def _is_value(group: Any, ci: int) -> bool:
    return int(group.channels[ci].channel_type) not in _MASTER_TYPES


def _locate(mdf: Any, source: str, path: Any) -> tuple[int, int]:
    """``(group, index)`` of ``NAME`` or ``NAME@GROUP``; errors list the candidates."""
    groups = list(mdf.groups)
    name, group = source, None
    hits = [(g, c) for g, c in mdf.channels_db.get(source, ()) if _is_value(groups[g], c)]
    if not hits:
        name, group = split_group(source)
        hits = [(g, c) for g, c in mdf.channels_db.get(name, ()) if _is_value(groups[g], c)]
    if not hits:
        raise KeyError(f"{path}: unknown channel '{name}'" + _similar(mdf, name))
    if group is not None:
        want = [(g, c) for g, c in hits
                if group == str(g) or group in _group_names(groups[g])]
        if not want:
            raise KeyError(f"{path}: channel '{name}' is not in group '{group}'; it is in "
                           + ", ".join(_label(g, groups[g]) for g, _ in hits))
        hits = want
    if len(hits) > 1:
        where = ", ".join(_label(g, groups[g]) for g, _ in hits)
        raise _fail(path, f"channel '{name}' is in several groups: {where}; choose one with "
                    f"{name}@GROUP (the group's index or name), e.g. {name}@{hits[0][0]}")
    return hits[0]


def _similar(mdf: Any, name: str) -> str:
    low = name.lower().split("\\")[0]
    near = sorted(n for n in mdf.channels_db if low and low in n.lower())[:5]
    return f" (similar: {near})" if near else ""


def _plan_all(mdf: Any, path: Any, text: str) -> list[tuple[str, str, int, int]]:
    """Every value channel of a foreign file: ``(alias, source, group, index)``."""
    plan: list[tuple[str, str, int, int]] = []
    seen: dict[str, int] = {}
    for gi, group in enumerate(mdf.groups):
        for ci, ch in enumerate(group.channels):
            if not _is_value(group, ci):
                continue
            if int(ch.data_type) in _TEXT_TYPES:
                if text == "error":
                    raise _fail(path, f"channel '{ch.name}' ({_label(gi, group)}) holds text, "
                                "not numbers")
                continue
            if ch.name in seen:
                g0 = seen[ch.name]
                raise _fail(path, f"channel '{ch.name}' is in several groups: "
                            f"{_label(g0, mdf.groups[g0])}, {_label(gi, group)}; read it "
                            f"with channels={{ALIAS: '{ch.name}@{gi}'}} (or its group name)")
            seen[ch.name] = gi
            check_alias(ch.name, ch.name, path, "mdf")
            plan.append((ch.name, ch.name, gi, ci))
    return plan


def _plan(mdf: Any, opts: ImportOptions, path: Any) -> list[tuple[str, str, int, int]]:
    if opts.channels is None:
        return _plan_all(mdf, path, opts.text)
    plan = []
    for alias, source in opts.channels:
        gi, ci = _locate(mdf, source, path)
        check_alias(alias, source, path, "mdf")
        if int(mdf.groups[gi].channels[ci].data_type) in _TEXT_TYPES:
            raise _fail(path, f"channel '{source}' ({_label(gi, mdf.groups[gi])}) holds text, "
                        "not numbers; it cannot be a record channel")
        plan.append((alias, source, gi, ci))
    return plan


def read_foreign_mdf(mdf: Any, path: Any, opts: ImportOptions, limits: ReadLimits,
                     bound: Callable[[str, int, Any, ReadLimits], None]) -> Record:
    """The channels ``opts`` names (all value channels by default) as a :class:`Record`."""
    plan = _plan(mdf, opts, path)
    if not plan:
        raise _fail(path, "no numeric channels")
    try:
        check_channel_count(len(plan), "the channels to read")
    except ValueError as exc:
        raise _fail(path, str(exc)) from None
    groups = list(mdf.groups)
    for gi in sorted({g for _, _, g, _ in plan}):
        bound(str(path), gi, groups[gi], limits)
    signals = mdf.select([(None, gi, ci) for _, _, gi, ci in plan], copy_master=False)
    series = []
    for (alias, source, gi, _ci), sig in zip(plan, signals, strict=True):
        samples = np.asarray(sig.samples)
        if samples.ndim != 1 or samples.dtype.kind not in "fiub":
            why = "an array channel" if samples.ndim != 1 else f"{samples.dtype} values"
            if opts.channels is None and opts.text == "skip":
                continue
            raise _fail(path, f"channel '{source}' ({_label(gi, groups[gi])}) holds {why}, "
                        "not numbers")
        series.append(Series(alias=alias, source=source, raster=_label(gi, groups[gi]),
                             times=np.asarray(sig.timestamps, dtype=np.float64),
                             values=np.asarray(samples, dtype=np.float64),
                             unit=str(sig.unit or "")))
    return build_record(path, "mdf", series, fast=opts.fast, dt=opts.dt, snap=opts.snap)
