"""The mbed interface chip's USB drive, as the emulator sees it: a folder where a copied .bin is, once its
size has stopped changing, programmed into the target's flash and the target reset (the way the mbed's
interface firmware takes a drag-and-drop). `hilstation flash --drive` is tested against it."""

from __future__ import annotations

import time
from pathlib import Path

SETTLE_S = 0.3  # a copy is taken once its size and time have not changed for this long
POLL_S = 0.2


class InterfaceDrive:
    """A folder watched for a new or changed .bin; `poll()` gives its bytes once, when it has settled."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self._seen = self._newest()
        self._pending: tuple[Path, float, int] | None = None
        self._since = 0.0
        self._next_poll = 0.0

    def _newest(self) -> tuple[Path, float, int] | None:
        try:
            files = [(p, p.stat()) for p in self.folder.glob("*.bin") if p.is_file()]
        except OSError:
            return None
        if not files:
            return None
        path, st = max(files, key=lambda f: f[1].st_mtime_ns)
        return path, st.st_mtime, st.st_size

    def initial(self) -> bytes | None:
        """The newest .bin on the drive at start, if any (what the board was last programmed with)."""
        return self._seen[0].read_bytes() if self._seen else None

    def poll(self) -> bytes | None:
        now = time.monotonic()
        if now < self._next_poll:
            return None
        self._next_poll = now + POLL_S
        current = self._newest()
        if current is None or current == self._seen:
            self._pending = None
            return None
        if current != self._pending:
            self._pending, self._since = current, now  # still being written, perhaps
            return None
        if now - self._since < SETTLE_S:
            return None
        self._seen, self._pending = current, None
        try:
            return current[0].read_bytes()
        except OSError:
            return None
