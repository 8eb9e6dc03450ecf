"""`hilstation import`: turn another tool's log into a hilstation capture.

  hilstation import unmoved-10min.csv --preset mpu6050 --out mpu.mcap
  hilstation import xsens_acc.txt xsens_gyro.txt --preset xsens-imutk --out xsens.mcap
  hilstation import run_bag/ --preset mpu6050 --topic /imu/data --out run.mcap     (ROS 2; ROS 1 .bag alike)

Bags (sensor_msgs/Imu in rad/s and m/s^2, read with rosbags) are turned back into counts at the preset's
scales (or the scale options): exactly, for a driver that computed them from counts at those scales;
otherwise refused unless --quantize. A sensor_msgs/Temperature topic gives the temperature.

CSV files need a header naming gyro_x/y/z and acc_x/y/z (or accel_...) columns of integer counts, and
optionally temp... and t... columns. Samples are taken as uniformly spaced at N/duration of the time
column (or --rate). The capture keeps the counts, the source's own time of each row (as the samples'
log_time: its logger's receive time), and records where they came from and how they were converted
(`hilstation info` shows it). The same input gives the same file, byte for byte; `started_utc` is the
time of the import, or SOURCE_DATE_EPOCH when that is set (reproducible builds).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import math
import os
import time
from pathlib import Path

import numpy as np

from hilstation.bench.progress import ProgressFn, Step, ignore_progress
from hilstation.cli.outputs import require_file
from hilstation.cli.progress_line import StepLine
from hilstation.errors import UsageError
from hilstation.log import layout
from hilstation.log.bag_import import is_bag, read_bag
from hilstation.log.importers import PRESETS, ColumnMap, ImportedData, read_csv, read_imutk_pair
from hilstation.log.writer import CaptureWriter


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "sources",
        nargs="+",
        type=Path,
        help="a CSV file; an accelerometer and a gyro t-x-y-z file; or a ROS 2 bag (directory or .mcap) or ROS 1 bag",
    )
    parser.add_argument("--out", required=True, type=Path, help="capture file to write (.mcap)")
    parser.add_argument("--preset", required=True, choices=sorted(PRESETS), help="scales of the recording")
    parser.add_argument("--rate", type=float, help="sample rate in Hz (default: N/duration of the time column)")
    parser.add_argument(
        "--map",
        action="append",
        default=[],
        metavar="WHAT=COLUMNS",
        help="name the columns: gyro=gx,gy,gz accel=ax,ay,az temp=t_raw time=t (default: by name)",
    )
    parser.add_argument(
        "--scale",
        action="append",
        default=[],
        metavar="COLUMN=FACTOR",
        help="counts per unit of a column whose values are not counts (e.g. gx=131 for deg/s)",
    )
    parser.add_argument("--gyro-lsb-per-dps", type=float, help="gyro scale (overrides the preset)")
    parser.add_argument("--accel-lsb-per-g", type=float, help="accelerometer scale (overrides the preset)")
    parser.add_argument("--temp-lsb-per-degc", type=float, help="temperature scale (overrides the preset)")
    parser.add_argument("--temp-offset-degc", type=float, help="temperature at 0 counts (overrides the preset)")
    parser.add_argument("--topic", help="a bag's sensor_msgs/Imu topic [the only one]")
    parser.add_argument("--temp-topic", help="a bag's sensor_msgs/Temperature topic [the only one, if any]")
    parser.add_argument(
        "--quantize", action="store_true", help="round a bag's values to whole counts at the scales (else refused)"
    )
    parser.add_argument("--label", default="", help="a short name stored in the file")
    parser.add_argument("--force", action="store_true", help="replace --out if it exists")
    parser.add_argument("--progress", action="store_true", help="progress on stderr even when it is not a terminal")
    parser.set_defaults(run=run)


def _pairs(items: list[str], what: str) -> dict[str, str]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise UsageError(f"{what} wants NAME=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def _columns(args: argparse.Namespace) -> ColumnMap:
    mapping = _pairs(args.map, "--map")
    unknown = set(mapping) - {"gyro", "accel", "temp", "time"}
    if unknown:
        raise UsageError(f"--map knows gyro, accel, temp and time, not {', '.join(sorted(unknown))}")
    triples: dict[str, tuple[str, str, str]] = {}
    for key in ("gyro", "accel"):
        if key in mapping:
            cols = tuple(c.strip() for c in mapping[key].split(","))
            if len(cols) != 3:
                raise UsageError(f"--map {key}= wants three columns x,y,z, got {mapping[key]!r}")
            triples[key] = (cols[0], cols[1], cols[2])
    try:
        scales = {k: float(v) for k, v in _pairs(args.scale, "--scale").items()}
    except ValueError as exc:
        raise UsageError(f"--scale wants COLUMN=NUMBER ({exc})") from exc
    return ColumnMap(
        gyro=triples.get("gyro"),
        accel=triples.get("accel"),
        temp=mapping.get("temp"),
        time=mapping.get("time"),
        counts_per_unit=scales,
    )


def _read(args: argparse.Namespace) -> ImportedData:
    preset = PRESETS[args.preset]
    overrides = {
        k: getattr(args, k)
        for k in ("gyro_lsb_per_dps", "accel_lsb_per_g", "temp_lsb_per_degc", "temp_offset_degc")
        if getattr(args, k) is not None
    }
    for key, value in overrides.items():
        positive = key != "temp_offset_degc"  # an offset may be any finite number; a scale is above 0
        if not math.isfinite(value) or (positive and value <= 0):
            flag = "--" + key.replace("_", "-")
            raise UsageError(f"{flag} {value:g} is not {'a scale above 0' if positive else 'a finite number'}")
    if overrides:
        preset = dataclasses.replace(preset, **overrides)
    if len(args.sources) == 1 and is_bag(args.sources[0]):
        return read_bag(
            args.sources[0],
            preset,
            topic=args.topic,
            temp_topic=args.temp_topic,
            rate_hz=args.rate,
            quantize=args.quantize,
        )
    if len(args.sources) == 1:
        return read_csv(args.sources[0], preset, rate_hz=args.rate, columns=_columns(args))
    if len(args.sources) == 2:
        return read_imutk_pair(args.sources[0], args.sources[1], preset, rate_hz=args.rate)
    raise UsageError("give one CSV file, or an accelerometer file and a gyro file")


def _import_time_utc() -> str:
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    try:
        when = time.gmtime(int(epoch)) if epoch else time.gmtime()
    except ValueError:
        raise UsageError(f"SOURCE_DATE_EPOCH must be whole seconds since 1970, got {epoch!r}") from None
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", when)


def write_import(
    data: ImportedData, out: Path, *, label: str, overwrite: bool, progress: ProgressFn = ignore_progress
) -> int:
    n = int(data.gyro_raw_lsb.shape[0])
    uid = hashlib.sha256("".join(f["sha256"] for f in data.source["files"]).encode()).digest()[:16]
    # flushed by volume only: the file depends on its input alone (the source stays where it was)
    with CaptureWriter(out, overwrite=overwrite, flush_interval_s=None) as w:
        w.metadata(
            layout.META_CAPTURE,
            {
                "format_version": layout.FORMAT_VERSION,
                "started_utc": _import_time_utc(),
                "port": "import",
                "label": label,
                "notes": "",
                "duration_s": n * data.sample_period_us / 1e6,
            },
        )
        w.metadata(
            layout.META_DEVICE,
            {
                "board_name": "imported",
                "device_uid": uid.hex(),
                "fw_major": 0,
                "fw_minor": 0,
                "fw_patch": 0,
                "proto_major": 0,
                "proto_minor": 0,
                "gyro_part": 3 if data.source["preset"] == "mpu6050" else 0,
                "accel_part": 3 if data.source["preset"] == "mpu6050" else 0,
                "sample_period_us": data.sample_period_us,
                "gyro_lsb_per_dps": data.gyro_lsb_per_dps,
                "accel_lsb_per_g": data.accel_lsb_per_g,
                "temp_lsb_per_degc": data.temp_lsb_per_degc,
                "temp_offset_degc": data.temp_offset_degc,
                "capabilities": 0,
            },
        )
        w.metadata(layout.META_PARAMETERS, {})
        w.metadata(
            layout.META_SOURCE, {**data.source, "temperature": data.temp_raw_lsb is not None, "device_filter": False}
        )
        temp = data.temp_raw_lsb if data.temp_raw_lsb is not None else np.zeros(n, dtype=np.int64)
        gyro, accel, temps = data.gyro_raw_lsb.tolist(), data.accel_raw_lsb.tolist(), temp.tolist()
        device_us = np.arange(n, dtype=np.int64) * data.sample_period_us  # uniform: the source's rate
        log_ns = (device_us * 1000 if data.source_time_ns is None else data.source_time_ns).tolist()
        for i, t_us in enumerate(device_us.tolist()):
            payload = layout.pack_sample_cdr(
                t_us, i, 0, 0, tuple(gyro[i]), tuple(accel[i]), temps[i], 0, math.nan, math.nan
            )  # no board filter: pitch/roll are NaN
            w.sample(payload, host_time_ns=log_ns[i], device_time_us=t_us, seq=i)
            w.flush_if_due()
            if i % 10_000 == 0:
                progress(Step("write", f"{i} of {n} samples", 0.3 + 0.7 * i / n, {"done": i, "of": n}))
        w.metadata(
            layout.META_SUMMARY,
            {"reason": "imported", "samples": n, "lost": 0, "gaps": 0, "device_s": n * data.sample_period_us / 1e6},
        )
    progress(Step("done", f"{n} samples written", 1.0))
    return n


def run(args: argparse.Namespace) -> int:
    out: Path = args.out
    require_file(out, "--out", "a capture is a file (indexed at the end, synced to disk every second)")
    if out.exists() and not args.force:
        raise UsageError(f"{out} exists; choose another name or pass --force to replace it")
    line = StepLine("import", always=args.progress)
    try:
        line(Step("read", f"reading {', '.join(str(p) for p in args.sources)}", 0.0))
        data = _read(args)
        n = write_import(data, out, label=args.label, overwrite=args.force, progress=line)
    finally:
        line.done()
    print(
        f"{out}: {n} samples at {1e6 / data.sample_period_us:.3f} Hz from "
        f"{', '.join(str(s) for s in args.sources)} ({data.source['timing']})"
    )
    return 0
