"""Output paths on the command line: `-` means standard output, as everywhere on Unix.

A text output (an export, the calibration record, Kalibr's yaml, the simulator's counters) can go to
stdout; the command then keeps stdout for it alone and prints its report on stderr. A file that must be a
file (a capture with its index and per-second fsync, a PNG, a directory, a record that is updated in
place) refuses `-` with one line instead of creating a file named "-".
"""

from __future__ import annotations

import sys
from pathlib import Path

from hilstation.errors import UsageError
from hilstation.records.store import write_text_atomic

STDOUT = "-"


def is_stdout(path: Path | str | None) -> bool:
    """True when the user asked for standard output (`-`)."""
    return path is not None and str(path) == STDOUT


def require_file(path: Path | str | None, option: str, what: str) -> None:
    """Refuse `-` for an output that must be a file; `what` says why, e.g. "a capture is written with an index"."""
    if is_stdout(path):
        raise UsageError(f"{option} -: {what}; give a file name")


def write_text(path: Path, text: str) -> None:
    """Write text to path atomically, or to stdout for `-`."""
    if is_stdout(path):
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    write_text_atomic(path, text)
