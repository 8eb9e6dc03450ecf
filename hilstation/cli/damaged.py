"""The one option that lets a command go on with a damaged capture: --allow-damaged.

Every command that reads a capture's samples refuses one whose data could not all be read (a damaged chunk,
a malformed record, a record cut by the end of the file: log/reader's Damage) with one line and exit code
3 (DamagedCaptureError), unless --allow-damaged accepts the loss; then it says what was skipped on stderr
and goes on with the rest.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hilstation.log.reader import Damage

OPTION = "--allow-damaged"


def add_allow_damaged(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """Add --allow-damaged (args.allow_damaged)."""
    parser.add_argument(
        OPTION,
        action="store_true",
        help="go on with what a damaged capture's readable chunks hold (what was skipped is still said; "
        "without it a damaged capture is refused with exit code 3)",
    )


def say_damage(path: Path | str, damage: Damage | None) -> None:
    """One line on stderr saying what was skipped, when something was (the user allowed it)."""
    if damage is not None and damage.skipped:
        print(f"hilstation: warning: {path}: {damage.describe()} ({OPTION})", file=sys.stderr)
