"""`hilstation history`: one board's timeline from the board history, or the history rebuilt from files.

  hilstation history c2d34cdf0d5e90dc76b8cf08021df811          calibrations, pushes, captures in time order
  hilstation history c2d34cdf0d5e90dc76b8cf08021df811 --json   the same as one JSON object
  hilstation history --rebuild lab/                            scan a folder's captures, records and push logs

The history is $HILSTATION_DB or --db (sqlite:///path or postgresql://user@host/db), else the SQLite file
$XDG_DATA_HOME/hilstation/history.db (docs/history.md). A calibration marked "moved" on an axis: its gyro bias
differs from the previous calibration's by more than the two 95 % intervals allow, |b2-b1| > sqrt(h1^2+h2^2).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hilstation.errors import UsageError
from hilstation.history import DEFAULT_STALE_DAYS

if TYPE_CHECKING:
    from hilstation.history.queries import Timeline


def add_db_argument(parser: argparse.ArgumentParser) -> None:
    """--db URL, shared by `boards` and `history`."""
    parser.add_argument(
        "--db",
        metavar="URL",
        help="the history database: sqlite:///PATH or postgresql://USER@HOST/DB (credentials from PGPASSFILE or a"
        " service file) [$HILSTATION_DB, else $XDG_DATA_HOME/hilstation/history.db]",
    )


def stale_days(text: str) -> float:
    """--stale DAYS: a positive number of days."""
    try:
        days = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of days: {text!r}") from None
    if not days > 0:
        raise argparse.ArgumentTypeError(f"must be more than 0 days: {text!r}")
    return days


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("uid", nargs="?", help="the board's device uid")
    parser.add_argument("--rebuild", type=Path, metavar="DIR", help="scan DIR for captures, records and push logs")
    add_db_argument(parser)
    parser.add_argument(
        "--stale", type=stale_days, default=DEFAULT_STALE_DAYS, metavar="DAYS", help="flag a last calibration older"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hilstation.history.store import open_history  # noqa: PLC0415 (SQLAlchemy: not for --help)

    if (args.uid is None) == (args.rebuild is None):
        raise UsageError("history needs a board's UID or --rebuild DIR (one of them)")
    with open_history(args.db) as history:
        if args.rebuild is not None:
            counts = history.rebuild(args.rebuild)
            if args.json:
                print(json.dumps(dataclasses.asdict(counts) | {"db": history.shown_url}, indent=1))
            else:
                print(
                    f"{history.shown_url}: {counts.captures} captures, {counts.calibrations} calibrations,"
                    f" {counts.pushes} pushes added from {args.rebuild}"
                )
                for line in counts.skipped:
                    print(f"  skipped {line}")
            return 0
        timeline = history.timeline(args.uid, stale_days=args.stale)
    if args.json:
        print(json.dumps(dataclasses.asdict(timeline), indent=1))
    else:
        _print(timeline)
    return 0


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def _axes(values: tuple[Any, ...], spec: str) -> str:
    return " ".join(_fmt(v, spec) for v in values)


def _print(t: Timeline) -> None:
    b = t.board
    flags = f"  FLAGS: {', '.join(b.flags)}" if b.flags else ""
    print(f"{b.uid} {b.board_name} (seen {b.first_seen_utc} to {b.last_seen_utc}){flags}")
    print(f"calibrations: {len(t.calibrations)}")
    for c in t.calibrations:
        bias = " ".join(
            f"{a} {_fmt(v, '+.5f')}±{_fmt(h, '.5f')}"
            for a, v, h in zip("xyz", c.bias_dps, c.bias_ci95_dps, strict=True)
        )
        moved = [a for a, m in zip("xyz", c.moved, strict=True) if m]
        mark = f"  MOVED {''.join(moved)}" if moved else ""
        print(f"  {c.updated_utc}  bias dps {bias}{mark}")
        arw, bi = _axes(c.arw_deg_per_sqrt_h, ".3f"), _axes(c.bias_instability_deg_per_h, ".2f")
        print(f"    ARW deg/sqrt(h) {arw}  BI deg/h {bi}  RRW deg/h/sqrt(h) {_axes(c.rrw_deg_per_h_per_sqrt_h, '.2f')}")
        temp = "" if c.temp_mean_degc is None else f"  temp degC {c.temp_min_degc:.1f}-{c.temp_max_degc:.1f}"
        print(f"    accel offset g {_axes(c.accel_offset_g, '+.4f')}{temp}  {c.record_path}")
    print(f"pushes: {len(t.pushes)}")
    for p in t.pushes:
        print(f"  {p.pushed_utc}  {p.outcome}{' (saved)' if p.saved else ''}")
    print(f"captures: {len(t.captures)}")
    for k in t.captures:
        span = _fmt(k.device_span_s, ".0f")
        print(f"  {k.started_utc or '?'}  {span} s, {k.samples} samples, {k.lost_samples} lost  {k.path}")
