#!/usr/bin/env python3
"""The board history's two questions on a lab-sized database: `boards` and `history UID` (issue 36's target:
under 0.3 s on 1,000 boards and 20,000 calibrations), against answering the first from the files alone.

A SQLite history in a temporary folder is filled with N boards of M calibrations each (a real record of the
paper capture, its uid, time and bias varied), and the same last records are written as N record files, the
calibration/<uid>.json a bench keeps today. The baseline, measured in the same run: reading every board's record
file for its last calibration (what `boards` would do without a database). Medians, with the row counts; the
ratio is the baseline's time over `boards`'s (`history UID` has no file-based equal: a file keeps one record).

    .venv/bin/python benchmarks/bench_history.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import sqlalchemy as sa

from benchmarks.timing import median
from hilstation.history import schema
from hilstation.history.store import calibration_columns, open_history

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 0.3


def paper_record(folder: Path) -> dict[str, object]:
    """A real record: the paper capture calibrated."""
    out = folder / "paper.json"
    subprocess.run(
        [sys.executable, "-m", "hilstation", "calibrate", str(ROOT / "sample_logs" / "paper-10min.mcap"), "--out",
         str(out)],
        check=True, capture_output=True,
    )  # fmt: skip
    loaded: dict[str, object] = json.loads(out.read_text())
    return loaded


def fill(url: str, record: dict[str, object], boards: int, per_board: int, files: Path) -> tuple[int, int]:
    """boards x per_board calibrations in one transaction, and each board's last record as a file."""
    base = dict(record)
    provenance = {"hilstation_version": "bench", "host": "bench", "written_utc": "2026-12-25T00:00:00Z"}
    board_rows, cal_rows = [], []
    for b in range(boards):
        uid = f"{b:032x}"
        board_rows.append(
            {"uid": uid, "board_name": "mbed-LPC1768", "first_seen_utc": "2025-01-01T00:00:00Z",
             "last_seen_utc": "2026-12-01T00:00:00Z"}
        )  # fmt: skip
        for k in range(per_board):
            day = 1 + k % 28
            rec = base | {"device_uid": uid, "updated_utc": f"2026-{1 + k % 12:02d}-{day:02d}T{k % 24:02d}:00:00Z"}
            cal_rows.append(
                {"uid": uid, "record_path": f"/bench/{uid}.json", "updated_utc": rec["updated_utc"],
                 "record_json": rec, **calibration_columns(rec), **provenance}
            )  # fmt: skip
        (files / f"{uid}.json").write_text(json.dumps(rec))
    with open_history(url) as h, h.transaction() as conn:
        conn.execute(sa.insert(schema.boards), board_rows)
        conn.execute(sa.insert(schema.calibrations), cal_rows)
    return len(board_rows), len(cal_rows)


def from_files(files: Path) -> int:
    """The baseline: every board's last calibration from its record file."""
    last = {}
    for path in files.glob("*.json"):
        rec = json.loads(path.read_text())
        last[rec["device_uid"]] = rec["updated_utc"]
    return len(last)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="100 boards of 20 calibrations instead of 1,000")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    n_boards = 100 if args.quick else 1000
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        files = folder / "calibration"
        files.mkdir()
        url = f"sqlite:///{folder / 'history.db'}"
        record = paper_record(folder)
        boards, cals = fill(url, record, n_boards, 20, files)
        uid = f"{n_boards // 2:032x}"
        with open_history(url) as h:
            h.boards()  # once first: the page cache holds the database and the files afterwards
            from_files(files)
            t_boards = median(h.boards, args.repeats)
            t_timeline = median(lambda: h.timeline(uid), args.repeats)
            t_files = median(lambda: from_files(files), args.repeats)
            shown = len(h.boards())
            points = len(h.timeline(uid).calibrations)
    print(f"board history (SQLite), {boards:,} boards, {cals:,} calibrations; medians of {args.repeats}")
    print(f"  baseline: each board's last record from its file ({boards:,} files)  {1000 * t_files:8.1f} ms")
    for name, seconds, rows, ratio in (
        ("boards", t_boards, f"{shown:,} boards", f"  ratio {t_files / t_boards:6.2f}x"),
        ("history UID", t_timeline, f"{points:,} calibrations of one board", ""),
    ):
        verdict = "within" if seconds <= TARGET_S else "OVER"
        print(f"  {name:<12} {1000 * seconds:8.1f} ms  {rows}{ratio}  ({verdict} the {TARGET_S:g} s target)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
