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

from benchmarks import long_capture
from benchmarks.baseline import allan_sums_v0
from benchmarks.timing import median
from hilstation.bench.calibrate import CalibrateRequest, calibrate
from hilstation.calib.allan import allan_curves, fit_noise, log_spaced_m, overlapping_avar, overlapping_avar_every
from hilstation.calib.allan_sums import conditioned_phase, second_difference_sums
from hilstation.calib.calibrate import Inputs, stationary


def numpy_avar(rate: np.ndarray, ts: float, m: np.ndarray) -> np.ndarray:
    """The implementation before the compiled pass (b75f405 and earlier): three numpy passes and a dot per m."""
    theta = np.zeros(rate.size + 1)
    np.cumsum(rate, out=theta[1:])
    theta *= ts
    p = theta.size
    out = np.empty(m.size)
    buffer = np.empty(p)
    for i, mi in enumerate(m):
        k = p - 2 * mi
        d = buffer[:k]
        np.multiply(theta[mi : p - mi], 2.0, out=d)
        np.subtract(theta[2 * mi :], d, out=d)
        d += theta[:k]
        out[i] = np.dot(d, d) / (2.0 * (mi * ts) ** 2 * k)
    return out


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
    overlapping_avar(rate[:1000], ts, [1, 2])  # compile (or load) the kernels outside the timings
    ours = median(lambda: overlapping_avar(rate, ts, m), args.repeats)
    before = median(lambda: numpy_avar(rate, ts, m), args.repeats)
    theirs = median(lambda: allantools.oadev(rate, rate=1 / ts, data_type="freq", taus=taus), args.repeats)
    _, adev, _, _ = allantools.oadev(rate, rate=1 / ts, data_type="freq", taus=taus)
    rel = float(np.max(np.abs(np.sqrt(overlapping_avar(rate, ts, m)) - adev) / adev))
    print(f"oadev, {n} samples, {m.size} log-spaced taus up to {taus[-1]:g} s; medians of {args.repeats} runs")
    print(f"hilstation overlapping_avar   {ours * 1e3:8.1f} ms")
    print(f"numpy three passes (before)   {before * 1e3:8.1f} ms   ratio {before / ours:5.1f}x")
    print(
        f"allantools.oadev              {theirs * 1e3:8.1f} ms   ratio {theirs / ours:5.1f}x   max rel diff {rel:.1e}"
    )
    curves = median(lambda: allan_curves(rate, ts), args.repeats)
    print(f"allan_curves, log-spaced, with 95% intervals   {curves * 1e3:8.1f} ms   ratio {theirs / curves:5.1f}x")
    # every tau: the FFT path against direct sums on every m (timed on a spread sample of m and scaled up:
    # all of them take minutes) and allantools on a sample of the taus
    every_ms, every = overlapping_avar_every(rate, ts)
    fft = median(lambda: overlapping_avar_every(rate, ts), args.repeats)
    theta = conditioned_phase(rate, ts)
    allan_sums_v0.every_second_difference_sum(theta[:1000], 100)  # compile (or load) its kernels
    previous = median(lambda: allan_sums_v0.every_second_difference_sum(theta, int(every_ms[-1])), args.repeats)
    sample = np.unique(np.linspace(1, every_ms[-1], 200).astype(np.int64))
    direct = (
        median(lambda: second_difference_sums(theta, sample), max(1, args.repeats // 2)) * every_ms.size / sample.size
    )
    _, adev_s, _, _ = allantools.oadev(rate, rate=1 / ts, data_type="freq", taus=sample * ts)
    rel_every = float(np.max(np.abs(np.sqrt(every[sample - 1]) - adev_s) / adev_s))
    print(f"every tau (m = 1 .. {every_ms[-1]}), by FFT   {fft * 1e3:8.1f} ms")
    print(f"the previous every-tau sums (d5656d3)   {previous * 1e3:8.1f} ms   ratio {previous / fft:6.1f}x")
    print(
        f"direct sums on every m (scaled from {sample.size})   {direct * 1e3:8.1f} ms   ratio {direct / fft:6.1f}x   "
        f"max rel diff from allantools on {sample.size} of the taus {rel_every:.1e}"
    )
    every_curves = median(lambda: allan_curves(rate, ts, "every"), args.repeats)
    curve = allan_curves(rate, ts, "every")[0]
    rel_curves = float(np.max(np.abs(curve.adev[sample - 1] - adev_s) / adev_s))
    print(
        f"allan_curves, every tau, with 95% intervals   {every_curves * 1e3:8.1f} ms   "
        f"max rel diff from allantools on {sample.size} of the taus {rel_curves:.1e}"
    )
    fit_every = median(lambda: fit_noise(curve), args.repeats)
    fit_log = median(lambda: fit_noise(allan_curves(rate, ts)[0]), args.repeats)
    print(
        f"fit_noise of the every-tau curve   {fit_every * 1e3:8.1f} ms   (of the log-spaced one, curve included: "
        f"{fit_log * 1e3:.1f} ms)"
    )
    gyro = np.column_stack([rate, rate[::-1], -rate]) + 0.01
    accel = np.add(rng.normal(0, 0.01, (n, 3)), [0, 0, 1])
    inputs = Inputs.in_units(
        gyro, accel, 30 + 0.001 * np.arange(n) * ts, ts, gyro_lsb_per_dps=14.375, accel_lsb_per_g=256.0
    )
    whole = median(lambda: stationary(inputs), max(1, args.repeats // 2))
    print(f"stationary calibration of {n / 360_000:.2f} h (6 Allan curves, fits, offsets, temperature): {whole:.3f} s")
    # the calibrate workflow as `hilstation calibrate` runs it after start-up (load, every estimate, the record
    # written; no plots), on the paper board's hour as a capture writes it (a chunk a second)
    hour = long_capture.cached(n / 360_000)
    with tempfile.TemporaryDirectory() as tmp:
        request = CalibrateRequest(capture=hour, out=Path(tmp) / "record.json")
        total = median(lambda: calibrate(request), args.repeats)
    print(f"calibrate of {n / 360_000:.2f} h of the paper board (load + every estimate + record): {total:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
