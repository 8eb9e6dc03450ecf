"""`hilstation tui`: the bench job in the terminal (docs/tui.md).

  hilstation tui --port /dev/ttyACM0
  hilstation tui                                  the simulated paper board
  hilstation tui --pick                           start on the port list

Tabs 1-8: Connect, Live, Capture, Calibrate, Tumble, Tune, Push, Parameters; each tab's keys are in the
footer, every action is in the command palette (ctrl+p); space starts/stops the stream, q quits.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hilstation.cli.outputs import require_file


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", default="sim://?profile=paper", help="port [the simulated paper board]")
    parser.add_argument("--pick", action="store_true", help="start on the port list instead of connecting")
    parser.add_argument("--captures", type=Path, default=Path("captures"), help="where recordings go [captures]")
    parser.add_argument("--root", type=Path, default=Path("calibration"), help="where snapshots live [calibration]")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    require_file(args.captures, "--captures", "recordings go into a directory")
    from hilstation.tui.app import BenchApp  # noqa: PLC0415 (Textual loads only for the TUI)

    BenchApp(None if args.pick else args.port, captures=args.captures, root=args.root).run()
    return 0
