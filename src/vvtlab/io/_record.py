"""Multi-rate data records: fast-grid channels plus event-sampled channels."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from vvtlab._validate import check_number, real_array
from vvtlab.io._summary import Summary

__all__ = ["MAX_RECORD_CHANNELS", "EventChannel", "Record", "check_channel_count"]

#: Most channels (fast plus event) one record holds, and every reader checks this
#: before it parses a file's data.  Bench logs carry a few hundred channels (an INCA
#: or CANape measurement of a full ECU calibration a few thousand); each channel costs
#: a fixed amount of work and memory (a column parse, a series, its checks: measured
#: 0.1 ms and 1.3 KB per channel, a 9 999-column CSV reads in 1 s on a loaded 2-core
#: machine), so 10 000 bounds a record to about a second of per-channel work, and a
#: file with more columns is a table of something else (one row per channel, transposed).
MAX_RECORD_CHANNELS = 10_000


def check_channel_count(count: int, what: str) -> None:
    """Refuse more than :data:`MAX_RECORD_CHANNELS` channels (``what`` says where from).

    Examples
    --------
    >>> check_channel_count(20_004, "the header row")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: the header row: 20004 channels, more than a record holds (at most 10000, ...
    """
    if count > MAX_RECORD_CHANNELS:
        raise ValueError(f"{what}: {count} channels, more than a record holds (at most "
                         f"{MAX_RECORD_CHANNELS}, MAX_RECORD_CHANNELS); is the table "
                         "transposed (one row per channel)?")


def _as_vector(values: object, what: str) -> NDArray[np.float64]:
    try:
        arr = np.array(real_array(values, what), dtype=np.float64)  # complex refused
    except TypeError as exc:
        raise TypeError(f"{what}: expected a 1-D array of numbers") from exc
    if arr.ndim != 1:
        raise ValueError(f"{what}: expected a 1-D array, got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{what}: NaN or Inf at sample {k} (value {arr[k]})")
    arr.setflags(write=False)
    return arr


def _columns(table: object) -> Mapping[Any, Any] | None:
    """A mapping as it is; a pandas DataFrame as ``{column: values}``; else None."""
    if isinstance(table, Mapping):
        return table
    columns = getattr(table, "columns", None)
    if columns is not None and hasattr(table, "to_numpy") and hasattr(table, "__getitem__"):
        return {c: np.asarray(table[c]) for c in columns}
    return None


def _check_name(name: object, what: str) -> str:
    if not isinstance(name, str) or not name or name != name.strip() or "," in name:
        raise ValueError(f"{what}: channel names must be non-empty strings without commas "
                         f"or surrounding spaces, got {name!r}")
    if name == "t" or name.endswith("_t"):
        raise ValueError(f"{what}: channel name {name!r} is reserved (the suffix '_t' and the "
                         "name 't' hold sample times in files)")
    return name


def _check_grid(t0: float, dt: float, n: int) -> None:
    """The fast grid ``t0 + k dt`` must be finite and strictly increasing in float64.

    Consecutive times differ by at least ``dt - spacing`` after rounding, where
    ``spacing`` is the float spacing at the largest time: ``dt >= 2 spacing`` keeps
    every step positive (``t0 = 1e308`` with ``dt = 0.005`` gives equal times).
    """
    if n == 0:
        return
    end = t0 + (n - 1) * dt
    if not math.isfinite(end):
        raise ValueError(f"Record: the fast grid t0 + k dt (t0 = {t0:g} s, dt = {dt:g} s, "
                         f"{n} samples) leaves float's range")
    spacing = float(np.spacing(max(abs(t0), abs(end))))
    if n > 1 and dt < 2.0 * spacing:
        raise ValueError(f"Record: the fast grid t0 + k dt is not increasing in float64: at "
                         f"t = {max(abs(t0), abs(end)):g} s floats are {spacing:.3g} s apart, "
                         f"more than half of dt = {dt:g} s (t0 is out of range; give times "
                         "relative to the start of the run)")


@dataclass(frozen=True)
class EventChannel:
    """A channel sampled at its own, possibly irregular, times.

    Parameters
    ----------
    times : array_like, shape (K,)
        Sample times, s, strictly increasing.
    values : array_like, shape (K,)
        Sample values (e.g. cam phase in °CA at crank events).
    """

    times: NDArray[np.float64]
    values: NDArray[np.float64]

    def __post_init__(self) -> None:
        t = _as_vector(self.times, "EventChannel.times")
        v = _as_vector(self.values, "EventChannel.values")
        if t.size != v.size:
            raise ValueError(f"EventChannel: times has {t.size} samples but values has "
                             f"{v.size}; they must have the same length")
        if t.size > 1 and np.any(np.diff(t) <= 0):
            k = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise ValueError(f"EventChannel.times must be strictly increasing; sample {k + 1} "
                             f"({t[k + 1]}) is not after sample {k} ({t[k]})")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "values", v)

    def __len__(self) -> int:
        return int(self.times.size)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, EventChannel):
            return NotImplemented
        return bool(np.array_equal(self.times, other.times)
                    and np.array_equal(self.values, other.values))

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True)
class Record:
    """A multi-rate experiment record.

    Parameters
    ----------
    dt : float
        Fast-grid period, s (the 5 ms controller tick).
    fast : mapping of str to array_like, each shape (N,), or pandas.DataFrame
        Channels on the uniform grid ``t0 + k * dt``: reference ``r``,
        command ``u``, engine speed ``rpm``, ...  All the same length.  A
        DataFrame's columns are the channels (its index is not read: give ``dt``
        and ``t0``, or use :meth:`from_pandas`, which reads the time index).
    events : mapping of str to EventChannel, optional
        Channels with their own sample times (cam phase at crank events).
    t0 : float, optional
        Time of the first fast sample, s.
    units : mapping of str to str, optional
        Unit of each channel (``"degCA"``, ``"V"``, ``"rpm"``...).
    metadata : mapping of str to str, optional
        Free-form provenance (operating point, controller, PRBS order...).

    Raises
    ------
    ValueError
        On NaN/Inf, length mismatch between fast channels, non-increasing
        event times, a non-positive ``dt``, reserved or duplicate names, or
        units for an unknown channel.

    Examples
    --------
    >>> import numpy as np
    >>> from vvtlab.io import EventChannel, Record
    >>> rec = Record(dt=0.005, fast={"r": np.zeros(4)},
    ...              events={"phase": EventChannel([0.0, 0.02], [1.0, 2.0])})
    >>> rec.n_samples, float(rec.time[-1])
    (4, 0.015)
    """

    dt: float
    fast: Mapping[str, NDArray[np.float64]]
    events: Mapping[str, EventChannel] = field(default_factory=dict)
    t0: float = 0.0
    units: Mapping[str, str] = field(default_factory=dict)
    metadata: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        dt = check_number(self.dt, "Record: dt", lo=0.0, lo_open=True,
                          what="a positive sample period in s")
        t0 = check_number(self.t0, "Record: t0", what="a finite time in s")
        fast_in = _columns(self.fast)
        if fast_in is None:
            raise TypeError("Record: fast must be a mapping of channel name to array (or a "
                            "pandas DataFrame)")
        check_channel_count(len(fast_in) + len(self.events), "Record")
        fast: dict[str, NDArray[np.float64]] = {}
        length: int | None = None
        for name, values in fast_in.items():
            _check_name(name, "Record.fast")
            arr = _as_vector(values, f"Record: fast channel {name!r}")
            if length is None:
                length = arr.size
            elif arr.size != length:
                raise ValueError(f"Record: fast channel {name!r} has {arr.size} samples, "
                                 f"expected {length} like the others")
            fast[name] = arr
        events: dict[str, EventChannel] = {}
        for name, ch in dict(self.events).items():
            _check_name(name, "Record.events")
            if name in fast:
                raise ValueError(f"Record: channel {name!r} is both a fast and an event channel")
            if not isinstance(ch, EventChannel):
                if isinstance(ch, tuple) and len(ch) == 2:
                    ch = EventChannel(*ch)
                else:
                    raise TypeError(f"Record: event channel {name!r} must be an EventChannel "
                                    "or a (times, values) pair")
            events[name] = ch
        if not fast and not events:
            raise ValueError("Record: a record needs at least one channel")
        _check_grid(t0, dt, length or 0)
        units = {str(k): str(v) for k, v in dict(self.units).items()}
        unknown = sorted(set(units) - set(fast) - set(events))
        if unknown:
            raise ValueError(f"Record: units given for unknown channel(s) {unknown}")
        metadata = {str(k): str(v) for k, v in dict(self.metadata).items()}
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "t0", t0)
        object.__setattr__(self, "fast", MappingProxyType(fast))
        object.__setattr__(self, "events", MappingProxyType(events))
        object.__setattr__(self, "units", MappingProxyType(units))
        object.__setattr__(self, "metadata", MappingProxyType(metadata))

    @property
    def n_samples(self) -> int:
        """Number of fast-grid samples ``N``."""
        for arr in self.fast.values():
            return int(arr.size)
        return 0

    @property
    def time(self) -> NDArray[np.float64]:
        """Fast-grid times ``t0 + k * dt``, shape (N,), s."""
        return np.asarray(self.t0 + np.arange(self.n_samples) * self.dt, dtype=np.float64)

    @property
    def channels(self) -> tuple[str, ...]:
        """All channel names, fast first."""
        return (*self.fast, *self.events)

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        """Values of a fast or event channel by name."""
        if name in self.fast:
            return self.fast[name]
        if name in self.events:
            return self.events[name].values
        raise KeyError(f"unknown channel {name!r}; the record has {list(self.channels)}")

    def sample_times(self, name: str) -> NDArray[np.float64]:
        """Sample times of a channel (the fast grid for a fast channel), s."""
        if name in self.events:
            return self.events[name].times
        if name in self.fast:
            return self.time
        raise KeyError(f"unknown channel {name!r}; the record has {list(self.channels)}")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Record):
            return NotImplemented
        return (self.dt == other.dt and self.t0 == other.t0
                and list(self.fast) == list(other.fast)
                and all(np.array_equal(self.fast[k], other.fast[k]) for k in self.fast)
                and dict(self.events) == dict(other.events)
                and dict(self.units) == dict(other.units)
                and dict(self.metadata) == dict(other.metadata))

    __hash__ = None  # type: ignore[assignment]

    def summary(self) -> Summary:
        """What a notebook shows: length, grid, channels with units, event rates."""
        def named(name: str) -> str:
            unit = self.units.get(name)
            return f"{name} [{unit}]" if unit else name

        n = self.n_samples
        rows = [("samples", f"{n} at dt = {self.dt * 1e3:.6g} ms, t = {self.t0:.6g} … "
                            f"{self.t0 + max(n - 1, 0) * self.dt:.6g} s")]
        fast = [named(k) for k in self.fast]
        rows.append(("fast", ", ".join(fast[:8]) + (f", … ({len(fast)})" if len(fast) > 8
                                                     else "") or "none"))
        for k, ch in list(self.events.items())[:6]:
            span = float(ch.times[-1] - ch.times[0]) if len(ch) > 1 else 0.0
            rate = f", ≈ {(len(ch) - 1) / span:.4g} Hz" if span > 0 else ""
            rows.append((f"event {named(k)}", f"{len(ch)} samples{rate}"))
        if len(self.events) > 6:
            rows.append(("events", f"… {len(self.events)} in all"))
        with contextlib.suppress(ValueError):  # set by read_record on a bench log
            snapped = float(self.metadata.get("snap_max_s", "nan"))
            if math.isfinite(snapped):
                rows.append(("time stamps", f"snapped to the grid, largest deviation "
                                            f"{snapped * 1e6:.3g} µs"))
        if self.metadata:
            keys = list(self.metadata)
            rows.append(("metadata", ", ".join(keys[:6]) + (" …" if len(keys) > 6 else "")))
        return Summary("Record", tuple(rows))

    def __repr__(self) -> str:
        return self.summary().text()

    def _repr_html_(self) -> str:
        return self.summary().html()

    def detrend(self, kind: Literal["constant", "linear"] = "constant", *,
                channels: tuple[str, ...] | list[str] | None = None) -> Record:
        """The record with each channel's mean (or least-squares line) removed.

        Parameters
        ----------
        kind : {"constant", "linear"}, optional
            ``"constant"``: subtract each channel's mean; ``"linear"``: subtract
            its least-squares straight line in time (an event channel against its
            own sample times, so an irregular rate does not tilt it).
        channels : sequence of str, optional
            The channels to detrend (fast or event); default all.

        Returns
        -------
        Record
            A new record (times, units and metadata unchanged): the deviations from
            the operating point that identification and validation take.

        Raises
        ------
        ValueError
            An unknown ``kind`` or channel name.

        Examples
        --------
        >>> import numpy as np
        >>> from vvtlab.io import EventChannel, Record
        >>> rec = Record(dt=0.5, fast={"u": np.array([1.0, 2.0, 3.0, 4.0])},
        ...              events={"y": EventChannel([0.0, 0.7, 1.9], [5.0, 5.7, 6.9])})
        >>> rec.detrend()["u"].tolist()
        [-1.5, -0.5, 0.5, 1.5]
        >>> np.abs(rec.detrend("linear")["y"]).max() < 1e-12
        np.True_
        """
        from vvtlab._validate import check_choice

        check_choice(kind, "Record.detrend: kind", ("constant", "linear"))
        chosen = self.channels if channels is None else tuple(channels)
        unknown = [c for c in chosen if c not in self.fast and c not in self.events]
        if unknown:
            raise ValueError(f"Record.detrend: channels {unknown} are not in the record; it "
                             f"has {list(self.channels)}")

        def removed(t: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
            if kind == "constant" or v.size < 2:
                return np.asarray(v - v.mean(), dtype=np.float64)
            tc = t - t.mean()
            slope = float(tc @ (v - v.mean())) / float(tc @ tc)
            return np.asarray(v - v.mean() - slope * tc, dtype=np.float64)

        t = self.time
        fast = {k: (removed(t, v) if k in chosen else v) for k, v in self.fast.items()}
        events = {k: (EventChannel(ch.times, removed(ch.times, ch.values)) if k in chosen
                      else ch) for k, ch in self.events.items()}
        return Record(dt=self.dt, fast=fast, events=events, t0=self.t0, units=self.units,
                      metadata=self.metadata)

    def to_pandas(self) -> Any:
        """The record as a pandas ``DataFrame`` (fast channels), events in ``attrs``.

        Returns
        -------
        pandas.DataFrame
            One column per fast channel, indexed by the fast-grid time ``t`` (s).
            ``attrs`` holds what the grid cannot, all of it JSON-safe (so that
            ``to_parquet`` stores it and ``pandas.read_parquet`` gives it back):
            ``"dt"``, ``"t0"`` (floats), ``"units"``, ``"metadata"`` (dicts of
            str) and ``"events"``, a dict of event channel name to
            ``{"times": [...], "values": [...]}``, lists of floats (the times in
            s, not on the fast grid).  :meth:`from_pandas` reads it back
            exactly, also after a trip through Parquet (floats are stored by
            their shortest round-trip ``repr``).

        Examples
        --------
        >>> import numpy as np
        >>> from vvtlab.io import EventChannel, Record
        >>> rec = Record(dt=0.005, fast={"r": np.arange(4.0)},
        ...              events={"phase": EventChannel([0.001, 0.011], [1.0, 2.0])})
        >>> df = rec.to_pandas()
        >>> list(df.columns), df.attrs["events"]["phase"]
        (['r'], {'times': [0.001, 0.011], 'values': [1.0, 2.0]})
        >>> Record.from_pandas(df) == rec
        True
        """
        import pandas as pd

        index = pd.Index(self.time, name="t")
        frame = pd.DataFrame({k: np.array(v) for k, v in self.fast.items()}, index=index)
        frame.attrs = {
            "dt": float(self.dt), "t0": float(self.t0),
            "units": {str(k): str(v) for k, v in self.units.items()},
            "metadata": {str(k): str(v) for k, v in self.metadata.items()},
            "events": {k: {"times": np.asarray(ch.times, dtype=float).tolist(),
                           "values": np.asarray(ch.values, dtype=float).tolist()}
                       for k, ch in self.events.items()},
        }
        return frame

    @classmethod
    def from_arrays(cls, u: Any, y: Any, *, dt: float, output_times: Any = None,
                    t0: float = 0.0) -> Record:
        """A record of an input ``u`` and an output ``y`` (fast, or sampled at its own
        times): the data of :func:`vvtlab.identify` for an event-sampled output.

        Parameters
        ----------
        u : array_like, shape (N,) or (N, m)
            Input on the fast grid ``t0 + k dt``: fast channel ``u`` (``u1 ... um``
            for several columns).
        y : array_like, shape (N,) / (N, p), or (K,) / (K, p) with ``output_times``
            Output: channel ``y`` (``y1 ... yp``), a fast channel, or an event channel
            sampled at ``output_times`` (s, strictly increasing; every column at the
            same times).
        dt, t0 : float
            Fast period and the time of the first fast sample, s.

        Examples
        --------
        >>> import numpy as np
        >>> from vvtlab.io import Record
        >>> rec = Record.from_arrays(np.zeros(6), [1.0, 2.0], dt=0.005,
        ...                          output_times=[0.002, 0.017])
        >>> rec.channels, rec.sample_times("y").tolist()
        (('u', 'y'), [0.002, 0.017])
        """
        def columns(x: Any, name: str) -> dict[str, NDArray[np.float64]]:
            a = real_array(x, f"Record.from_arrays: {name}")
            if a.ndim == 1 or (a.ndim == 2 and a.shape[1] == 1):
                return {name: a.reshape(-1)}
            if a.ndim != 2:
                raise ValueError(f"Record.from_arrays: {name} must have shape (N,) or "
                                 f"(N, channels), got {a.shape}")
            return {f"{name}{i + 1}": a[:, i] for i in range(a.shape[1])}

        fast = columns(u, "u")
        out = columns(y, "y")
        if output_times is None:
            return cls(dt=dt, fast={**fast, **out}, t0=t0)
        times = real_array(output_times, "Record.from_arrays: output_times").reshape(-1)
        return cls(dt=dt, fast=fast, t0=t0,
                   events={k: EventChannel(times, v) for k, v in out.items()})

    @classmethod
    def from_pandas(cls, frame: Any, events: Mapping[str, Any] | None = None, *,
                    dt: float | None = None, t0: float | None = None,
                    units: Mapping[str, str] | None = None,
                    metadata: Mapping[str, str] | None = None) -> Record:
        """A record from a pandas ``DataFrame`` of fast channels (and event series).

        Parameters
        ----------
        frame : pandas.DataFrame
            Fast channels as columns, one row per tick; the index is the time in s
            (a ``RangeIndex`` counts ticks and needs ``dt``).
        events : mapping of str to pandas.Series, dict or EventChannel, optional
            Event channels: a ``Series`` of values indexed by their sample
            times (s), a ``{"times": [...], "values": [...]}`` dict (what
            :meth:`to_pandas` writes) or an :class:`EventChannel`.  Default:
            ``frame.attrs["events"]``.
        dt, t0 : float, optional
            Fast period and first time, s.  Default: ``frame.attrs``, else from
            the index (which must then be uniform to 1e-9 relative).
        units, metadata : mapping, optional
            Default: ``frame.attrs``.

        Raises
        ------
        ValueError
            A non-uniform time index without ``dt``, or anything :class:`Record` refuses.
        """
        if _columns(frame) is None or not hasattr(frame, "index"):
            raise TypeError(f"from_pandas: frame must be a pandas DataFrame, got "
                            f"{type(frame).__name__}")
        attrs = dict(getattr(frame, "attrs", {}) or {})
        dt = attrs.get("dt") if dt is None else dt
        t0 = attrs.get("t0") if t0 is None else t0
        index = np.asarray(frame.index, dtype=float)
        if dt is None:
            steps = np.diff(index)
            if index.size < 2 or not np.allclose(steps, steps[0], rtol=1e-9, atol=0.0) \
                    or steps[0] <= 0:
                raise ValueError("from_pandas: the index is not a uniform time grid in s; "
                                 "give dt (and t0)")
            dt = float(steps[0])
        if t0 is None:
            t0 = float(index[0]) if index.size and type(frame.index).__name__ != "RangeIndex" \
                else 0.0
        ev_in = attrs.get("events", {}) if events is None else events
        ev = {str(k): _event_from_pandas(k, s) for k, s in dict(ev_in).items()}
        return cls(dt=float(dt), fast=frame, events=ev, t0=float(t0),
                   units=attrs.get("units", {}) if units is None else units,
                   metadata=attrs.get("metadata", {}) if metadata is None else metadata)


def _event_from_pandas(name: object, item: Any) -> EventChannel:
    """An event channel from :meth:`Record.from_pandas`'s ``events``: a ``{"times",
    "values"}`` dict (:meth:`Record.to_pandas`), an :class:`EventChannel` or a Series."""
    if isinstance(item, EventChannel):
        return item
    if isinstance(item, Mapping):
        if set(item) != {"times", "values"}:
            raise ValueError(f"from_pandas: events[{name!r}] must have the keys 'times' and "
                             f"'values', got {sorted(map(str, item))}")
        return EventChannel(np.asarray(item["times"], dtype=float),
                            np.asarray(item["values"], dtype=float))
    import pandas as pd

    if not isinstance(item, pd.Series):
        raise TypeError(f"from_pandas: events[{name!r}] must be a pandas Series, a "
                        f"{{'times', 'values'}} dict or an EventChannel, got "
                        f"{type(item).__name__}")
    return EventChannel(np.asarray(item.index, dtype=float), np.asarray(item, dtype=float))
