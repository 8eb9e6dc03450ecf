"""`hilstation push`: the parameters of a calibration record onto the board, proven and (optionally) saved.

  hilstation push --port /dev/ttyACM0                      the board's record, calibration/<uid>.json
  hilstation push --port P run-tuned.json --save --reboot   persist, reboot, read back after the reboot
  hilstation push --port P --dry-run                       show the diff, write nothing
  hilstation push --port P --rollback [SNAPSHOT]           restore the values from before the last push, saved
  hilstation push --port P --rollback --no-save            restore them live only (flash keeps what it holds)

Order: the record is checked against the schema (names, types, ranges) before the port is opened; the
board's current values are read and written as a rollback point; the diff is shown; only what differs is
sent, in one transaction committed with the CRC of the set; every value is read back and compared bit for
bit; the stream is watched until samples carry the new parameter generation. With --save the board writes
its flash (two slots), with --reboot it restarts and is read back again. A rollback saves (as the TUI's b
does: a rollback that a power cycle undoes is no rollback) unless --no-save; every push ends with a line
saying what the board's flash holds, as read back. On any failure the board is left on (or put back to) its
previous parameters and the message says what happened.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hilstation.bench.progress import Step
from hilstation.bench.push import LATEST, PushRequest, push
from hilstation.errors import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", required=True, help="serial port, pty path, socket://HOST:PORT or sim://?OPTIONS")
    parser.add_argument("record", nargs="?", type=Path, help="calibration record [calibration/<board uid>.json]")
    parser.add_argument(
        "--save", action="store_true", help="persist to the board's flash after the push (a --rollback always does)"
    )
    parser.add_argument(
        "--no-save", action="store_true", help="with --rollback: restore the live values only, leave the flash as is"
    )
    parser.add_argument("--reboot", action="store_true", help="with --save: reboot the board and read back again")
    parser.add_argument("--dry-run", action="store_true", help="show the diff against the board and stop")
    parser.add_argument(
        "--rollback",
        nargs="?",
        const=LATEST,
        metavar="SNAPSHOT",
        help="restore a snapshot (default: the one taken before the last push)",
    )
    parser.add_argument("--root", type=Path, default=Path("calibration"), help="where snapshots live [calibration]")
    parser.add_argument("--any-board", action="store_true", help="allow a record or snapshot of another board")
    parser.set_defaults(run=run)


def _print_lasting(step: Step) -> None:
    if step.lasting:
        print(step.message, flush=True)


def _save(args: argparse.Namespace) -> bool:
    """--save, or a rollback without --no-save."""
    if args.no_save and (args.save or args.reboot):
        raise UsageError(f"--no-save contradicts {'--save' if args.save else '--reboot'}")
    if args.no_save and args.rollback is None:
        raise UsageError("--no-save is for --rollback (a push saves only with --save)")
    return bool(args.save or (args.rollback is not None and not args.no_save and not args.dry_run))


def run(args: argparse.Namespace) -> int:
    request = PushRequest(
        port=args.port,
        record=args.record,
        rollback=args.rollback,
        save=_save(args),
        reboot=args.reboot,
        dry_run=args.dry_run,
        root=args.root,
        any_board=args.any_board,
    )
    push(request, _print_lasting)
    return 0
