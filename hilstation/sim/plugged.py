"""The simulated boards plugged into this process, by name.

A board outlives the port that talks to it (closing a port does not power a board off), so reopening
the same sim:// URL after a disconnect reaches the same board, as reopening /dev/ttyACM0 reaches the same
mbed. A board is known by its name= option, or by its whole URL when it has no name.
"""

from __future__ import annotations

import threading

from hilstation.sim.device import SimDevice
from hilstation.sim.options import SimOptions

_lock = threading.Lock()
_boards: dict[str, SimDevice] = {}


def board(options: SimOptions, url: str) -> SimDevice:
    """The board plugged in under this name (or URL), created on first use."""
    key = options.name or url
    with _lock:
        existing = _boards.get(key)
        if existing is None or existing.options != options:
            existing = _boards[key] = SimDevice(options)
        return existing
