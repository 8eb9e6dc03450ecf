"""`hilstation boards`: every board in the board history, with its last calibration and push and its flags.

  hilstation boards                     one line a board
  hilstation boards --stale 30 --json   flag a last calibration older than 30 days; one JSON object

Flags: "bias-moved" (the gyro bias moved between the last two calibrations by more than their 95 % intervals
allow, on some axis), "stale" (no calibration, or the last older than --stale days). The history: $HILSTATION_DB or
--db, else $XDG_DATA_HOME/hilstation/history.db (docs/history.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import json

from hilstation.cli.history_cmd import add_db_argument, stale_days
from hilstation.history import DEFAULT_STALE_DAYS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_db_argument(parser)
    parser.add_argument(
        "--stale",
        type=stale_days,
        default=DEFAULT_STALE_DAYS,
        metavar="DAYS",
        help=f"flag a last calibration older than DAYS [{DEFAULT_STALE_DAYS:g}]",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hilstation.history.store import open_history  # noqa: PLC0415 (SQLAlchemy: not for --help)

    with open_history(args.db) as history:
        boards = history.boards(stale_days=args.stale)
        url = history.shown_url
    if args.json:
        print(json.dumps({"db": url, "boards": [dataclasses.asdict(b) for b in boards]}, indent=1))
        return 0
    if not boards:
        print(f"{url}: no boards")
        return 0
    print(f"{'uid':32}  {'board':18}  {'last calibrated':20}  {'last pushed':20}  cals  flags")
    for b in boards:
        print(
            f"{b.uid:32}  {b.board_name[:18]:18}  {b.last_calibrated_utc or '-':20}  {b.last_pushed_utc or '-':20}"
            f"  {b.calibrations:4}  {','.join(b.flags) or '-'}"
        )
    return 0
