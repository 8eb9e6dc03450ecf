"""`hilstation tui`: the terminal UI at the bench.

  hilstation tui --port /dev/ttyACM0
  hilstation tui                                  the simulated paper board

space starts/stops the stream, r starts/stops recording into captures/<uid>-<UTC>.mcap, p reads the
parameters again, q quits.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hilstation.cli.outputs import require_file


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", default="sim://?profile=paper", help="port [the simulated paper board]")
    parser.add_argument("--captures", type=Path, default=Path("captures"), help="where r records [captures]")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    require_file(args.captures, "--captures", "recordings go into a directory")
    from hilstation.tui.app import BenchApp  # noqa: PLC0415 (Textual loads only for the TUI)

    BenchApp(args.port, captures=args.captures).run()
    return 0
