"""`hilstation thermal-check`: what the board's thermal compensation leaves on a run it was not fitted on.

  hilstation thermal-check warmup.mcap                        the compensation the board ran in the capture
  hilstation thermal-check warmup.mcap --record cal.json      a record's compensation, on any warm-up
  hilstation thermal-check warmup.mcap --max-left 10 --json   exit 1 when an axis keeps more than 10 %

The capture's still samples go through the board's filter chain with and without the compensation; per axis
the peak-to-peak over 1 degC bins of the die temperature (inside the calibrated range, heating and cooling
apart) without it and with it, and the fraction left (docs/thermal.md). With the board's own parameters the
board's streamed angles are compared with the chain's, so the figures are the board's output.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from hilstation.bench.thermal_check import ThermalCheckRequest, check_lines, thermal_check
from hilstation.cli.damaged import add_allow_damaged, say_damage
from hilstation.cli.progress_line import StepLine

EXIT_LEFT_TOO_MUCH = 1


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("capture", type=Path, help="a still capture while the die temperature moves (.mcap)")
    parser.add_argument("--record", type=Path, help="check this record's compensation [the board's, from the capture]")
    parser.add_argument(
        "--max-left",
        type=float,
        metavar="PERCENT",
        help="exit 1 when a gyro axis keeps more than this %% of its peak-to-peak (the accelerometer: twice it)",
    )
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    add_allow_damaged(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    request = ThermalCheckRequest(args.capture, args.record, allow_damaged=args.allow_damaged)
    line = StepLine("thermal-check")
    try:
        done = thermal_check(request, line)
    finally:
        line.done()
    say_damage(args.capture, done.damage)
    ck = done.check
    worst_gyro = max(a.fraction for a in ck.gyro)
    worst_accel = max(a.fraction for a in ck.accel)
    if args.json:
        figures = {
            name: [
                {"axis": a.axis, "raw_p2p": a.raw_p2p, "compensated_p2p": a.compensated_p2p, "left": a.fraction}
                for a in axes
            ]
            for name, axes in (("gyro_dps", ck.gyro), ("accel_g", ck.accel))
        }
        print(
            json.dumps(
                {
                    "capture": str(done.capture),
                    "source": done.source,
                    "t_ref_degc": done.thermal.t_ref_c,
                    "t_min_degc": done.thermal.t_min_c,
                    "t_max_degc": done.thermal.t_max_c,
                    "bins": ck.bins,
                    "bins_degc": [ck.t_lo_degc, ck.t_hi_degc],
                    "directions": list(ck.directions),
                    "samples": ck.samples,
                    "board_agreement_deg": done.board_agreement_deg,
                    **figures,
                },
                indent=1,
            )
        )
    else:
        print("\n".join(check_lines(done)))
    if args.max_left is not None:
        limit = args.max_left / 100
        if not (worst_gyro <= limit and worst_accel <= 2 * limit) or math.isnan(worst_gyro + worst_accel):
            return EXIT_LEFT_TOO_MUCH
    return 0
