"""Writers at once lose no row (SQLite and PostgreSQL); the database rebuilt from the files has the rows written
live."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa

from hilstation.history.store import file_sha256, open_history
from hilstation.log.summary import capture_info
from hilstation.records import read_record
from hilstation.records.snapshots import append_log
from tests.conftest import hilstation

pytestmark = pytest.mark.slow

WRITER = """
import sys
from hilstation.history.store import open_history
url, uid, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
print("ready", flush=True)
sys.stdin.readline()  # both processes open first, then write at once
with open_history(url) as history:
    for i in range(n):
        history.add_verification(uid, max_error_deg=i * 1e-3, passed=True)
"""


def test_two_processes_writing_at_once_lose_no_row(db_url: str) -> None:
    uids = ("a" * 32, "b" * 32)
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", WRITER, db_url, uid, "200"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for uid in uids
    ]
    for p in procs:
        assert p.stdout is not None and p.stdout.readline().strip() == "ready"
    for p in procs:  # released together: each opens the new database (its migration) and writes 200 rows
        assert p.stdin is not None
        p.stdin.write("go\n")
        p.stdin.flush()
    for p in procs:
        _, err = p.communicate(timeout=240)
        assert p.returncode == 0, err
    with open_history(db_url) as history, history.engine.connect() as conn:
        counts = dict(conn.execute(sa.text("SELECT uid, count(*) FROM verifications GROUP BY uid")).all())
    assert counts == dict.fromkeys(uids, 200)


def _rows(url: str) -> dict[str, list[tuple[Any, ...]]]:
    """Every table's rows without what a rebuild writes anew (the row's id, when, where and by which version)."""
    skip = {"id", "written_utc", "host", "hilstation_version"}
    with open_history(url) as history, history.engine.connect() as conn:
        out = {}
        for name in ("boards", "captures", "calibrations", "pushes"):
            table = sa.Table(name, sa.MetaData(), autoload_with=conn)
            cols = [c for c in table.c if c.name not in skip]
            rows = [tuple(r) for r in conn.execute(sa.select(*cols))]
            out[name] = sorted(rows, key=lambda r: json.dumps(r, sort_keys=True, default=str))
    return out


def test_a_rebuilt_database_has_the_rows_written_live(tmp_path: Path) -> None:
    lab = tmp_path / "lab"
    (lab / "calibration").mkdir(parents=True)
    live = f"sqlite:///{tmp_path / 'live.db'}"
    with open_history(live) as history:
        for name in ("one", "two"):
            capture = lab / f"{name}.mcap"
            made = hilstation(
                "capture", "--port", "sim://?speed=max&flash=none", "--duration", "2m", "--out", str(capture), "--quiet"
            )
            assert made.returncode == 0, made.stderr
            out = lab / "calibration" / f"{name}.json"
            cal = hilstation("calibrate", str(capture), "--out", str(out), cwd=lab)
            assert cal.returncode == 0, cal.stderr
            history.add_capture(capture, capture_info(capture))
            history.add_calibration(out, read_record(out).to_json(), capture_sha256=file_sha256(capture))
        uid = read_record(lab / "calibration" / "one.json").to_json()["device_uid"]
        entry = {"port": "sim://", "gyro_bias_x_dps": 0.001}
        log = append_log(lab / "calibration", uid, {**entry, "outcome": "verified", "saved": True})
        line = log.read_text().splitlines()[0]
        utc = line.split('"utc": "')[1].split('"')[0]
        history.add_push(uid, what=entry, outcome="verified", saved=True, pushed_utc=utc)
    rebuilt = f"sqlite:///{tmp_path / 'rebuilt.db'}"
    result = hilstation("history", "--rebuild", str(lab), "--db", rebuilt)
    assert result.returncode == 0, result.stderr
    assert "2 captures, 2 calibrations, 1 pushes added" in result.stdout
    live_rows, rebuilt_rows = _rows(live), _rows(rebuilt)
    assert {k: len(v) for k, v in live_rows.items()} == {"boards": 1, "captures": 2, "calibrations": 2, "pushes": 1}
    assert rebuilt_rows == live_rows
    again = hilstation("history", "--rebuild", str(lab), "--db", rebuilt)
    assert "0 captures, 0 calibrations, 0 pushes added" in again.stdout
