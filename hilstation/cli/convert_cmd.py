"""`hilstation convert`: a capture for the tools users already have.

  hilstation convert run.mcap --to ros2 -o run_bag                 a ROS 2 bag directory, /imu/data
  hilstation convert run.mcap --to ros1 -o run.bag --calibrated    for Kalibr, allan_variance_ros, imu_utils
  hilstation convert run.mcap --to parquet -o run.parquet          pandas: pd.read_parquet("run.parquet")
  hilstation convert run.mcap --to csv -o run.csv                  pandas: pd.read_csv("run.csv", comment="#")

Every format holds sensor_msgs/Imu's content in SI units (rad/s, m/s^2), stamped on the device's clock.
--calibrated subtracts the record's gyro bias and accelerometer offsets; the record's noise gives the
covariances either way (REP-145: zeros where unknown). The bags need `pip install 'hilstation[ros]'`,
Parquet `pip install 'hilstation[parquet]'`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hilstation.bench.convert import FORMATS, ConvertRequest, convert
from hilstation.cli.damaged import add_allow_damaged, say_damage
from hilstation.cli.progress_line import StepLine


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("capture", type=Path, help="a capture (.mcap)")
    parser.add_argument(
        "--to", required=True, choices=list(FORMATS), help="; ".join(f"{k}: {v}" for k, v in FORMATS.items())
    )
    parser.add_argument("-o", "--out", type=Path, required=True, help="output file (a directory for ros2)")
    parser.add_argument("--topic", default="/imu/data", help="the bags' IMU topic [/imu/data]")
    parser.add_argument(
        "--temp-topic", default="/imu/temperature", help="the bags' temperature topic [/imu/temperature]"
    )
    parser.add_argument("--frame-id", default="imu_link", help="header.frame_id [imu_link]")
    parser.add_argument("--record", type=Path, help="calibration record [calibration/<uid>.json if it exists]")
    parser.add_argument(
        "--calibrated", action="store_true", help="subtract the record's gyro bias and accelerometer offsets"
    )
    parser.add_argument("--no-orientation", action="store_true", help="no orientation (REP-145: covariance[0] = -1)")
    parser.add_argument("--force", action="store_true", help="replace an existing output")
    add_allow_damaged(parser)
    parser.add_argument("--progress", action="store_true", help="progress on stderr even when it is not a terminal")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    request = ConvertRequest(
        capture=args.capture,
        to=args.to,
        out=args.out,
        topic=args.topic,
        temp_topic=args.temp_topic,
        frame_id=args.frame_id,
        record=args.record,
        calibrated=args.calibrated,
        orientation=not args.no_orientation,
        force=args.force,
        allow_damaged=args.allow_damaged,
    )
    line = StepLine("convert", always=args.progress)
    try:
        result = convert(request, line)
    finally:
        line.done()
    say_damage(args.capture, result.damage)
    cal = "calibration applied" if result.about["calibration_applied"] else "calibration not applied"
    held = (
        f"{result.messages} messages ({result.rows} samples on {args.topic} and on {args.temp_topic})"
        if result.messages
        else f"{result.rows} rows"
    )
    print(
        f"{result.out}: {held}, {result.bytes_written / 1e6:.1f} MB in {result.seconds:.1f} s ({args.to}, {cal})",
        file=sys.stderr,
    )
    return 0
