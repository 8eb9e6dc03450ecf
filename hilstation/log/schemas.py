"""The JSON schemas of a capture's JSON channels: every field typed, so that a viewer (Foxglove, `mcap cat`)
knows what it reads, and the device log again in the foxglove.Log schema, which Foxglove's Log panel shows.

The STATUS schema is made from the protocol's own field list (protocol/messages.py, generated from
messages.toml), so a field added there is in the schema too. Every message also carries `host_time_ns`.
Additional properties are allowed: a later minor format version may add fields (docs/log-format.md).
"""

from __future__ import annotations

from typing import Any

from hilstation.log.capture_events import event_fields
from hilstation.protocol.layout import INT_RANGES, FieldSpec
from hilstation.protocol.messages import LogLevel, Status

FOXGLOVE_LOG_TOPIC = "/device/log/foxglove"
_HOST_TIME = {"type": "integer", "minimum": 0, "description": "when the host received it, ns since the Unix epoch"}


def _field(spec: FieldSpec) -> dict[str, Any]:
    if spec.kind in INT_RANGES:
        lo, hi = INT_RANGES[spec.kind]
        one: dict[str, Any] = {"type": "integer", "minimum": lo, "maximum": hi}
    elif spec.kind == "f32":
        one = {"type": "number"}
    else:  # str, vstr, bytes
        one = {"type": "string", "maxLength": spec.size} if spec.size else {"type": "string"}
    return one if spec.count == 1 else {"type": "array", "items": one, "minItems": spec.count, "maxItems": spec.count}


def _object(title: str, description: str, properties: dict[str, Any], required: list[str]) -> dict[str, Any]:
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties | {"host_time_ns": _HOST_TIME},
        "required": [*required, "host_time_ns"],
        "additionalProperties": True,
    }


def status_schema() -> dict[str, Any]:
    props = {spec.name: _field(spec) for spec in Status.FIELDS}
    return _object("hilstation.Status", "The board's 1 Hz STATUS frame (PROTOCOL.md), every field.", props, list(props))


def log_schema() -> dict[str, Any]:
    props = {
        "level": {
            "type": "integer",
            "enum": [int(v) for v in LogLevel],
            "description": "10 debug, 20 info, 30 warning, 40 error",
        },
        "device_time_ms": {"type": "integer", "minimum": 0, "description": "the board's uptime when written, ms"},
        "text": {"type": "string"},
    }
    return _object("hilstation.Log", "A LOG frame from the board.", props, list(props))


EVENT_FIELDS = event_fields()  # each kind's own fields, from the events' own definitions (log/capture_events.py)


def event_schema() -> dict[str, Any]:
    kinds = [
        {"properties": {"kind": {"const": kind}, **fields}, "required": ["kind"]}
        for kind, fields in EVENT_FIELDS.items()
    ]
    schema = _object(
        "hilstation.Event",
        "A capture event: kind, and that kind's fields.",
        {"kind": {"enum": list(EVENT_FIELDS)}},
        ["kind"],
    )
    return schema | {"oneOf": kinds}


FOXGLOVE_LEVEL = {10: 1, 20: 2, 30: 3, 40: 4}  # DEBUG, INFO, WARNING, ERROR; 0 is foxglove's UNKNOWN


def foxglove_log_schema() -> dict[str, Any]:
    """foxglove.Log as Foxglove publishes it (github.com/foxglove/schemas), JSON encoding."""
    return {
        "title": "foxglove.Log",
        "description": "A log message",
        "type": "object",
        "properties": {
            "timestamp": {
                "type": "object",
                "title": "time",
                "properties": {
                    "sec": {"type": "integer", "minimum": 0},
                    "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
                },
                "description": "Timestamp of log message",
            },
            "level": {
                "title": "foxglove.LogLevel",
                "description": "Log level",
                "oneOf": [
                    {"title": name, "const": value}
                    for value, name in enumerate(("UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"))
                ],
            },
            "message": {"type": "string", "description": "Log message"},
            "name": {"type": "string", "description": "Process or node name"},
            "file": {"type": "string", "description": "Filename"},
            "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"},
        },
    }


def foxglove_log(level: int, text: str, host_time_ns: int, board: str) -> dict[str, Any]:
    """A board LOG line as a foxglove.Log message, stamped at its receive time."""
    return {
        "timestamp": {"sec": host_time_ns // 1_000_000_000, "nsec": host_time_ns % 1_000_000_000},
        "level": FOXGLOVE_LEVEL.get(level, 0),
        "message": text,
        "name": board,
        "file": "",
        "line": 0,
    }
