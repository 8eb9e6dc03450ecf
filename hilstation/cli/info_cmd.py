"""`hilstation info`: what a capture file holds.

hilstation info run.mcap
hilstation info run.mcap --json

Every chunk is checked against its CRC (an hour in about 35 ms), and the data and summary sections against
theirs. A file some of whose data cannot be read is described from what was read ("DAMAGED: ..." first; in
--json "skipped" says it and "damage" counts it) and exits 3 (--allow-damaged: 0).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from hilstation.cli.damaged import add_allow_damaged
from hilstation.durations import format_duration_s
from hilstation.log.reader import DamagedCaptureError
from hilstation.log.summary import capture_info
from hilstation.protocol import PARAMS_BY_NAME


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="a capture (.mcap)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_allow_damaged(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    info = capture_info(args.file)
    if args.json:
        print(json.dumps(info, indent=1))
    else:
        _print(info)
    if info["skipped"] and not args.allow_damaged:
        sys.stdout.flush()
        raise DamagedCaptureError(f"{info['file']} is damaged: {info['skipped']} (--allow-damaged: exit 0)")
    return 0


def _print(info: dict[str, Any]) -> None:
    d, cap = info["device"], info["capture"]
    print(f"{info['file']}")
    if info["skipped"]:
        print(f"  DAMAGED: {info['skipped']}; the figures below are of what was read")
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
    since = " (when it was recorded; the file was damaged since)" if info["skipped"] else ""
    unknown = "  ended: unknown (no summary: it did not finish)"
    print(f"  ended: {reason}{since}" if isinstance(reason, str) else unknown)
    if isinstance(summary.get("fault"), str):  # a stream fault: what the board sent that ended the capture
        print(f"    {summary['fault']}")
    for o in info["outages"]:
        print(f"    outage {_outage(o)} (back on {o['port']})")
    _print_thermal(info)
    print("  parameters at start:")
    for name, value in info["parameters"].items():
        shown = f"{value:.6g}" if isinstance(value, float) else str(value)
        spec = PARAMS_BY_NAME.get(name)  # a parameter this host does not know: its unit is not known either
        print(f"    {name:<20} {shown:>10} {spec.unit if spec else '(unit unknown)'}")
    print("  channels:")
    for topic, count in sorted(info["channels"].items()):
        print(f"    {topic:<16} {count} messages")


INFO_RANGE_CHANGES = 6  # exits from and returns to the thermal calibration's range listed (all in --json)


def _print_thermal(info: dict[str, Any]) -> None:
    """The thermal compensation in force at the start and what the board said of its range (THERMAL_CLIPPED)."""
    params, thermal = info["parameters"], info.get("thermal") or {}
    if params.get("thermal_enable"):
        ref, lo, hi = (params.get(f"thermal_{k}_c") for k in ("t_ref", "t_min", "t_max"))
        if all(isinstance(v, int | float) for v in (ref, lo, hi)):
            print(f"  thermal compensation: on, about {ref:.2f} degC, calibrated over {lo:.2f} .. {hi:.2f} degC")
        else:
            print("  thermal compensation: on (its range not in the capture's parameters)")
    out = thermal.get("out_of_cal_samples")
    if out:
        print(f"  OUTSIDE THE THERMAL CALIBRATION: {out} samples (THERMAL_CLIPPED: compensated as at the range's end)")
    changes = thermal.get("range_changes", [])
    for change in changes[:INFO_RANGE_CHANGES]:
        where = "left the calibrated range" if change["outside"] else "came back into the calibrated range"
        print(f"    sample {change['sample_seq']}: {where} at {change['temp_c']:.2f} degC")
    if len(changes) > INFO_RANGE_CHANGES:
        print(f"    ... and {len(changes) - INFO_RANGE_CHANGES} more exits and returns (--json lists them all)")


def _outage(o: dict[str, Any]) -> str:
    """An outage in device time, as every other figure; the host's wall time only where the board's is unknown."""
    wall = o.get("outage_s")
    wall_text = f"{wall:.2f} s of host wall time" if isinstance(wall, int | float) else "of unknown length"
    if isinstance(o.get("device_s"), int | float):
        return f"{o['device_s']:.2f} s of device time ({wall_text})"
    return f"{wall_text} (its device time unknown: no gap follows it, or the board restarted)"
