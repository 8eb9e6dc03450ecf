"""An index for `boards`: every board's calibrations by time, with their bias columns (hilstation/history/schema.py
calibrations_last), so the last two of each are read from it and not from the rows and their record_json.

Revision ID: 0002
Revises: 0001
"""

from __future__ import annotations

from alembic import op

revision = "0002"
down_revision: str | None = "0001"
branch_labels: str | None = None
depends_on: str | None = None

_COLUMNS = [
    "uid",
    "updated_utc",
    "id",
    *(f"gyro_bias_{a}_dps" for a in "xyz"),
    *(f"gyro_bias_{a}_ci95_dps" for a in "xyz"),
]


def upgrade() -> None:
    op.create_index("ix_calibrations_uid_updated_bias", "calibrations", _COLUMNS)


def downgrade() -> None:
    op.drop_index("ix_calibrations_uid_updated_bias", table_name="calibrations")
