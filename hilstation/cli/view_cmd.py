"""`hilstation view`: browse a whole capture in a window (pyqtgraph).

  hilstation view run.mcap
  hilstation view run.mcap --select 600:1800      the Allan deviation of 600 s to 1800 s to start with

Gyro, accelerometer, the board's pitch/roll and the die temperature on the sample clock, every sample (an hour is
360,000 points a trace, downsampled to the screen's columns and clipped to the view, so zooming stays smooth);
the capture's gaps, outages, restarts and parameter changes marked; drag the shaded region (it is linked across
the plots) and the bottom plot shows the gyro's Allan deviation of that span. Needs a graphical display.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hilstation.bench.view import load_view
from hilstation.cli.damaged import add_allow_damaged, say_damage
from hilstation.durations import parse_duration_s


def _span(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a span START:END in seconds: {text!r}") from None
    return a, b


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("capture", type=Path, help="a capture (.mcap)")
    parser.add_argument("--select", type=_span, help="the span selected at the start, START:END in s")
    parser.add_argument("--duration", type=parse_duration_s, help="close the window after this long")
    parser.add_argument("--picture", type=Path, help="save the window as PNG when it closes")
    add_allow_damaged(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hilstation.plots.display import require_display  # noqa: PLC0415 (no Qt before it is needed)

    require_display("the viewer")
    view = load_view(args.capture, allow_damaged=args.allow_damaged)
    say_damage(args.capture, view.damage)
    from hilstation.plots.viewer import run_viewer  # noqa: PLC0415

    run_viewer(view, duration_s=args.duration, picture=args.picture, select_s=args.select)
    return 0
