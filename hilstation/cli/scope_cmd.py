"""`hilstation scope`: a live window on a board's stream (pyqtgraph).

  hilstation scope --port /dev/ttyACM0
  hilstation scope --port "sim://?profile=paper"
  hilstation scope --port sim:// --duration 30s      close after 30 s and print what was shown

Gyro (deg/s), accelerometer (g) and pitch/roll, the board's own beside the host chain's on the same raw counts
with the board's parameters, the last 10 s scrolling. Every sample received is plotted; the status line counts
received, plotted and display-skipped samples, the stream's loss and link errors, and the redraw rate. Space
pauses, A autoscales, the mouse zooms. Needs a graphical display.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hilstation.bench.scope import READY, ScopeFeed
from hilstation.durations import parse_duration_s


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", required=True, help="serial port, sim:// URL or tcp://host:port")
    parser.add_argument("--duration", type=parse_duration_s, help="close the window after this long (30s, 5m)")
    parser.add_argument("--picture", type=Path, help="save the window as PNG when it closes")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hilstation.plots.display import require_display  # noqa: PLC0415 (no Qt before it is needed)

    require_display("the scope")
    from hilstation.plots.scope import run_scope  # noqa: PLC0415

    feed = ScopeFeed(args.port)
    try:
        feed.open()
        result = run_scope(
            feed, duration_s=args.duration, picture=args.picture, on_ready=lambda: print(READY, flush=True)
        )
    finally:
        feed.close()
    c = result.counts
    print(
        f"scope: {c.received:,} samples received, {result.plotted:,} plotted, {c.skipped:,} skipped by the display; "
        f"{result.frames} frames in {result.seconds:.1f} s ({result.frames_per_s:.1f} frames/s); lost {c.lost} in "
        f"{c.gaps} gaps, {c.restarts} restarts, {c.link_errors} link errors",
        file=sys.stderr,
    )
    return 0
