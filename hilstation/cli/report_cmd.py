"""`hilstation report`: one self-contained HTML page per board, for a lab notebook.

  hilstation report calibration/<uid>.json -o report.html                      what the record holds
  hilstation report calibration/<uid>.json --capture run.mcap -o report.html   with every figure of the run
  hilstation report R.json --capture run.mcap -o report.html --figures figs    and the PNG/SVG files kept
  hilstation report R.json --capture tumble.mcap --tumble -o report.html       a multi-position capture

The page holds the device, the capture, every figure (the Allan deviations with their read-off points, the
paper's figures 4-6, the tuned chain's frequency response), the calibration tables with units and 95%
intervals, the thermal calibration with its figures (when the record has one: `calibrate --thermal`), the
tuning result, the parameters and the push history (snapshots/<uid>/push-log.jsonl under --root, by default
the record's folder).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from hilstation.bench.report import ReportRequest, gather
from hilstation.cli.damaged import add_allow_damaged, say_damage
from hilstation.cli.outputs import write_text
from hilstation.cli.progress_line import StepLine
from hilstation.errors import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("record", type=Path, help="the board's calibration record (.json)")
    parser.add_argument("--capture", type=Path, help="a stationary capture (.mcap) for the figures")
    parser.add_argument(
        "--tumble", action="store_true", help="the capture is a multi-position run (calibrate --tumble)"
    )
    parser.add_argument("-o", "--out", type=Path, required=True, help="the page (.html; - for standard output)")
    parser.add_argument("--root", type=Path, help="where snapshots/<uid>/push-log.jsonl is [the record's folder]")
    parser.add_argument("--up", default="+z", help="the axis that pointed up in the capture [+z]")
    parser.add_argument("--figures", type=Path, help="also keep the figures (PNG and SVG) in this folder")
    add_allow_damaged(parser)
    parser.add_argument("--progress", action="store_true", help="progress on stderr even when it is not a terminal")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hilstation.plots.response import dense_frequencies_hz  # noqa: PLC0415 (Qt loads only when used)
    from hilstation.report.figures import render, render_thermal  # noqa: PLC0415
    from hilstation.report.page import page  # noqa: PLC0415

    if args.tumble and args.capture is None:
        raise UsageError("--tumble says what the --capture is: give the tumble capture with --capture")
    line = StepLine("report", always=args.progress)
    try:
        request = ReportRequest(
            args.record, args.capture, args.root, args.up, args.tumble, allow_damaged=args.allow_damaged
        )
        data = gather(request, dense_frequencies_hz(), line)
        with tempfile.TemporaryDirectory(prefix="hilstation-report-") as tmp:
            folder = Path(tmp) if args.figures is None else args.figures
            figures = render(data, folder)
            thermal = render_thermal(data, folder)
            text = page(data, figures, thermal)
            if args.figures is not None:
                folder.mkdir(parents=True, exist_ok=True)
    finally:
        line.done()
    write_text(args.out, text)
    if data.run is not None:
        say_damage(args.capture, data.run.damage)
    if str(args.out) != "-":
        kept = f"; figures in {args.figures}" if args.figures is not None else ""
        count = len(figures) + len(thermal)
        print(
            f"report written to {args.out} ({len(text.encode()) / 1e6:.2f} MB, {count} figures){kept}",
            file=sys.stderr,
        )
    return 0
