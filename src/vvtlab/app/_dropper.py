"""Panel's file dropper with a server-side upload size limit (used by :mod:`vvtlab.app._ui`)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

__all__ = ["limited_dropper"]


@functools.cache  # one class for all pages (a Param class per page is slow and stays)
def limited_dropper(pn: Any) -> Any:
    """Panel's FileDropper with a server-side size limit on the incoming chunks.

    The browser side (FilePond) already refuses files above ``max_file_size``;
    this also stops a client that skips that check: once the chunks of one
    file exceed ``max_bytes`` they are dropped and ``on_refused(name, size)``
    is called, so memory use stays bounded by the limit.
    """
    base = pn.widgets.FileDropper

    class LimitedFileDropper(base):  # type: ignore[misc, valid-type]
        def __init__(self, *, max_bytes: int, on_refused: Callable[[str, int], None],
                     **params: Any) -> None:
            super().__init__(**params)
            self._max_bytes = int(max_bytes)
            self._on_refused = on_refused
            self._sizes: dict[str, int] = {}
            self._refused: set[str] = set()

        def _process_event(self, event: Any) -> None:
            data = event.data
            if event.event_name != "upload_event":
                return super()._process_event(event)
            name = str(data.get("name", ""))
            if data.get("chunk") == 1:
                self._sizes[name] = 0
                self._refused.discard(name)
            if name in self._refused:
                return None
            self._sizes[name] = self._sizes.get(name, 0) + len(data.get("data") or b"")
            if self._sizes[name] > self._max_bytes:
                self._refused.add(name)
                self._file_buffer.pop(name, None)
                self._on_refused(name, self._sizes.pop(name))
                return None
            if data.get("chunk") == data.get("total_chunks"):
                self._sizes.pop(name, None)
            return super()._process_event(event)

    return LimitedFileDropper
