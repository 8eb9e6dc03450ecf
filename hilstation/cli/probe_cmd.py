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

import numpy as np

from hilstation.device import DeviceSession
from hilstation.device.collect import StreamCollector
from hilstation.durations import format_duration_s, parse_duration_s
from hilstation.protocol import PARAMS_BY_ID, from_bits
from hilstation.protocol.messages import (
    Capability,
    ParamDescribe,
    ParamDescription,
    ParamGet,
    ParamType,
    ParamValue,
    SensorPart,
    StreamStart,
    StreamStop,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", required=True, help="serial port, pty path, socket://HOST:PORT or sim://?OPTIONS")
    parser.add_argument("--duration", default="5s", help="device time to stream (e.g. 5s, 10m) [5s]")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the report")
    parser.set_defaults(run=run)


def _parameters(session: DeviceSession) -> list[dict[str, Any]]:
    out = []
    for index in range(session.info.param_count):
        d = session.request(ParamDescribe(index=index))
        assert isinstance(d, ParamDescription)
        v = session.request(ParamGet(param_id=d.param_id))
        assert isinstance(v, ParamValue)
        ptype = ParamType(d.param_type)
        known = PARAMS_BY_ID.get(d.param_id)
        out.append(
            {
                "id": d.param_id,
                "name": d.name,
                "unit": d.unit,
                "value": from_bits(ptype, v.value_bits),
                "default": from_bits(ptype, d.default_bits),
                "differs_from_flash": bool(v.value_flags & 2),
                "known_to_host": known is not None and known.name == d.name,
            }
        )
    return out


def _summary(session: DeviceSession, c: StreamCollector) -> dict[str, Any]:
    info = session.info
    with c.lock:
        samples = list(c.samples)
        status = c.statuses[-1] if c.statuses else None
    seqs = np.array([s.sample_seq for s in samples], dtype=np.int64)
    gyro = np.array([s.gyro_raw_lsb for s in samples], dtype=np.float64) / info.gyro_lsb_per_dps
    accel = np.array([s.accel_raw_lsb for s in samples], dtype=np.float64) / info.accel_lsb_per_g
    temp = np.array([s.temp_raw_lsb for s in samples], dtype=np.float64) / info.temp_lsb_per_degc
    temp += info.temp_offset_degc
    pitch = np.array([s.pitch_deg for s in samples], dtype=np.float64)
    roll = np.array([s.roll_deg for s in samples], dtype=np.float64)
    span = (samples[-1].device_time_us - samples[0].device_time_us) / 1e6 if len(samples) > 1 else 0.0
    lost = int(np.sum(np.maximum(np.diff(seqs) - 1, 0))) if len(seqs) > 1 else 0
    stats = session.stats
    return {
        "samples": len(samples),
        "device_span_s": span,
        "rate_hz": (len(samples) + lost - 1) / span if span else 0.0,
        "lost_samples": lost,
        "link_errors": stats.errors,
        "lead_in_bytes": stats.lead_in_bytes,
        "device_dropped": None if status is None else status.samples_dropped,
        "gyro_mean_dps": gyro.mean(axis=0).tolist(),
        "gyro_sigma_dps": gyro.std(axis=0).tolist(),
        "accel_mean_g": accel.mean(axis=0).tolist(),
        "accel_sigma_g": accel.std(axis=0).tolist(),
        "temp_degc": [float(temp.min()), float(temp.max())],
        "pitch_deg": [float(pitch.mean()), float(pitch.std())],
        "roll_deg": [float(roll.mean()), float(roll.std())],
    }


def _device(info: Any) -> dict[str, Any]:
    caps = [c.name.lower() for c in Capability if c.name and info.capabilities & c]
    return {
        "board": info.board_name,
        "uid": info.device_uid.hex(),
        "firmware": f"{info.fw_major}.{info.fw_minor}.{info.fw_patch}",
        "protocol": f"{info.proto_major}.{info.proto_minor}",
        "gyro": SensorPart(info.gyro_part).name if info.gyro_part in iter(SensorPart) else str(info.gyro_part),
        "accel": SensorPart(info.accel_part).name if info.accel_part in iter(SensorPart) else str(info.accel_part),
        "sample_rate_hz": 1e6 / info.sample_period_us,
        "schema_hash": f"0x{info.schema_hash:08X}",
        "capabilities": caps,
    }


def run(args: argparse.Namespace) -> int:
    duration_s = parse_duration_s(args.duration)
    collector = StreamCollector()
    started = time.monotonic()
    with DeviceSession(args.port, on_stream=collector) as session:
        params = _parameters(session)
        session.request(StreamStart(streams=3))
        last_progress = [0.0]

        def progress(span_s: float) -> None:
            if not args.json and sys.stderr.isatty() and time.monotonic() - last_progress[0] > 0.5:
                last_progress[0] = time.monotonic()
                print(
                    f"\rstreaming {format_duration_s(span_s)} of {format_duration_s(duration_s)}",
                    end="",
                    file=sys.stderr,
                )

        collector.wait_for_span(session, duration_s, progress)
        session.request(StreamStop(streams=3))
        summary = _summary(session, collector)
        device = _device(session.info)
    wall_s = time.monotonic() - started
    if args.json:
        print(json.dumps({"device": device, "parameters": params, "stream": summary, "wall_s": wall_s}))
        return 0
    if sys.stderr.isatty():
        print("\r", end="", file=sys.stderr)
    _print_report(args.port, device, params, summary, wall_s)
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
    print(f"  temperature degC   {s['temp_degc'][0]:.2f} .. {s['temp_degc'][1]:.2f}")
    print(f"  device pitch deg   mean {s['pitch_deg'][0]:+.3f}  sigma {s['pitch_deg'][1]:.4f}")
    print(f"  device roll  deg   mean {s['roll_deg'][0]:+.3f}  sigma {s['roll_deg'][1]:.4f}")
