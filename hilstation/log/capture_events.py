"""A capture's events (the /capture/event channel, docs/log-format.md): a frozen dataclass per kind, each with
one write (`event_json`: the JSON object the recorder stores) and one read (`parse_event`), and the JSON
schema of the channel made from the same definitions (log/schemas.py).

Every event carries host_time_ns, when the host met it (ns since the Unix epoch); the writer stores it beside
the kind's own fields. A kind this version does not know (a newer minor version's), or one whose fields are
not what its kind says (a damaged file), is read as an UnknownEvent holding what the message held: kept,
never dropped, and never taken for its kind.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, ClassVar

# the JSON schema of each field type an event uses (its annotation, as written below)
_JSON_TYPES: dict[str, dict[str, Any]] = {
    "int": {"type": "integer"},
    "float": {"type": "number"},
    "str": {"type": "string"},
    "bool": {"type": "boolean"},
    "int | None": {"type": ["integer", "null"]},
}
_OMIT_DEFAULT = {"omit_default": True}  # written only when not its default (as the recorder always wrote it)


class EventKind(StrEnum):
    CAPTURE_START = "capture_start"
    CAPTURE_STOP = "capture_stop"
    GAP = "gap"
    DEVICE_RESTART = "device_restart"
    PARAM_CHANGE = "param_change"
    STREAM_RESTARTED = "stream_restarted"
    OUTAGE_START = "outage_start"
    OUTAGE_END = "outage_end"
    WRONG_BOARD = "wrong_board"
    GAVE_UP = "gave_up"
    DEVICE_FAULT = "device_fault"
    THERMAL_RANGE = "thermal_range"


@dataclass(frozen=True, slots=True)
class CaptureStart:
    """The recording began on port."""

    kind: ClassVar[EventKind] = EventKind.CAPTURE_START
    host_time_ns: int
    port: str


@dataclass(frozen=True, slots=True)
class CaptureStop:
    """The recording ended (reason: the CaptureEnd, as the summary says it)."""

    kind: ClassVar[EventKind] = EventKind.CAPTURE_STOP
    host_time_ns: int
    reason: str


@dataclass(frozen=True, slots=True)
class Gap:
    """lost samples never came before the sample numbered before_seq; at_end: the run's last samples, counted
    at the first sample past its end (they never came)."""

    kind: ClassVar[EventKind] = EventKind.GAP
    host_time_ns: int
    before_seq: int
    lost: int
    at_end: bool = field(default=False, metadata=_OMIT_DEFAULT)


@dataclass(frozen=True, slots=True)
class DeviceRestart:
    """The board restarted: its sequence began again at seq."""

    kind: ClassVar[EventKind] = EventKind.DEVICE_RESTART
    host_time_ns: int
    seq: int


@dataclass(frozen=True, slots=True)
class ParamChange:
    """The board's parameters changed to generation, from the sample numbered seq on."""

    kind: ClassVar[EventKind] = EventKind.PARAM_CHANGE
    host_time_ns: int
    seq: int
    generation: int


@dataclass(frozen=True, slots=True)
class StreamRestarted:
    """The stream stopped with the link up and was started again (reason: what the board said)."""

    kind: ClassVar[EventKind] = EventKind.STREAM_RESTARTED
    host_time_ns: int
    reason: str


@dataclass(frozen=True, slots=True)
class OutageStart:
    """The link was lost (reason), after the sample numbered last_seq (None: before any sample)."""

    kind: ClassVar[EventKind] = EventKind.OUTAGE_START
    host_time_ns: int
    reason: str
    last_seq: int | None


@dataclass(frozen=True, slots=True)
class OutageEnd:
    """The board was back on port after outage_s of the host's wall time."""

    kind: ClassVar[EventKind] = EventKind.OUTAGE_END
    host_time_ns: int
    port: str
    outage_s: float


@dataclass(frozen=True, slots=True)
class WrongBoard:
    """Another board (uid, hex) answered on port during an outage."""

    kind: ClassVar[EventKind] = EventKind.WRONG_BOARD
    host_time_ns: int
    port: str
    uid: str


@dataclass(frozen=True, slots=True)
class GaveUp:
    """The board did not come back within after_s (the reconnect timeout, s)."""

    kind: ClassVar[EventKind] = EventKind.GAVE_UP
    host_time_ns: int
    after_s: float


@dataclass(frozen=True, slots=True)
class DeviceFault:
    """The board claimed or streamed what it cannot mean (protocol/plausible.py): field, and the one line."""

    kind: ClassVar[EventKind] = EventKind.DEVICE_FAULT
    host_time_ns: int
    field: str
    message: str


@dataclass(frozen=True, slots=True)
class ThermalRange:
    """The board's die temperature left (outside) or came back into (not outside) its thermal calibration's
    range at sample_seq: the samples between carry THERMAL_CLIPPED and were compensated as at the nearer end."""

    kind: ClassVar[EventKind] = EventKind.THERMAL_RANGE
    host_time_ns: int
    sample_seq: int
    outside: bool
    temp_c: float  # the die temperature of that sample


@dataclass(frozen=True, slots=True)
class UnknownEvent:
    """An event this version cannot read as a kind it knows: kind as the message gives it ("" if none) and
    its other fields as read."""

    kind: str
    host_time_ns: int
    fields: Mapping[str, Any]

    @property
    def damaged(self) -> bool:
        """A kind this version knows whose fields are not what the kind says (a damaged or edited file)."""
        return self.kind in _KINDS


KnownEvent = (
    CaptureStart
    | CaptureStop
    | Gap
    | DeviceRestart
    | ParamChange
    | StreamRestarted
    | OutageStart
    | OutageEnd
    | WrongBoard
    | GaveUp
    | DeviceFault
    | ThermalRange
)
CaptureEvent = KnownEvent | UnknownEvent

_KINDS: dict[str, type[KnownEvent]] = {
    cls.kind.value: cls
    for cls in (
        CaptureStart,
        CaptureStop,
        Gap,
        DeviceRestart,
        ParamChange,
        StreamRestarted,
        OutageStart,
        OutageEnd,
        WrongBoard,
        GaveUp,
        DeviceFault,
        ThermalRange,
    )
}


def _own_fields(cls: type[KnownEvent]) -> list[dataclasses.Field[Any]]:
    return [f for f in dataclasses.fields(cls) if f.name != "host_time_ns"]


def event_fields() -> dict[str, dict[str, dict[str, Any]]]:
    """Each kind's own fields and their JSON schema, kind by kind (the channel's schema, log/schemas.py)."""
    return {kind: {f.name: _JSON_TYPES[str(f.type)] for f in _own_fields(cls)} for kind, cls in _KINDS.items()}


def event_json(event: KnownEvent) -> dict[str, Any]:
    """The JSON object stored for event: its kind and its own fields (the writer adds host_time_ns)."""
    out: dict[str, Any] = {"kind": event.kind.value}
    for f in _own_fields(type(event)):
        value = getattr(event, f.name)
        if not (f.metadata.get("omit_default") and value == f.default):
            out[f.name] = value
    return out


def _fits(value: object, json_type: str | list[str]) -> bool:
    types = [json_type] if isinstance(json_type, str) else json_type
    for t in types:
        if t == "null" and value is None:
            return True
        if isinstance(value, bool):
            if t == "boolean":
                return True
            continue
        if (t == "integer" and isinstance(value, int)) or (t == "number" and isinstance(value, int | float)):
            return True
        if t == "string" and isinstance(value, str):
            return True
    return False


def parse_event(obj: Mapping[str, Any], *, host_time_ns: int) -> CaptureEvent:
    """The event a stored JSON object holds. host_time_ns: the message's log time, for a file written before
    every JSON message carried its own."""
    stamp = obj.get("host_time_ns")
    when = stamp if isinstance(stamp, int) and not isinstance(stamp, bool) else host_time_ns
    kind = obj.get("kind")
    cls = _KINDS.get(kind) if isinstance(kind, str) else None
    rest = {k: v for k, v in obj.items() if k not in ("kind", "host_time_ns")}
    unknown = UnknownEvent(kind if isinstance(kind, str) else "", when, rest)
    if cls is None:
        return unknown
    values: dict[str, Any] = {}
    for f in _own_fields(cls):
        if f.name not in obj:
            if f.default is dataclasses.MISSING:
                return unknown
            continue
        if not _fits(obj[f.name], _JSON_TYPES[str(f.type)]["type"]):
            return unknown
        values[f.name] = obj[f.name]
    return cls(host_time_ns=when, **values)


def parse_events(objs: Iterable[Mapping[str, Any]]) -> list[CaptureEvent]:
    """The events of stored JSON objects that carry their host_time_ns (the reader sets it on older ones)."""
    return [parse_event(o, host_time_ns=0) for o in objs]
