"""The first schema: boards, captures, calibrations, tunings, pushes, verifications (hilstation/history/schema.py).

Revision ID: 0001
Revises:
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision: str | None = None
branch_labels: str | None = None
depends_on: str | None = None


def upgrade() -> None:
    op.create_table(
        "boards",
        sa.Column("uid", sa.String(length=64), nullable=False),
        sa.Column("board_name", sa.String(length=255), server_default="", nullable=False),
        sa.Column("gyro_part", sa.String(length=64), nullable=True),
        sa.Column("accel_part", sa.String(length=64), nullable=True),
        sa.Column("first_seen_utc", sa.String(length=32), nullable=False),
        sa.Column("last_seen_utc", sa.String(length=32), nullable=False),
        sa.PrimaryKeyConstraint("uid"),
    )
    op.create_table(
        "calibrations",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("uid", sa.String(length=64), nullable=False),
        sa.Column("record_path", sa.Text(), nullable=False),
        sa.Column("updated_utc", sa.String(length=32), nullable=False),
        sa.Column("record_json", sa.JSON(), nullable=False),
        sa.Column("capture_sha256", sa.String(length=64), nullable=True),
        sa.Column("gyro_bias_x_dps", sa.Float(), nullable=True),
        sa.Column("gyro_bias_x_ci95_dps", sa.Float(), nullable=True),
        sa.Column("arw_x_deg_per_sqrt_h", sa.Float(), nullable=True),
        sa.Column("bias_instability_x_deg_per_h", sa.Float(), nullable=True),
        sa.Column("rrw_x_deg_per_h_per_sqrt_h", sa.Float(), nullable=True),
        sa.Column("gyro_bias_y_dps", sa.Float(), nullable=True),
        sa.Column("gyro_bias_y_ci95_dps", sa.Float(), nullable=True),
        sa.Column("arw_y_deg_per_sqrt_h", sa.Float(), nullable=True),
        sa.Column("bias_instability_y_deg_per_h", sa.Float(), nullable=True),
        sa.Column("rrw_y_deg_per_h_per_sqrt_h", sa.Float(), nullable=True),
        sa.Column("gyro_bias_z_dps", sa.Float(), nullable=True),
        sa.Column("gyro_bias_z_ci95_dps", sa.Float(), nullable=True),
        sa.Column("arw_z_deg_per_sqrt_h", sa.Float(), nullable=True),
        sa.Column("bias_instability_z_deg_per_h", sa.Float(), nullable=True),
        sa.Column("rrw_z_deg_per_h_per_sqrt_h", sa.Float(), nullable=True),
        sa.Column("accel_offset_x_g", sa.Float(), nullable=True),
        sa.Column("accel_offset_y_g", sa.Float(), nullable=True),
        sa.Column("accel_offset_z_g", sa.Float(), nullable=True),
        sa.Column("temp_min_degc", sa.Float(), nullable=True),
        sa.Column("temp_max_degc", sa.Float(), nullable=True),
        sa.Column("temp_mean_degc", sa.Float(), nullable=True),
        sa.Column("hilstation_version", sa.String(length=32), nullable=False),
        sa.Column("host", sa.String(length=255), nullable=False),
        sa.Column("written_utc", sa.String(length=32), nullable=False),
        sa.ForeignKeyConstraint(
            ["uid"],
            ["boards.uid"],
        ),
        sa.PrimaryKeyConstraint("id"),
        sa.UniqueConstraint("record_path", "updated_utc", name="uq_calibrations_record"),
    )
    op.create_index(op.f("ix_calibrations_uid"), "calibrations", ["uid"], unique=False)
    op.create_table(
        "captures",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("uid", sa.String(length=64), nullable=False),
        sa.Column("path", sa.Text(), nullable=False),
        sa.Column("sha256", sa.String(length=64), nullable=False),
        sa.Column("device_span_s", sa.Float(), nullable=True),
        sa.Column("samples", sa.Integer(), nullable=True),
        sa.Column("lost_samples", sa.Integer(), nullable=True),
        sa.Column("parameters_json", sa.JSON(), nullable=True),
        sa.Column("started_utc", sa.String(length=32), nullable=True),
        sa.Column("hilstation_version", sa.String(length=32), nullable=False),
        sa.Column("host", sa.String(length=255), nullable=False),
        sa.Column("written_utc", sa.String(length=32), nullable=False),
        sa.ForeignKeyConstraint(
            ["uid"],
            ["boards.uid"],
        ),
        sa.PrimaryKeyConstraint("id"),
        sa.UniqueConstraint("sha256"),
    )
    op.create_index(op.f("ix_captures_uid"), "captures", ["uid"], unique=False)
    op.create_table(
        "pushes",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("uid", sa.String(length=64), nullable=False),
        sa.Column("what_json", sa.JSON(), nullable=True),
        sa.Column("outcome", sa.Text(), nullable=False),
        sa.Column("saved", sa.Boolean(), nullable=False),
        sa.Column("pushed_utc", sa.String(length=32), nullable=False),
        sa.Column("hilstation_version", sa.String(length=32), nullable=False),
        sa.Column("host", sa.String(length=255), nullable=False),
        sa.Column("written_utc", sa.String(length=32), nullable=False),
        sa.ForeignKeyConstraint(
            ["uid"],
            ["boards.uid"],
        ),
        sa.PrimaryKeyConstraint("id"),
        sa.UniqueConstraint("uid", "pushed_utc", "outcome", name="uq_pushes_line"),
    )
    op.create_index(op.f("ix_pushes_uid"), "pushes", ["uid"], unique=False)
    op.create_table(
        "tunings",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("uid", sa.String(length=64), nullable=False),
        sa.Column("winner_label", sa.String(length=255), nullable=True),
        sa.Column("cf_b", sa.Float(), nullable=True),
        sa.Column("windows_json", sa.JSON(), nullable=True),
        sa.Column("objective", sa.Float(), nullable=True),
        sa.Column("tuning_json", sa.JSON(), nullable=True),
        sa.Column("hilstation_version", sa.String(length=32), nullable=False),
        sa.Column("host", sa.String(length=255), nullable=False),
        sa.Column("written_utc", sa.String(length=32), nullable=False),
        sa.ForeignKeyConstraint(
            ["uid"],
            ["boards.uid"],
        ),
        sa.PrimaryKeyConstraint("id"),
    )
    op.create_index(op.f("ix_tunings_uid"), "tunings", ["uid"], unique=False)
    op.create_table(
        "verifications",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("uid", sa.String(length=64), nullable=False),
        sa.Column("max_error_deg", sa.Float(), nullable=True),
        sa.Column("passed", sa.Boolean(), nullable=False),
        sa.Column("hilstation_version", sa.String(length=32), nullable=False),
        sa.Column("host", sa.String(length=255), nullable=False),
        sa.Column("written_utc", sa.String(length=32), nullable=False),
        sa.ForeignKeyConstraint(
            ["uid"],
            ["boards.uid"],
        ),
        sa.PrimaryKeyConstraint("id"),
    )
    op.create_index(op.f("ix_verifications_uid"), "verifications", ["uid"], unique=False)


def downgrade() -> None:
    op.drop_index(op.f("ix_verifications_uid"), table_name="verifications")
    op.drop_table("verifications")
    op.drop_index(op.f("ix_tunings_uid"), table_name="tunings")
    op.drop_table("tunings")
    op.drop_index(op.f("ix_pushes_uid"), table_name="pushes")
    op.drop_table("pushes")
    op.drop_index(op.f("ix_captures_uid"), table_name="captures")
    op.drop_table("captures")
    op.drop_index(op.f("ix_calibrations_uid"), table_name="calibrations")
    op.drop_table("calibrations")
    op.drop_table("boards")
