#!/usr/bin/env python3
"""The paper's configuration vs the tuned winner vs the best of the filter with the gyro-bias integrator
(fusion 1), on one capture, as a markdown table (docs/tuning.md, "Beyond the paper").

Tunes the capture with calibration/tune-grid-fusion.toml and the default objective (tracking error within
the paper's stationary sigma and per-path delays). Where no fusion-1 combination meets those budgets, the
table also shows fusion 1's lowest tracking error with the roll sigma limit dropped (pitch only), to show
which budget it fails.

    .venv/bin/python tools/fusion_table.py CAPTURE.mcap [--record R.json | --bias-error DPS]

--bias-error: calibrate from the capture but with every gyro bias that far off (deg/s), as a board
calibrated at another temperature is.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np

from hilstation.bench.tune import TuneRequest, crossover_of, fusion_grid_path, tune
from hilstation.calib.record_format import RECORD_FORMAT, RECORD_VERSION
from hilstation.log.reader import load_capture
from hilstation.protocol import SCHEMA_HASH
from hilstation.records import write_record
from hilstation.tune.choice import choose_tracking
from hilstation.tune.search import Candidate


def stale_record(capture: Path, path: Path, error_dps: float) -> Path:
    """A record with the capture's own gyro bias plus error_dps on each axis and its accelerometer offsets."""
    c = load_capture(capture)
    bias = c.gyro_dps.mean(axis=0) + error_dps
    offset = c.accel_g.mean(axis=0) - np.array([0.0, 0.0, 1.0])
    params = {f"gyro_bias_{a}_dps": float(bias[i]) for i, a in enumerate("xyz")}
    params |= {f"accel_offset_{a}_g": float(offset[i]) for i, a in enumerate("xyz")}
    record = {
        "format": RECORD_FORMAT,
        "version": RECORD_VERSION,
        "device_uid": c.device.get("device_uid", "unknown"),
        "parameter_schema_hash": f"0x{SCHEMA_HASH:08X}",
        "parameters": params,
    }
    write_record(path, record)
    return path


def rows(columns: list[tuple[str, Candidate | None]], ts_s: float) -> list[str]:
    def cell(c: Candidate | None, fn: object) -> str:
        return "none within the budgets" if c is None else str(fn(c))  # type: ignore[operator]

    metrics: list[tuple[str, object]] = [
        ("configuration", lambda c: c.label),
        ("stationary sigma pitch / roll, deg", lambda c: f"{c.sigma_pitch_deg:.4f} / {c.sigma_roll_deg:.4f}"),
        ("tracking error (manoeuvre set), deg", lambda c: f"{c.tracking_deg:.3f}"),
    ]
    names = [name for name, _ in next(c for _, c in columns if c is not None).tracking_per_manoeuvre]
    for i, name in enumerate(names):
        metrics.append((f"  {name}, deg", lambda c, i=i: f"{c.tracking_per_manoeuvre[i][1]:.3f}"))
    metrics += [
        ("delay gyro / accelerometer, ms", lambda c: f"{1000 * c.gyro_delay_s:.0f} / {1000 * c.accel_delay_s:.0f}"),
        ("drift recovery (2 %), s", lambda c: f"{c.settling_s:.2f}"),
        ("crossover, Hz", lambda c: f"{crossover_of(c, ts_s):.3f}"),
    ]
    out = ["| | " + " | ".join(title for title, _ in columns) + " |", "|---" * (len(columns) + 1) + "|"]
    for label, fn in metrics:
        out.append(f"| {label} | " + " | ".join(cell(c, fn) for _, c in columns) + " |")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("capture", type=Path)
    parser.add_argument("--record", type=Path, help="calibration record to read and update [a temporary one]")
    parser.add_argument("--bias-error", type=float, help="the record's gyro biases this far off, deg/s")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        record = args.record or Path(tmp) / "record.json"
        if args.bias_error is not None:
            stale_record(args.capture, record, args.bias_error)
        run = tune(TuneRequest(args.capture, grid=fusion_grid_path(), record=record, jobs=2))
    ts_s = float(run.summary["sample_period_s"])
    alt = run.by_fusion.get("bias_integrator")
    winner = run.choice.winner

    def title(name: str, c: Candidate | None) -> str:
        return f"{name} (the winner)" if c == winner else name

    columns: list[tuple[str, Candidate | None]] = [
        ("paper", run.paper),
        (title("best paper filter (fusion 0)", run.by_fusion.get("complementary")), run.by_fusion.get("complementary")),
        (title("best with the bias integrator (fusion 1)", alt), alt),
    ]
    if alt is None:
        own = [c for c in run.candidates if c.fusion == 1]
        pitch_only = [c for c in own if c.sigma_pitch_deg <= run.paper.sigma_pitch_deg + 1e-12]
        if pitch_only:
            relaxed = choose_tracking(pitch_only, run.paper, max_sigma_deg=1e9)
            columns.append(("fusion 1, pitch sigma limit only", relaxed.winner))
    print(f"{args.capture}: {run.summary['combinations']} combinations in {run.summary['seconds']:.1f} s")
    print("\n".join(rows(columns, ts_s)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
