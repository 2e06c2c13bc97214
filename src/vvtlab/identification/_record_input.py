"""``identify_record``: removed; :func:`identify` takes a record or a response itself."""

from __future__ import annotations

from typing import Any, NoReturn

__all__ = ["identify_record"]


def identify_record(data: Any = None, **options: Any) -> NoReturn:
    """Removed (deprecated in the previous release): :func:`identify` takes the record.

    ``identify_record(data, input=..., output=..., **options)`` is
    ``identify(data, input=..., output=..., ...)``, and its ``command`` / ``name``
    labels are :func:`label_identification`'s.  Always a ``TypeError`` naming that.

    Examples
    --------
    >>> from vvtlab.identification import identify_record
    >>> identify_record(None)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TypeError: identify_record was removed; use identify(data, input=..., output=...) ...
    """
    raise TypeError("identify_record was removed; use identify(data, input=..., output=...) "
                    "and label_identification(res, command=..., name=...)")
