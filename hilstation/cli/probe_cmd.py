"""`hilstation probe`: is the board alive, who is it, what does it run, and how does it look right now.

hilstation probe --port /dev/ttyACM0
hilstation probe --port "sim://?profile=paper&speed=max" --duration 10m
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from hilstation.bench.probe import ProbeRequest, probe
from hilstation.bench.progress import Step
from hilstation.durations import format_duration_s, parse_duration_s


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", required=True, help="serial port, pty path, socket://HOST:PORT or sim://?OPTIONS")
    parser.add_argument("--duration", default="5s", help="device time to stream (e.g. 5s, 10m) [5s]")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the report")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    duration_s = parse_duration_s(args.duration)
    last_progress = [0.0]

    def progress(step: Step) -> None:
        if step.stage != "stream" or args.json or not sys.stderr.isatty():
            return
        if time.monotonic() - last_progress[0] > 0.5:
            last_progress[0] = time.monotonic()
            span = format_duration_s(step.figures["device_s"])
            print(f"\rstreaming {span} of {format_duration_s(duration_s)}", end="", file=sys.stderr)

    done = probe(ProbeRequest(args.port, duration_s), progress)
    if args.json:
        print(
            json.dumps(
                {"device": done.device, "parameters": done.parameters, "stream": done.stream, "wall_s": done.wall_s}
            )
        )
        return 0
    if sys.stderr.isatty():
        print("\r", end="", file=sys.stderr)
    _print_report(args.port, done.device, done.parameters, done.stream, done.wall_s)
    return 0


def _axes(values: list[float], fmt: str) -> str:
    return "  ".join(f"{axis} {v:{fmt}}" for axis, v in zip("xyz", values, strict=True))


def _print_report(
    port: str, device: dict[str, Any], params: list[dict[str, Any]], s: dict[str, Any], wall_s: float
) -> None:
    print(f"{device['board']} on {port}")
    print(
        f"  uid {device['uid']}, firmware {device['firmware']}, protocol {device['protocol']}, "
        f"schema {device['schema_hash']}"
        + ("" if device.get("boot_id") is None else f", boot {device['boot_id']} up {device['uptime_s']:.1f} s")
    )
    print(
        f"  sensors {device['gyro']} + {device['accel']} at {device['sample_rate_hz']:g} Hz; "
        f"{', '.join(device['capabilities'])}"
    )
    print("parameters")
    for p in params:
        value = p["value"]
        shown = f"{value:.6g}" if isinstance(value, float) else str(value)
        marks = " (not saved)" if p["differs_from_flash"] else ""
        print(f"  {p['name']:<20} {shown:>10} {p['unit']}{marks}")
    print(
        f"stream: {s['samples']} samples over {format_duration_s(s['device_span_s'])} of device time "
        f"({s['rate_hz']:.2f} Hz) in {wall_s:.1f} s; {s['lost_samples']} lost, {s['link_errors']} link errors"
        + (
            f" ({s['lead_in_bytes']} bytes of a frame already under way when the port opened: ignored, not an error)"
            if s["lead_in_bytes"]
            else ""
        )
    )
    print(f"  gyro mean  deg/s   {_axes(s['gyro_mean_dps'], '+.4f')}")
    print(f"  gyro sigma deg/s   {_axes(s['gyro_sigma_dps'], '.4f')}")
    print(f"  accel mean g       {_axes(s['accel_mean_g'], '+.4f')}")
    print(f"  accel sigma g      {_axes(s['accel_sigma_g'], '.4f')}")
    if s["temp_degc"] is not None:  # None: the board has no TEMPERATURE capability
        print(f"  temperature degC   {s['temp_degc'][0]:.2f} .. {s['temp_degc'][1]:.2f}")
    print(f"  device pitch deg   mean {s['pitch_deg'][0]:+.3f}  sigma {s['pitch_deg'][1]:.4f}")
    print(f"  device roll  deg   mean {s['roll_deg'][0]:+.3f}  sigma {s['roll_deg'][1]:.4f}")
