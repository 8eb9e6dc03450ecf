"""The board history: schema and migration, writers, flags, the commands' output, the file's permissions and
credentials kept out of every message."""

from __future__ import annotations

import json
import os
import stat
import time
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext

from hilstation.errors import UsageError
from hilstation.history.queries import moved_beyond
from hilstation.history.schema import metadata
from hilstation.history.store import default_db_path, open_history, redacted
from tests.conftest import hilstation

UID = "c2d34cdf0d5e90dc76b8cf08021df811"


def _utc(days_ago: float) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(time.time() - days_ago * 86400))


def record(
    updated_utc: str, bias_dps: tuple[float, float, float], ci95_dps: float = 0.005, uid: str = UID
) -> dict[str, Any]:
    """A calibration record with what the history reads from it (docs/calibration-record.md)."""
    gyro = {
        a: {
            "bias_dps": b,
            "bias_ci95_dps": ci95_dps,
            "arw_deg_per_sqrt_h": 0.29,
            "bias_instability_deg_per_h": 4.0,
            "rrw_deg_per_h_per_sqrt_h": None,
        }
        for a, b in zip("xyz", bias_dps, strict=True)
    }
    return {
        "format": "hilstation.calibration",
        "version": 1,
        "device_uid": uid,
        "board": "mbed-LPC1768-sim",
        "updated_utc": updated_utc,
        "stationary": {
            "gyro": gyro,
            "accel_single_position": {"up": "+z", "offset_g": [0.02, -0.01, 0.04]},
            "temperature": {"range_degc": [30.0, 31.0]},
        },
        "parameters": {"gyro_bias_x_dps": bias_dps[0], "accel_offset_x_g": 0.02},
    }


CAPTURE_INFO = {
    "device": {"device_uid": UID, "board_name": "mbed-LPC1768-sim", "gyro_part": 1, "accel_part": 2},
    "capture": {"started_utc": "2026-01-02T03:04:05Z"},
    "duration_s": 120.0,
    "samples": 12000,
    "lost_samples": 3,
    "parameters": {"cf_b": 0.985},
}


def _count(url: str, table: str) -> int:
    engine = sa.create_engine(url.replace("postgresql://", "postgresql+psycopg://", 1))
    with engine.connect() as conn:
        n = conn.execute(sa.text(f"SELECT count(*) FROM {table}")).scalar_one()
    engine.dispose()
    return int(n)


def test_the_migration_creates_exactly_the_schema(db_url: str) -> None:
    with open_history(db_url) as history, history.engine.connect() as conn:
        assert compare_metadata(MigrationContext.configure(conn), metadata) == []
        names = set(sa.inspect(conn).get_table_names()) - {"alembic_version"}
        version = conn.execute(sa.text("SELECT version_num FROM alembic_version")).scalar_one()
    assert names == {"boards", "captures", "calibrations", "tunings", "pushes", "verifications"}
    assert version == "0002"
    # opened again: already at head, nothing re-created, the rows stay
    with open_history(db_url) as history:
        history.add_verification(UID, max_error_deg=0.01, passed=True)
    with open_history(db_url) as history:
        assert [b.uid for b in history.boards()] == [UID]


def test_writers_are_idempotent_where_a_file_is_read_again(db_url: str, tmp_path: Path) -> None:
    capture = tmp_path / "a.mcap"
    capture.write_bytes(b"not really a capture, but bytes to hash")
    with open_history(db_url) as history:
        assert history.add_capture(capture, CAPTURE_INFO)
        assert not history.add_capture(capture, CAPTURE_INFO)
        rec = record("2026-01-02T04:00:00Z", (0.001, 0.002, 0.003))
        assert history.add_calibration(tmp_path / "r.json", rec)
        assert not history.add_calibration(tmp_path / "r.json", rec)
        assert history.add_calibration(tmp_path / "r.json", record("2026-02-02T04:00:00Z", (0.001, 0.002, 0.003)))
        assert history.add_push(UID, what={"port": "sim://"}, outcome="verified", saved=True, pushed_utc=_utc(1))
        history.add_tuning(UID, winner_label="w", cf_b=0.98, windows={"gyro_median_len": 5}, objective=0.1)
        history.add_verification(UID, max_error_deg=0.02, passed=True)
        timeline = history.timeline(UID)
    counts = {t: _count(db_url, t) for t in ("boards", "captures", "calibrations", "pushes", "tunings")}
    assert counts == {"boards": 1, "captures": 1, "calibrations": 2, "pushes": 1, "tunings": 1}
    assert timeline.board.gyro_part == "1" and timeline.board.first_seen_utc == "2026-01-02T03:04:05Z"
    assert timeline.captures[0].lost_samples == 3 and timeline.captures[0].device_span_s == 120.0
    first = timeline.calibrations[0]
    assert first.bias_dps == (0.001, 0.002, 0.003) and first.bias_ci95_dps == (0.005, 0.005, 0.005)
    assert first.accel_offset_g == (0.02, -0.01, 0.04) and first.temp_mean_degc == 30.5
    assert first.rrw_deg_per_h_per_sqrt_h == (None, None, None)


def test_moved_beyond_the_combined_intervals() -> None:
    assert moved_beyond(0.0, 0.003, 0.0051, 0.004)  # 0.0051 > 0.005
    assert not moved_beyond(0.0, 0.003, 0.0049, 0.004)
    assert moved_beyond(None, 0.003, 0.0, 0.004) is None


def _three_calibrations(url: str, tmp_path: Path) -> None:
    with open_history(url) as history:
        history.add_calibration(tmp_path / "1.json", record(_utc(200), (0.0, 0.0, 0.0)))
        history.add_calibration(tmp_path / "2.json", record(_utc(150), (0.004, 0.0, 0.0)))  # within 0.0071
        history.add_calibration(tmp_path / "3.json", record(_utc(100), (0.004, 0.02, 0.0)))  # y moved
        other = "ffffffffffffffffffffffffffffffff"
        history.add_calibration(tmp_path / "o.json", record(_utc(1), (0.0, 0.0, 0.0), uid=other))
        history.add_push(other, what=None, outcome="verified", saved=False, pushed_utc=_utc(0.5))


def test_boards_flags_a_moved_bias_and_a_stale_calibration(db_url: str, tmp_path: Path) -> None:
    _three_calibrations(db_url, tmp_path)
    with open_history(db_url) as history:
        boards = {b.uid: b for b in history.boards()}
        assert boards[UID].flags == ("bias-moved", "stale") and boards[UID].calibrations == 3
        assert history.boards(stale_days=365)[0].flags == ("bias-moved",)
        other = boards["ffffffffffffffffffffffffffffffff"]
        assert other.flags == () and other.last_pushed_utc is not None and boards[UID].last_pushed_utc is None
        moved = [c.moved for c in history.timeline(UID).calibrations]
    assert moved == [(None, None, None), (False, False, False), (False, True, False)]


@pytest.mark.slow  # six CLI processes
def test_boards_and_history_commands_text_and_json(tmp_path: Path) -> None:
    url = os.environ["HILSTATION_DB"]
    _three_calibrations(url, tmp_path)
    text = hilstation("boards")
    assert text.returncode == 0, text.stderr
    assert UID in text.stdout and "bias-moved,stale" in text.stdout
    doc = json.loads(hilstation("boards", "--json", "--stale", "365").stdout)
    assert {b["uid"]: b["flags"] for b in doc["boards"]}[UID] == ["bias-moved"]
    shown = hilstation("history", UID)
    assert shown.returncode == 0, shown.stderr
    assert "calibrations: 3" in shown.stdout and shown.stdout.count("MOVED y") == 1
    timeline = json.loads(hilstation("history", UID, "--json").stdout)
    assert [c["bias_dps"][1] for c in timeline["calibrations"]] == [0.0, 0.0, 0.02]
    missing = hilstation("history", "0123")
    assert missing.returncode == 2 and missing.stderr.strip() == "hilstation: error: the history has no board 0123"
    neither = hilstation("history")
    assert neither.returncode == 2 and len(neither.stderr.splitlines()) == 1


def test_the_default_file_is_in_the_data_folder_and_readable_by_its_owner_only(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("HILSTATION_DB")
    path = default_db_path()
    assert path == tmp_path / "data" / "hilstation" / "history.db"
    with open_history(None) as history:
        history.add_verification(UID, max_error_deg=None, passed=False)
        assert history.shown_url == f"sqlite:///{path}"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700
    with open_history(None) as history, history.engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar_one() == "wal"
        assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar_one() >= 10_000


def test_a_password_never_appears_in_errors(tmp_path: Path) -> None:
    secret = "s3cretpw"
    url = f"postgresql://lab:{secret}@/hist?host={tmp_path / 'no-server'}"
    assert secret not in redacted(url) and "lab:***@" in redacted(url)
    with pytest.raises(UsageError, match="cannot open the history database") as caught:
        open_history(url)
    assert secret not in str(caught.value) and "lab:***@" in str(caught.value)


@pytest.mark.slow  # three CLI processes
def test_a_password_never_appears_in_the_commands_output(tmp_path: Path) -> None:
    secret = "s3cretpw"
    url = f"postgresql://lab:{secret}@/hist?host={tmp_path / 'no-server'}"
    for args in (["boards", "--db", url], ["history", UID, "--db", url], ["history", "--rebuild", ".", "--db", url]):
        result = hilstation(*args)
        assert result.returncode == 2
        assert secret not in result.stdout + result.stderr
        assert len(result.stderr.splitlines()) == 1 and "lab:***@" in result.stderr


@pytest.mark.xdist_group("postgres")
def test_a_password_is_redacted_by_a_real_server_too(postgres_url: str) -> None:
    secret = "an0ther-secret"
    # trust authentication ignores the password; the database does not exist, so the server refuses
    url = postgres_url.replace("postgres@", f"postgres:{secret}@").replace("/hilstation_", "/missing_")
    result = hilstation("boards", "--db", url)
    assert result.returncode == 2 and "does not exist" in result.stderr
    assert secret not in result.stdout + result.stderr


def test_a_url_of_another_database_is_refused_in_one_line() -> None:
    result = hilstation("boards", "--db", "mysql://u:pw@host/db")
    assert result.returncode == 2 and "pw" not in result.stderr.replace("mysql", "")
    assert result.stderr.startswith("hilstation: error: the history database must be sqlite")
