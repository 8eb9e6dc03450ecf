"""The live link to one board for an interactive UI: handshake, stream on and off, parameters, edits.

A UI keeps one BoardLink open while it shows the board. A workflow that needs the port for itself
(capture, push, verify) runs between `release()` and `reopen()`: two sessions on one port would steal
each other's bytes. The workflows take the link's LiveStream as their `tap`, so the live view keeps
running while they hold the port.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from hilstation.bench.live import LiveStream
from hilstation.bench.ports import remember_port
from hilstation.device import DeviceSession
from hilstation.device.params import read_values
from hilstation.errors import SchemaError, UsageError
from hilstation.protocol import PARAM_SPECS, PARAMS_BY_NAME
from hilstation.protocol.messages import DeviceInfo, ParamType, SensorPart, StreamMask, StreamStart, StreamStop
from hilstation.protocol.paramspec import ParamNumber, ParamSpec, format_bits

LIVE_STREAMS = int(StreamMask.SAMPLE | StreamMask.STATUS)


@dataclass(frozen=True, slots=True)
class ParamRow:
    """One parameter as the board runs it, with its schema: value, default and range as text in `unit`."""

    name: str
    unit: str
    value: str
    default: str
    minimum: str
    maximum: str
    read_only: bool
    unsaved: bool  # the active value differs from what the board's flash holds
    doc: str


@dataclass(frozen=True, slots=True)
class Parameters:
    rows: tuple[ParamRow, ...]
    generation: int

    @property
    def unsaved(self) -> int:
        return sum(r.unsaved for r in self.rows)


def describe(info: DeviceInfo, port: str) -> str:
    """The board on one line: name, uid, firmware, protocol, sensors, rate, schema."""

    def part(code: int) -> str:
        try:
            return SensorPart(code).name
        except ValueError:
            return f"part {code}"

    return (
        f"{info.board_name}  uid {info.device_uid.hex()}  fw {info.fw_major}.{info.fw_minor}.{info.fw_patch}  "
        f"protocol {info.proto_major}.{info.proto_minor}  {part(info.gyro_part)} + {part(info.accel_part)}  "
        f"{1e6 / info.sample_period_us:.0f} Hz  schema 0x{info.schema_hash:08X}  on {port}"
    )


def parse_edit(name: str, text: str) -> ParamNumber:
    """A value typed for a parameter, checked against the schema (type and range) before anything is sent.

    Raises UsageError naming the parameter and its limits."""
    spec = PARAMS_BY_NAME.get(name)
    if spec is None:
        raise UsageError(f"unknown parameter {name!r}")
    if spec.read_only:
        raise UsageError(f"{name} is read-only on the board")
    is_float = spec.type == ParamType.F32
    try:
        value: ParamNumber = float(text) if is_float else int(text.strip(), 0)
    except ValueError:
        kind = "number" if is_float else "whole number"
        raise UsageError(f"{name}: {text.strip()!r} is not a {kind}") from None
    try:
        spec.check(value)
    except SchemaError as exc:
        raise UsageError(str(exc)) from None
    return value


def _row(spec: ParamSpec, bits: int, unsaved: bool) -> ParamRow:
    def limit(value: ParamNumber) -> str:
        return f"{value:g}"  # limits and defaults are round numbers: -100, not -1e+02

    return ParamRow(
        spec.name,
        spec.unit,
        format_bits(spec.type, bits),  # the active value to its last bit (shortest round trip)
        limit(spec.default),
        limit(spec.min),
        limit(spec.max),
        spec.read_only,
        unsaved,
        spec.doc,
    )


class BoardLink:
    """An open, handshaken board with its live stream. Not thread-safe: call it from one worker at a time."""

    def __init__(self, port: str) -> None:
        self.port = port
        self.live = LiveStream()
        self.session: DeviceSession | None = None
        self.info: DeviceInfo | None = None
        self.streaming = False

    def open(self) -> DeviceInfo:
        """Connect and handshake (raises PortError, DeviceError, ProtocolMismatchError with both sides named)."""
        self.session = DeviceSession(self.port, on_read=self.live.take)  # a read's samples in one copy
        info = self.info = self.session.info
        self.live.set_scales(info.gyro_lsb_per_dps, info.accel_lsb_per_g)
        remember_port(self.port)
        return info

    @property
    def alive(self) -> bool:
        return self.session is not None and self.session.alive

    @property
    def lost_reason(self) -> str | None:
        """Why an open link died (a stream fault, a port that failed), in one line; None while alive or closed."""
        lost = None if self.session is None else self.session.lost
        return None if lost is None else str(lost) or type(lost).__name__

    @property
    def link_errors(self) -> int:
        return 0 if self.session is None else self.session.stats.errors

    def _session(self) -> DeviceSession:
        if self.session is None:
            raise UsageError(f"not connected to {self.port}")
        return self.session

    def set_stream(self, on: bool) -> None:
        """Start or stop the SAMPLE and STATUS streams. A stopped stream is a pause in the loss count, not loss."""
        session = self._session()
        if on:
            self.live.resumed()
            session.request(StreamStart(streams=LIVE_STREAMS))
        else:
            session.request(StreamStop(streams=LIVE_STREAMS))
        self.streaming = on

    def parameters(self) -> Parameters:
        """Every parameter of the schema as the board runs it now."""
        values = read_values(self._session())
        unsaved = set(values.unsaved)
        rows = tuple(_row(s, values.bits[s.id], s.id in unsaved) for s in PARAM_SPECS)
        return Parameters(rows, values.generation)

    def release(self) -> bool:
        """Close the session so a workflow can open the port; returns whether the stream was running."""
        was = self.streaming
        self.close()
        self.live.resumed()  # what the board sends while nobody holds the port is not loss of the live view
        return was

    def reopen(self, *, stream: bool = True) -> DeviceInfo:
        """Open again after a workflow (a fresh live view, since what happened meanwhile is the workflow's)."""
        self.live = LiveStream()
        info = self.open()
        if stream:
            self.set_stream(True)
        return info

    def close(self) -> None:
        if self.session is not None:
            self.session.close()
        self.streaming = False


def staged_values(edits: Mapping[str, str]) -> dict[str, ParamNumber]:
    """Typed edits (name -> text), each checked against the schema: the target of one push transaction."""
    return {name: parse_edit(name, text) for name, text in edits.items()}
