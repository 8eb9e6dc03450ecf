"""A capture's events placed on its sample timeline, for the figures and the capture browser.

The timeline is the sample clock: sample k of the run (lost samples counted) is at k * Ts. It never steps back
at a device restart and never stretches at an outage, unlike the device and host clocks, so an hour is an hour
whatever happened on the link.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.log.capture_events import EventKind, Gap, KnownEvent, OutageEnd, ParamChange, UnknownEvent
from hilstation.log.reader import Capture

F64 = npt.NDArray[np.float64]

# what the browser marks and how it names each kind
MARKED = {
    EventKind.GAP: "gap",
    EventKind.OUTAGE_START: "outage",
    EventKind.OUTAGE_END: "back",
    EventKind.DEVICE_RESTART: "restart",
    EventKind.STREAM_RESTARTED: "stream restarted",
    EventKind.PARAM_CHANGE: "parameters",
    EventKind.WRONG_BOARD: "wrong board",
    EventKind.GAVE_UP: "gave up",
}


@dataclass(frozen=True)
class EventMark:
    """An event at time_s on the sample clock (s from the first sample), with a short label."""

    time_s: float
    kind: str
    label: str


def sample_clock_s(c: Capture) -> F64:
    """(N,) the time of each received sample on the sample clock, s: (its index + the samples lost before it) * Ts."""
    n = c.samples.size
    steps = np.arange(n, dtype=np.float64)
    steps += np.cumsum(c.lost_before, dtype=np.float64)
    return np.asarray(steps * c.sample_period_s, dtype=np.float64)


def event_marks(c: Capture, clock_s: F64 | None = None) -> list[EventMark]:
    """The events worth marking (MARKED), each at the received sample nearest its host time."""
    if c.samples.size == 0:
        return []
    clock = sample_clock_s(c) if clock_s is None else clock_s
    host = c.host_time_ns
    marks = []
    for e in c.events:
        if isinstance(e, UnknownEvent) or e.kind not in MARKED:
            continue
        i = min(int(np.searchsorted(host, e.host_time_ns)), host.size - 1)
        marks.append(EventMark(float(clock[i]), str(e.kind), _label(e)))
    return marks


def _label(e: KnownEvent) -> str:
    if isinstance(e, Gap):
        return f"gap of {e.lost}"
    if isinstance(e, OutageEnd):
        return f"back after {float(e.outage_s):.2f} s"
    if isinstance(e, ParamChange):
        return f"parameters (generation {e.generation})"
    return MARKED[e.kind]
