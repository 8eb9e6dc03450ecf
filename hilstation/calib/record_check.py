"""The checks of a calibration record's content, for every command that reads one (pure: no I/O).

`CalibrationRecord.from_json` (calib/record_model.py), which `read_record` runs on every record it reads
(push, export, tune, calibrate updating one, report, convert), starts with `check_header` and reads the
parameters through `check_parameter_values`; `record_parameters` is what push, export and tune take the
parameters through, checked against this build's schema. A record that fails gets one UsageError line naming
the file, the key and what is wrong, before anything is sent or written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from hilstation.calib.record_format import RECORD_FORMAT, RECORD_VERSION
from hilstation.calib.record_json import Fields
from hilstation.errors import UsageError
from hilstation.push.plan import target_bits

if TYPE_CHECKING:
    from hilstation.calib.record_model import CalibrationRecord

# keys whose value, when present, must be a JSON object
_SECTIONS = ("parameters", "stationary", "multi_position", "thermal", "tuning")


@dataclass(frozen=True)
class RecordParameters:
    """A record's parameters, checked against this build's schema."""

    bits: dict[int, int]  # parameter id -> value bits
    values: dict[str, float]  # name -> value as the record gives it (units of params.toml)
    device_uid: str | None


def check_header(record: object, *, source: str) -> tuple[Fields, int, int | None]:
    """(the record's fields, its version, its parameter schema hash) if `record` (parsed JSON) is a calibration
    record this hilstation can read: an object of format RECORD_FORMAT, an integer version no newer than
    RECORD_VERSION, a string device_uid, objects where sections belong, a hex parameter_schema_hash. Raises
    UsageError otherwise."""
    if not isinstance(record, dict) or record.get("format") != RECORD_FORMAT:
        raise UsageError(f"{source} is not a calibration record (format is not {RECORD_FORMAT!r})")
    version = record.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise UsageError(f"{source}: version {version!r} is not a record version (a whole number from 1)")
    if version > RECORD_VERSION:
        raise UsageError(
            f"{source} is a version {version} record; this hilstation reads up to version {RECORD_VERSION}: "
            "update hilstation"
        )
    uid = record.get("device_uid")
    if uid is not None and not isinstance(uid, str):
        raise UsageError(f"{source}: device_uid {uid!r} is not a string")
    for key in _SECTIONS:
        if key in record and not isinstance(record[key], dict):
            raise UsageError(f"{source}: {key} is {type(record[key]).__name__}, not an object of name: value")
    return Fields(record, source=source, where=""), version, schema_hash(record.get("parameter_schema_hash"), source)


def schema_hash(text: object, source: str) -> int | None:
    """A parameter_schema_hash ("0x" and 8 hex digits) as a number, None for none."""
    if text is None:
        return None
    if not isinstance(text, str) or not text.lower().startswith("0x") or len(text) != 10:
        raise UsageError(f"{source}: parameter_schema_hash {text!r} is not 0x and 8 hex digits")
    try:
        return int(text, 16)
    except ValueError:
        raise UsageError(f"{source}: parameter_schema_hash {text!r} is not 0x and 8 hex digits") from None


def check_parameter_values(params: Fields) -> dict[str, float]:
    """The parameters object: name -> a number (an integer stays one). Their names, ranges and finiteness are
    judged against the schema by record_parameters, when they are to be pushed or exported."""
    out: dict[str, float] = {}
    for name in params.names():
        value = params.get(name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise UsageError(f"{params.source}: {name} = {value!r} is not a number")
        out[name] = value
    return out


def record_parameters(record: CalibrationRecord, *, source: str, required: bool = True) -> RecordParameters:
    """The record's parameters checked against this build's schema: every name known, every value a finite
    number in its range, the record made for this schema (its parameter_schema_hash present and equal).
    required: a record without parameters is refused (push, export) rather than read as none (tune)."""
    params = record.parameters
    if not params:
        if required:
            raise UsageError(f"{source} has no parameters (run calibrate or tune first)")
        return RecordParameters({}, {}, record.device_uid)
    declared = record.parameter_schema_hash
    if declared is None:
        raise UsageError(
            f"{source} has parameters but no parameter_schema_hash: which schema they were checked against is "
            "unknown; re-run calibrate or tune with this version"
        )
    for name, value in params.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise UsageError(f"{source}: {name} = {value!r} is not a finite number")
    bits = target_bits(params, source=source, record_schema_hash=declared)
    return RecordParameters(bits, dict(params), record.device_uid)
