"""The board history's tables (SQLAlchemy Core): boards and everything done to them.

Every table but boards carries the row's provenance: the hilstation version that wrote it (`hilstation_version`),
the host (`host`) and the time (`written_utc`, ISO 8601 UTC, "2026-12-25T14:40:27Z"). Column names carry their
units (docs/history.md). The migrations (hilstation/history/migrations/versions/) create exactly these tables; a
test compares them.
"""

from __future__ import annotations

import sqlalchemy as sa

metadata = sa.MetaData()

AXES = ("x", "y", "z")
# ISO 8601 UTC text: sorts in time order, reads the same on SQLite and PostgreSQL, and is what the files hold
_UTC = sa.String(32)


def _provenance() -> list[sa.Column[str]]:
    return [
        sa.Column("hilstation_version", sa.String(32), nullable=False),
        sa.Column("host", sa.String(255), nullable=False),
        sa.Column("written_utc", _UTC, nullable=False),
    ]


def _uid_fk() -> sa.Column[str]:
    return sa.Column("uid", sa.String(64), sa.ForeignKey("boards.uid"), nullable=False, index=True)


boards = sa.Table(
    "boards",
    metadata,
    sa.Column("uid", sa.String(64), primary_key=True),
    sa.Column("board_name", sa.String(255), nullable=False, server_default=""),
    sa.Column("gyro_part", sa.String(64), nullable=True),
    sa.Column("accel_part", sa.String(64), nullable=True),
    sa.Column("first_seen_utc", _UTC, nullable=False),
    sa.Column("last_seen_utc", _UTC, nullable=False),
)

captures = sa.Table(
    "captures",
    metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    _uid_fk(),
    sa.Column("path", sa.Text, nullable=False),
    # one row per content: the same file read again (or copied elsewhere) is the same capture
    sa.Column("sha256", sa.String(64), nullable=False, unique=True),
    sa.Column("device_span_s", sa.Float, nullable=True),
    sa.Column("samples", sa.Integer, nullable=True),
    sa.Column("lost_samples", sa.Integer, nullable=True),
    sa.Column("parameters_json", sa.JSON, nullable=True),
    sa.Column("started_utc", _UTC, nullable=True),
    *_provenance(),
)


def _calibration_columns() -> list[sa.Column[float]]:
    cols: list[sa.Column[float]] = []
    for a in AXES:
        cols += [
            sa.Column(f"gyro_bias_{a}_dps", sa.Float, nullable=True),
            sa.Column(f"gyro_bias_{a}_ci95_dps", sa.Float, nullable=True),
            sa.Column(f"arw_{a}_deg_per_sqrt_h", sa.Float, nullable=True),
            sa.Column(f"bias_instability_{a}_deg_per_h", sa.Float, nullable=True),
            sa.Column(f"rrw_{a}_deg_per_h_per_sqrt_h", sa.Float, nullable=True),
        ]
    cols += [sa.Column(f"accel_offset_{a}_g", sa.Float, nullable=True) for a in AXES]
    cols += [
        sa.Column("temp_min_degc", sa.Float, nullable=True),
        sa.Column("temp_max_degc", sa.Float, nullable=True),
        sa.Column("temp_mean_degc", sa.Float, nullable=True),
    ]
    return cols


calibrations = sa.Table(
    "calibrations",
    metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    _uid_fk(),
    sa.Column("record_path", sa.Text, nullable=False),
    # the record's own updated_utc: with the path, what makes a record read twice one row
    sa.Column("updated_utc", _UTC, nullable=False),
    sa.Column("record_json", sa.JSON, nullable=False),
    sa.Column("capture_sha256", sa.String(64), nullable=True),
    *_calibration_columns(),
    *_provenance(),
    sa.UniqueConstraint("record_path", "updated_utc", name="uq_calibrations_record"),
)
# `boards` asks every board's last two calibrations for their bias: an index that holds those columns answers
# it without reading the rows, whose record_json (tens of kB) SQLite would otherwise walk past for each
# (migration 0002)
calibrations_last = sa.Index(
    "ix_calibrations_uid_updated_bias",
    calibrations.c.uid,
    calibrations.c.updated_utc,
    calibrations.c.id,
    *(calibrations.c[f"gyro_bias_{a}_dps"] for a in AXES),
    *(calibrations.c[f"gyro_bias_{a}_ci95_dps"] for a in AXES),
)

tunings = sa.Table(
    "tunings",
    metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    _uid_fk(),
    sa.Column("winner_label", sa.String(255), nullable=True),
    sa.Column("cf_b", sa.Float, nullable=True),
    sa.Column("windows_json", sa.JSON, nullable=True),
    sa.Column("objective", sa.Float, nullable=True),
    sa.Column("tuning_json", sa.JSON, nullable=True),
    *_provenance(),
)

pushes = sa.Table(
    "pushes",
    metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    _uid_fk(),
    sa.Column("what_json", sa.JSON, nullable=True),
    sa.Column("outcome", sa.Text, nullable=False),
    sa.Column("saved", sa.Boolean, nullable=False),
    # the push log line's own time (the push's, not the row's): with uid, what makes a line read twice one row
    sa.Column("pushed_utc", _UTC, nullable=False),
    *_provenance(),
    sa.UniqueConstraint("uid", "pushed_utc", "outcome", name="uq_pushes_line"),
)

verifications = sa.Table(
    "verifications",
    metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    _uid_fk(),
    sa.Column("max_error_deg", sa.Float, nullable=True),
    sa.Column("passed", sa.Boolean, nullable=False),
    *_provenance(),
)
