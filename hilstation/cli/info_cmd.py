"""`hilstation info`: what a capture file holds.

hilstation info run.mcap
hilstation info run.mcap --json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from hilstation.durations import format_duration_s
from hilstation.log.summary import capture_info
from hilstation.protocol import PARAMS_BY_NAME


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="a capture (.mcap)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    info = capture_info(args.file)
    if args.json:
        print(json.dumps(info, indent=1))
        return 0
    d, cap = info["device"], info["capture"]
    print(f"{info['file']}")
    if info["truncated"]:
        print(f"  NOTE: {info['truncated']}")
    label = f" '{cap['label']}'" if cap.get("label") else ""
    print(f"  capture{label}: started {cap.get('started_utc', '?')} on {cap.get('port', '?')}")
    if cap.get("notes"):
        print(f"  notes: {cap['notes']}")
    if info["source"]:
        src = info["source"]
        files = ", ".join(
            f"{f.get('path', '?')} ({f.get('rows', '?')} rows, sha256 {str(f.get('sha256', '?'))[:12]})"
            for f in src.get("files", [])
            if isinstance(f, dict)
        )
        topic = f", topic {src['topic']}" if src.get("topic") else ""
        print(f"  imported ({src.get('format', '?')}{topic}, preset {src.get('preset', '?')}) from {files}")
        print(f"  timing: {src.get('timing', '?')}")
    print(
        f"  device: {d['board_name']} uid {d['device_uid']}, firmware {d['fw_major']}.{d['fw_minor']}.{d['fw_patch']}, "
        f"protocol {d['proto_major']}.{d['proto_minor']}"
    )
    print(f"  scales: gyro {d['gyro_lsb_per_dps']} LSB/(deg/s), accel {d['accel_lsb_per_g']} LSB/g")
    print(
        f"  duration {format_duration_s(info['duration_s'])} ({info['duration_s']:.2f} s of device time), "
        f"{info['samples']} samples at {info['rate_hz']:.3f} Hz"
    )
    summary = info["summary"] if isinstance(info["summary"], dict) else {}
    at_end = summary.get("lost_at_end")
    at_end = at_end if isinstance(at_end, int) and not isinstance(at_end, bool) and at_end > 0 else 0
    tail = f" and {at_end} at the end of the run, never received" if at_end else ""
    print(
        f"  lost {info['lost_samples']} samples in {info['gaps']} gaps (largest {info['largest_gap']}){tail}; "
        f"{len(info['outages'])} outages; {info['restarts']} device restarts"
    )
    reason = summary.get("reason")
    print(f"  ended: {reason}" if isinstance(reason, str) else "  ended: unknown (no summary: it did not finish)")
    for o in info["outages"]:
        print(f"    outage {o['outage_s']:.2f} s (back on {o['port']})")
    print("  parameters at start:")
    for name, value in info["parameters"].items():
        shown = f"{value:.6g}" if isinstance(value, float) else str(value)
        spec = PARAMS_BY_NAME.get(name)  # a parameter this host does not know: its unit is not known either
        print(f"    {name:<20} {shown:>10} {spec.unit if spec else '(unit unknown)'}")
    print("  channels:")
    for topic, count in sorted(info["channels"].items()):
        print(f"    {topic:<16} {count} messages")
    return 0
