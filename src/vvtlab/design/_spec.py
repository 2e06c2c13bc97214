"""Controllers and number lists written as text: one parser for the CLI and the app."""

from __future__ import annotations

import control

from vvtlab._validate import check_number, one_line

__all__ = ["parse_controller", "parse_numbers"]

#: Gain names of each controller kind, in the order the positional form takes them.
_GAINS: dict[str, tuple[str, ...]] = {"P": ("kp",), "PI": ("kp", "ki")}
_FORMS = "P:KP, PI:KP,KI or PI:kp=KP,ki=KI (e.g. P:0.5, PI:0.2,0.1)"


def parse_numbers(text: object, name: str) -> list[float]:
    """The finite numbers of ``"1"`` or ``"1,20"`` (``;`` also separates; blanks skipped).

    Parameters
    ----------
    text : str or number
        One number or a comma-separated list (a number is taken as its text).
    name : str
        The argument's name for the error message (``"--ybar"``, ``"R"``).

    Returns
    -------
    list of float
        At least one value, every one finite.

    Raises
    ------
    ValueError
        Naming ``name`` when a part is not a number, is not finite, or nothing is given.

    Examples
    --------
    >>> parse_numbers("1, 20", "R")
    [1.0, 20.0]
    >>> parse_numbers("1,x", "R")
    Traceback (most recent call last):
    ...
    ValueError: R must be a number or a comma-separated list of numbers, got '1,x'
    """
    parts = [p.strip() for p in str(text).replace(";", ",").split(",")]
    parts = [p for p in parts if p]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if not values:
        raise ValueError(f"{name} must be a number or a comma-separated list of numbers, "
                         f"got {one_line(repr(text), 80)}")
    return [check_number(v, name) for v in values]


def parse_controller(spec: str, *, name: str = "controller") -> float | control.TransferFunction:
    """The loop controller ``e -> u`` of a text spec, as :func:`vvtlab.identify` takes it.

    ``P:KP`` is the static gain ``KP`` (a float); ``PI:KP,KI`` is the
    continuous ``KP + KI/s`` (a ``control.TransferFunction``; ``identify``
    discretizes it, Tustin by default).  The gains may also be named,
    ``PI:kp=0.2,ki=0.1``.  The kind is case-insensitive.  ``vvtlab identify
    --controller`` and the workbench both read their spec with this function
    (the CLI also takes a model file, which it loads itself).

    Parameters
    ----------
    spec : str
        The spec text.
    name : str
        The argument's name for error messages (``"--controller"`` in the CLI).

    Returns
    -------
    float or control.TransferFunction

    Raises
    ------
    ValueError
        One line naming ``name``, the accepted forms and what was given.

    Examples
    --------
    >>> parse_controller("P:0.5")
    0.5
    >>> k = parse_controller("pi:kp=0.2,ki=0.1")
    >>> [k.num[0][0].tolist(), k.den[0][0].tolist()]
    [[0.2, 0.1], [1.0, 0.0]]
    >>> parse_controller("PID:1,2,3")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: controller must be P:KP, PI:KP,KI or PI:kp=KP,ki=KI (...), got 'PID:1,2,3'
    """
    if not isinstance(spec, str):
        raise TypeError(f"{name} must be a text spec ({_FORMS}), got {type(spec).__name__}")
    head, _, body = spec.strip().partition(":")
    kind = head.strip().upper()
    gains = _GAINS.get(kind)
    values = _gains(body, gains) if gains is not None and body.strip() else None
    if values is None:
        if gains is not None and body.strip():
            count = ("one gain", "two gains")[len(gains) - 1]
            plain = f"{kind}:{','.join(gains).upper()}"
            named = f"{kind}:{','.join(g + '=' + g.upper() for g in gains)}"
            raise ValueError(f"{name}: {kind} takes {count}, as numbers ({plain} or {named}), "
                             f"got {one_line(repr(spec), 80)}")
        raise ValueError(f"{name} must be {_FORMS}, got {one_line(repr(spec), 80)}")
    values = [check_number(v, f"{name} {g}") for g, v in zip(gains or (), values, strict=True)]
    if len(values) == 1:
        return values[0]
    return control.tf([values[0], values[1]], [1.0, 0.0])


def _gains(body: str, names: tuple[str, ...]) -> list[float] | None:
    """The gains of ``"0.2,0.1"`` or ``"kp=0.2,ki=0.1"`` in the order of ``names``, else None."""
    parts = [p.strip() for p in body.split(",")]
    named = [p.partition("=") for p in parts]
    try:
        if all(sep for _, sep, _ in named):
            given = {k.strip().lower(): float(v) for k, _, v in named}
            if sorted(given) != sorted(names) or len(given) != len(parts):
                return None
            values = [given[n] for n in names]
        elif not any(sep for _, sep, _ in named) and len(parts) == len(names):
            values = [float(p) for p in parts]
        else:
            return None
    except ValueError:
        return None
    return values
