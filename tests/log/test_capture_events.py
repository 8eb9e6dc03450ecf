"""A capture's events (log/capture_events.py): one write and one read per kind, what the recorder always
wrote, and an event this version cannot read as its kind kept rather than dropped."""

from __future__ import annotations

import json

from hilstation.log.capture_events import (
    CaptureStart,
    CaptureStop,
    DeviceFault,
    DeviceRestart,
    EventKind,
    Gap,
    GaveUp,
    OutageEnd,
    OutageStart,
    ParamChange,
    StreamRestarted,
    ThermalRange,
    UnknownEvent,
    WrongBoard,
    event_fields,
    event_json,
    parse_event,
)

EVERY_KIND = [
    CaptureStart(1, "sim://"),
    CaptureStop(2, "complete"),
    Gap(3, 100, 7),
    Gap(4, 200, 3, at_end=True),
    DeviceRestart(5, 0),
    ParamChange(6, 10, 2),
    StreamRestarted(7, "the board stopped streaming"),
    OutageStart(8, "unplugged", None),
    OutageEnd(9, "/dev/ttyACM0", 2.5),
    WrongBoard(10, "/dev/ttyACM0", "ab"),
    GaveUp(11, 60.0),
    DeviceFault(12, "sample_seq", "it jumped"),
    ThermalRange(13, 219003, True, 45.08),
]


def test_every_kind_is_written_and_read_back() -> None:
    assert {e.kind for e in EVERY_KIND} == set(EventKind)
    for event in EVERY_KIND:
        stored = json.loads(json.dumps({**event_json(event), "host_time_ns": event.host_time_ns}))
        assert parse_event(stored, host_time_ns=0) == event


def test_the_json_is_what_the_recorder_wrote_before_the_events_were_typed() -> None:
    assert event_json(Gap(3, 100, 7)) == {"kind": "gap", "before_seq": 100, "lost": 7}
    assert event_json(Gap(3, 100, 7, at_end=True)) == {"kind": "gap", "before_seq": 100, "lost": 7, "at_end": True}
    assert event_json(OutageStart(8, "why", None)) == {"kind": "outage_start", "reason": "why", "last_seq": None}
    assert set(event_fields()) == {k.value for k in EventKind}


def test_an_event_this_version_cannot_read_as_its_kind_is_kept() -> None:
    newer = parse_event({"kind": "thermal_alarm", "degc": 90, "host_time_ns": 5}, host_time_ns=0)
    assert newer == UnknownEvent("thermal_alarm", 5, {"degc": 90}) and not newer.damaged
    damaged = parse_event({"kind": "gap", "lost": "many"}, host_time_ns=7)  # an older file: no host_time_ns
    assert isinstance(damaged, UnknownEvent) and damaged.damaged and damaged.host_time_ns == 7
