#!/usr/bin/env python3
"""The Allan computation against allantools' oadev (same data, same taus), and a whole calibration's time.

Medians of several runs, ratios measured in the same run.

    .venv/bin/python benchmarks/bench_allan.py [--quick]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import allantools
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_load import make_file
from benchmarks.timing import median
from hilstation.bench.calibrate import load_inputs
from hilstation.calib.allan import log_spaced_m, overlapping_avar
from hilstation.calib.calibrate import Inputs, stationary


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="six minutes of data instead of an hour")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    n = 36_000 if args.quick else 360_000
    ts = 0.01
    rng = np.random.default_rng(1)
    rate = rng.normal(0, 0.05, n) + np.cumsum(rng.normal(0, 2e-5, n))
    m = log_spaced_m(n)
    taus = m * ts
    ours = median(lambda: overlapping_avar(rate, ts, m), args.repeats)
    theirs = median(lambda: allantools.oadev(rate, rate=1 / ts, data_type="freq", taus=taus), args.repeats)
    _, adev, _, _ = allantools.oadev(rate, rate=1 / ts, data_type="freq", taus=taus)
    rel = float(np.max(np.abs(np.sqrt(overlapping_avar(rate, ts, m)) - adev) / adev))
    print(f"oadev, {n} samples, {m.size} log-spaced taus up to {taus[-1]:g} s; medians of {args.repeats} runs")
    print(f"hilstation overlapping_avar   {ours * 1e3:8.1f} ms")
    print(
        f"allantools.oadev              {theirs * 1e3:8.1f} ms   ratio {theirs / ours:5.1f}x   max rel diff {rel:.1e}"
    )
    gyro = np.column_stack([rate, rate[::-1], -rate]) + 0.01
    accel = np.add(rng.normal(0, 0.01, (n, 3)), [0, 0, 1])
    inputs = Inputs.in_units(
        gyro, accel, 30 + 0.001 * np.arange(n) * ts, ts, gyro_lsb_per_dps=14.375, accel_lsb_per_g=256.0
    )
    whole = median(lambda: stationary(inputs), max(1, args.repeats // 2))
    print(f"stationary calibration of {n / 360_000:.2f} h (6 Allan curves, fits, offsets, temperature): {whole:.3f} s")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        make_file(path, n)

        def from_file() -> None:
            stationary(load_inputs(path)[0])

        total = median(from_file, max(1, args.repeats // 2))
    print(f"capture file to figures (load_capture + stationary calibration), {n / 360_000:.2f} h: {total:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
