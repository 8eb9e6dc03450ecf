"""`hilstation info`: what a capture file holds.

hilstation info run.mcap
hilstation info run.mcap --json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from hilstation.durations import format_duration_s
from hilstation.log import layout
from hilstation.log.reader import Capture, load_capture


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="a capture (.mcap)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(run=run)


def summarise(c: Capture) -> dict[str, Any]:
    """Everything `info` prints, as plain data."""
    s = c.samples
    n = int(s.size)
    span_s = c.device_span_s
    lost = c.lost_before
    period = c.sample_period_s
    outages = [e for e in c.events if e.get("kind") == "outage_end"]
    params = {k: v for k, v in c.parameters.items() if not k.startswith("_")}
    return {
        "file": str(c.path),
        "capture": c.meta(layout.META_CAPTURE),
        "source": c.meta(layout.META_SOURCE) or None,
        "device": {
            k: c.device.get(k)
            for k in (
                "board_name",
                "device_uid",
                "fw_major",
                "fw_minor",
                "fw_patch",
                "proto_major",
                "proto_minor",
                "gyro_part",
                "accel_part",
                "sample_period_us",
                "gyro_lsb_per_dps",
                "accel_lsb_per_g",
                "capabilities",
            )
        },
        "samples": n,
        "duration_s": span_s + period if n else 0.0,
        "rate_hz": (n + int(lost.sum()) - 1) / span_s if span_s else 0.0,
        "lost_samples": int(lost.sum()),
        "gaps": int(np.count_nonzero(lost)),
        "largest_gap": int(lost.max()) if n else 0,
        "outages": [{"outage_s": e.get("outage_s"), "port": e.get("port")} for e in outages],
        "restarts": sum(1 for e in c.events if e.get("kind") == "device_restart"),
        "parameters": params,
        "channels": c.channels,
        "summary": c.meta(layout.META_SUMMARY) or None,
        "truncated": c.truncated,
    }


def run(args: argparse.Namespace) -> int:
    info = summarise(load_capture(args.file))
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
        files = ", ".join(f"{f['path']} ({f['rows']} rows, sha256 {f['sha256'][:12]})" for f in src.get("files", []))
        print(f"  imported ({src.get('format', '?')}, preset {src.get('preset', '?')}) from {files}")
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
        print(f"    {name:<20} {value:.6g}" if isinstance(value, float) else f"    {name:<20} {value}")
    print("  channels:")
    for topic, count in sorted(info["channels"].items()):
        print(f"    {topic:<16} {count} messages")
    return 0
