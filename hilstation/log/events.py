"""A capture's events placed on its sample timeline, for the figures and the capture browser.

The timeline is the sample clock: sample k of the run (lost samples counted) is at k * Ts. It never steps back
at a device restart and never stretches at an outage, unlike the device and host clocks, so an hour is an hour
whatever happened on the link.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.log.reader import Capture

F64 = npt.NDArray[np.float64]

# what the browser marks and how it names each kind
MARKED = {
    "gap": "gap",
    "outage_start": "outage",
    "outage_end": "back",
    "device_restart": "restart",
    "stream_restarted": "stream restarted",
    "param_change": "parameters",
    "wrong_board": "wrong board",
    "gave_up": "gave up",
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
        kind = str(e.get("kind", ""))
        if kind not in MARKED or "host_time_ns" not in e:
            continue
        i = min(int(np.searchsorted(host, int(e["host_time_ns"]))), host.size - 1)
        label = MARKED[kind]
        if kind == "gap":
            label = f"gap of {e.get('lost', '?')}"
        elif kind == "outage_end" and "outage_s" in e:
            label = f"back after {float(e['outage_s']):.2f} s"
        elif kind == "param_change":
            label = f"parameters (generation {e.get('generation', '?')})"
        marks.append(EventMark(float(clock[i]), kind, label))
    return marks
