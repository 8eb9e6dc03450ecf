"""`hilstation sensor-feed`: raw sensor records for the C firmware core's host build (hs_fw_host --sensors).

  hilstation sensor-feed paper-10m.bin --profile paper --seed 1 --duration 10m     from the sensor models
  hilstation sensor-feed warm.bin --profile itg3200-adxl345 --thermal heat-cool --duration 55m   a chamber run
  hilstation sensor-feed mpu.bin --capture mpu.mcap                               a recording, replayed
  hilstation sensor-feed - --duration 1h | firmware_proto/build/hs_fw_host --sensors -

A record is 7 little-endian int16: gyro x, y, z, accelerometer x, y, z (raw counts), temperature raw;
14 bytes, one per sample the device produces. A capture's own counts are written as recorded, so the C
firmware computes on the very samples a real board sent (lost samples are skipped, not invented).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from hilstation.cli.damaged import add_allow_damaged, say_damage
from hilstation.cli.outputs import is_stdout
from hilstation.durations import parse_duration_s
from hilstation.errors import UsageError
from hilstation.log.reader import accept_damage, load_capture
from hilstation.records.store import write_bytes_atomic
from hilstation.sim.feed import encode_records
from hilstation.sim.identity import ACCEL_LSB_PER_G, GYRO_LSB_PER_DPS, TEMP_LSB_PER_DEGC, TEMP_OFFSET_DEGC
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorSimulator

BLOCK = 100_000  # samples per block when streaming to stdout


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out", help="output file, or - for stdout")
    parser.add_argument("--capture", type=Path, help="take the raw counts of this capture instead of the models")
    parser.add_argument("--profile", default="paper", help="sensor profile [paper]")
    parser.add_argument("--seed", type=int, default=1, help="random seed [1]")
    parser.add_argument("--orientation", default="+z", help="which board axis points up [+z]")
    parser.add_argument("--motion", help="scripted motion, as for `hilstation sim`")
    parser.add_argument("--thermal", help="the die temperature's program, as for `hilstation sim --thermal`")
    parser.add_argument("--duration", default="10m", help="length at 100 Hz (models only) [10m]")
    add_allow_damaged(parser)
    parser.set_defaults(run=run)


def _ref_counts(values: np.ndarray, lsb_per_unit: float) -> np.ndarray:
    return np.asarray(np.clip(np.round(values * lsb_per_unit), -32768, 32767), dtype=np.int16)


def _capture_counts(path: Path, *, allow_damaged: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """The capture's counts in the reference board's units (ITG-3200, ADXL345): as recorded when the capture
    is of such a board, else converted through deg/s, g and degC and quantized to the reference resolution."""
    c = load_capture(path, data_crc=True)
    accept_damage(path, c.damage, allow_damaged=allow_damaged)
    say_damage(path, c.damage)
    s = c.samples
    same = (
        c.scale("gyro_lsb_per_dps") == GYRO_LSB_PER_DPS  # checked: a damaged record is one line, not a traceback
        and c.scale("accel_lsb_per_g") == ACCEL_LSB_PER_G
    )
    if same:
        return s["gyro_raw_lsb"], s["accel_raw_lsb"], s["temp_raw_lsb"], ""
    temp_raw = np.round((c.temp_degc - TEMP_OFFSET_DEGC) * TEMP_LSB_PER_DEGC)
    note = (
        f"{path}: recorded with {c.device.get('gyro_lsb_per_dps')} LSB/(deg/s) and {c.device.get('accel_lsb_per_g')} "
        f"LSB/g; converted to the reference board's {GYRO_LSB_PER_DPS} and {ACCEL_LSB_PER_G:g} (quantized to them)"
    )
    return (
        _ref_counts(c.gyro_dps, GYRO_LSB_PER_DPS),
        _ref_counts(c.accel_g, ACCEL_LSB_PER_G),
        np.clip(temp_raw, -32768, 32767).astype(np.int16),
        note,
    )


def run(args: argparse.Namespace) -> int:
    if args.capture is not None:
        gyro, accel, temp, note = _capture_counts(args.capture, allow_damaged=args.allow_damaged)
        data = encode_records(gyro, accel, temp)
        n = int(gyro.shape[0])
        if note:
            print(note, file=sys.stderr)
    else:
        n = round(parse_duration_s(args.duration) * 100)
        if n < 1:
            raise UsageError(f"--duration {args.duration} gives no samples")
        sim = SensorSimulator(
            load_profile(args.profile),
            seed=args.seed,
            orientation=args.orientation,
            motion=args.motion,
            thermal=args.thermal,
        )
        if is_stdout(args.out):
            return _stream(sim, n)
        parts = []
        for start in range(0, n, BLOCK):
            b = sim.next_block(min(BLOCK, n - start))
            parts.append(encode_records(b.gyro_raw_lsb, b.accel_raw_lsb, b.temp_raw_lsb))
        data = b"".join(parts)
    if is_stdout(args.out):
        sys.stdout.buffer.write(data)
        return 0
    write_bytes_atomic(Path(args.out), data)
    print(f"{n} records ({n / 100:.0f} s at 100 Hz) written to {args.out}", file=sys.stderr)
    return 0


def _stream(sim: SensorSimulator, n: int) -> int:
    out = sys.stdout.buffer
    try:
        for start in range(0, n, BLOCK):
            b = sim.next_block(min(BLOCK, n - start))
            out.write(encode_records(b.gyro_raw_lsb, b.accel_raw_lsb, b.temp_raw_lsb))
            out.flush()
    except BrokenPipeError:
        return 0  # the device stopped reading: not an error for a feed
    return 0
