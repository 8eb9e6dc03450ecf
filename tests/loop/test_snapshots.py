"""Rollback points: the latest is the one taken last, however many were taken within a second."""

from __future__ import annotations

from pathlib import Path

from hilstation.protocol import PARAMS_BY_NAME
from hilstation.records.snapshots import latest_snapshot, read_snapshot, write_snapshot


def test_latest_is_the_last_taken_even_within_one_second(tmp_path: Path) -> None:
    pid = PARAMS_BY_NAME["gyro_avg_len"].id
    written = [
        write_snapshot(tmp_path, "b0a7d", {pid: n}, generation=n, port="sim://", kind="before-push") for n in range(12)
    ]
    assert len(set(written)) == 12  # none overwritten
    assert sorted(written) == written  # names sort in the order taken
    latest = latest_snapshot(tmp_path, "b0a7d")
    assert latest == written[-1]
    assert read_snapshot(latest)[1]["gyro_avg_len"] == 11
