"""The calibration record (docs/calibration-record.md) as one frozen value, read and written here (pure).

`CalibrationRecord.from_json` is the one read of a record: the checks every command runs on a record it
reads (hilstation/calib/record_check.py) and a type check of every field the sections hold, one UsageError
line naming the file and the key otherwise. `to_json` is the one write. What the read found beyond the
fields (a newer minor version's keys, a user's own) is kept and written back, in the order it came, so the
JSON format and an old record's bytes stay as they were through a read and a write.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

from hilstation.calib.record_check import check_header, check_parameter_values
from hilstation.calib.record_format import RECORD_FORMAT, RECORD_VERSION
from hilstation.calib.record_json import Fields, JsonValue, Kept, emit
from hilstation.calib.record_sections import MultiPositionSection, StationarySection
from hilstation.calib.record_thermal import ThermalSection
from hilstation.calib.record_tuning import TuningSection

# the keys in the order a new record is written (an existing one keeps its own)
_KEYS = (
    "format",
    "version",
    "device_uid",
    "board",
    "updated_utc",
    "hilstation",
    "parameter_schema_hash",
    "stationary",
    "multi_position",
    "thermal",
    "tuning",
    "parameters",
)
_NEW = Kept(absent=frozenset(_KEYS))  # a new record writes only what has been set


@dataclass(frozen=True)
class CalibrationRecord:
    """One board's calibration record: who wrote it (device uid, board name, UTC time, hilstation version),
    the parameter schema its parameters were checked against (params.toml's hash), the firmware parameters
    ready to push (name -> value in params.toml's units), and the sections of the runs that made them (thermal:
    `calibrate --thermal`'s fit, None in a record without one)."""

    version: int = RECORD_VERSION
    device_uid: str | None = None
    board: str | None = None
    updated_utc: str | None = None
    hilstation: str | None = None  # the version of hilstation that wrote it
    parameter_schema_hash: int | None = None
    parameters: Mapping[str, float] = field(default_factory=dict)
    stationary: StationarySection | None = None
    multi_position: MultiPositionSection | None = None
    tuning: TuningSection | None = None
    thermal: ThermalSection | None = None
    kept: Kept = field(default=_NEW, repr=False)

    @classmethod
    def from_json(cls, obj: object, *, source: str) -> CalibrationRecord:
        """The record in obj (parsed JSON) if it is one this hilstation reads; UsageError otherwise."""
        f, version, schema = check_header(obj, source=source)
        params = f.object("parameters")
        sections = ("stationary", "multi_position", "thermal", "tuning")
        stationary, multi, thermal, tuning = (f.object(k) for k in sections)
        f.get("format")
        f.get("version")
        f.get("parameter_schema_hash")
        return cls(
            version=version,
            device_uid=f.text("device_uid"),
            board=f.text("board"),
            updated_utc=f.text("updated_utc"),
            hilstation=f.text("hilstation"),
            parameter_schema_hash=schema,
            parameters={} if params is None else check_parameter_values(params),
            stationary=None if stationary is None else StationarySection.from_json(stationary),
            multi_position=None if multi is None else MultiPositionSection.from_json(multi),
            tuning=None if tuning is None else TuningSection.from_json(tuning),
            thermal=None if thermal is None else ThermalSection.from_json(thermal),
            kept=f.kept(),
        )

    def to_json(self) -> dict[str, JsonValue]:
        schema = self.parameter_schema_hash
        st, mp, tuning, thermal = self.stationary, self.multi_position, self.tuning, self.thermal
        return emit(
            {
                "format": RECORD_FORMAT,
                "version": self.version,
                "device_uid": self.device_uid,
                "board": self.board,
                "updated_utc": self.updated_utc,
                "hilstation": self.hilstation,
                "parameter_schema_hash": None if schema is None else f"0x{schema:08X}",
                "stationary": None if st is None else st.to_json(),
                "multi_position": None if mp is None else mp.to_json(),
                "thermal": None if thermal is None else thermal.to_json(),
                "tuning": None if tuning is None else tuning.to_json(),
                "parameters": dict(self.parameters),
            },
            self.kept,
        )

    def with_parameters(self, values: Mapping[str, float]) -> CalibrationRecord:
        """This record with values set among its parameters (the others kept)."""
        return dataclasses.replace(self, parameters={**self.parameters, **values})


def tuning_section(report: Mapping[str, JsonValue], *, source: str) -> TuningSection:
    """A tune report (the summary `hilstation tune --json` prints, less its Pareto front) as the record's
    tuning section."""
    return TuningSection.from_json(Fields(dict(report), source=source, where="tuning"))
