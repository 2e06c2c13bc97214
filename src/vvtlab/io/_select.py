"""Import options of :func:`vvtlab.io.read_record`: which channels, under which names.

``channels`` maps an alias (the record's channel name) to a source name in
the file, optionally qualified by its group (MDF4) as ``NAME@GROUP``; a list
of names keeps the names.  :class:`ImportOptions` carries the options to
every reader (and, as JSON, to the isolated reader's child process).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from vvtlab._validate import check_real
from vvtlab.io._errors import RecordReadError
from vvtlab.io._record import Record, check_channel_count

__all__ = ["ImportOptions", "check_alias", "parse_channels", "select_from_record"]

TextPolicy = Literal["skip", "error"]


def parse_channels(channels: Mapping[str, str] | Sequence[str] | None
                   ) -> tuple[tuple[str, str], ...] | None:
    """``channels=`` as ``((alias, source), ...)``; a list keeps each name (less ``@GROUP``)."""
    if channels is None:
        return None
    if isinstance(channels, str):
        raise TypeError(f"channels must be a list of names or a mapping alias -> name, got "
                        f"the string {channels!r} (use [{channels!r}])")
    pairs: list[tuple[str, str]] = []
    if isinstance(channels, Mapping):
        items = list(channels.items())
    else:
        items = [(_plain(s), s) for s in channels]
    for alias, source in items:
        if not isinstance(alias, str) or not isinstance(source, str) or not source.strip():
            raise TypeError(f"channels: expected alias -> source name strings, got "
                            f"'{alias}': '{source}'")
        pairs.append((alias, source.strip()))
    aliases = [a for a, _ in pairs]
    dup = sorted(a for a, k in Counter(aliases).items() if k > 1)
    if dup:
        raise ValueError(f"channels: alias(es) {dup} given twice")
    if not pairs:
        raise ValueError("channels: expected at least one channel name")
    check_channel_count(len(pairs), "channels")
    return tuple(pairs)


def _plain(source: object) -> str:
    if not isinstance(source, str):
        raise TypeError(f"channels: expected channel names (strings), got '{source}'")
    name, sep, _group = source.strip().rpartition("@")
    return name if sep and name else source.strip()


def split_group(source: str) -> tuple[str, str | None]:
    """``NAME@GROUP`` -> ``(NAME, GROUP)``; a name without ``@`` -> ``(NAME, None)``."""
    name, sep, group = source.rpartition("@")
    if sep and name and group:
        return name, group
    return source, None


def check_alias(alias: str, source: str, path: Any, reader: str) -> None:
    """Refuse an alias the record cannot hold, naming the channel, the file and the fix."""
    problem = None
    if not alias or alias != alias.strip() or "," in alias:
        problem = "is not a valid channel name (non-empty, no commas or surrounding spaces)"
    elif alias == "t" or alias.endswith("_t"):
        problem = ("is reserved (the name 't' and the suffix '_t' hold sample times in "
                   "files)")
    if problem is not None:
        stem = alias.strip().removesuffix("_t").replace(",", "_") or "x"
        raise RecordReadError(path, reader, f"channel '{source}': the name '{alias}' "
                              f"{problem}; give it an alias, e.g. "
                              f"channels={{{stem.lower()!r}: '{source}'}}")


@dataclass(frozen=True)
class ImportOptions:
    """What a reader reads and how it builds the grid (see :func:`read_record`)."""

    channels: tuple[tuple[str, str], ...] | None = None
    fast: str | None = None
    dt: float | None = None
    snap: float = 0.25
    time_column: str | None = None
    text: TextPolicy = "skip"
    sep: str | None = None
    decimal: str | None = None
    units_row: bool | None = None

    def __post_init__(self) -> None:
        snap = check_real(self.snap, "snap")  # an integer beyond float's range refused
        if not (math.isfinite(snap) and 0.0 <= snap < 0.5):
            raise ValueError(f"snap must be a fraction of dt in [0, 0.5), got {self.snap!r}")
        object.__setattr__(self, "snap", snap)
        if self.text not in ("skip", "error"):
            raise ValueError(f"text must be 'skip' or 'error', got {self.text!r}")
        if self.sep not in (None, ",", ";", "\t"):
            raise ValueError(f"sep must be ',', ';' or a tab, got {self.sep!r}")
        if self.decimal not in (None, ".", ","):
            raise ValueError(f"decimal must be '.' or ',', got {self.decimal!r}")
        if self.sep is not None and self.sep == self.decimal:
            raise ValueError(f"sep and decimal cannot both be {self.sep!r}")
        if self.units_row not in (None, True, False):
            raise ValueError(f"units_row must be True, False or None, got {self.units_row!r}")
        if self.fast is not None and not isinstance(self.fast, str):
            raise TypeError(f"fast must be a channel name, got {self.fast!r}")
        if self.fast is not None and self.channels is not None \
                and self.fast not in [a for a, _ in self.channels]:
            raise ValueError(f"fast={self.fast!r} is not one of the channels read "
                             f"{[a for a, _ in self.channels]}")

    @property
    def plain(self) -> bool:
        """True when nothing beyond the defaults of a plain read was asked for."""
        return self.channels is None and self.fast is None

    def to_json(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["channels"] = None if self.channels is None else [list(p) for p in self.channels]
        return d

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> ImportOptions:
        ch = d.get("channels")
        return cls(**{**d, "channels": None if ch is None else tuple(
            (str(a), str(s)) for a, s in ch)})


def select_from_record(rec: Record, opts: ImportOptions, path: Any, reader: str) -> Record:
    """Keep (and rename) the channels ``opts`` asks for from a vvtlab-written record."""
    if opts.channels is None:
        if opts.fast is not None and opts.fast not in rec.fast:
            raise RecordReadError(path, reader, f"fast={opts.fast!r} is not a fast channel "
                                  f"of this vvtlab record (fast: {list(rec.fast)})")
        return rec
    fast, events, units = {}, {}, {}
    for alias, source in opts.channels:
        name = split_group(source)[0] if source not in rec.channels else source
        if name not in rec.channels:
            raise KeyError(f"{path}: unknown column '{name}'; the file has "
                           f"{list(rec.channels)}")
        check_alias(alias, source, path, reader)
        if name in rec.fast:
            fast[alias] = rec.fast[name]
        else:
            events[alias] = rec.events[name]
        if name in rec.units:
            units[alias] = rec.units[name]
    if opts.fast is not None and opts.fast not in fast:
        raise RecordReadError(path, reader, f"fast={opts.fast!r} is not a fast channel of "
                              "this vvtlab record")
    return Record(dt=rec.dt, t0=rec.t0, fast=fast, events=events, units=units,
                  metadata=dict(rec.metadata))
