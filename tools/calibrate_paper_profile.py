#!/usr/bin/env python3
"""Measure the seed paper's four figures on simulated stationary runs and compare them with the paper.

    .venv/bin/python tools/calibrate_paper_profile.py                 # paper profile, seeds 1..5, 1 h each
    .venv/bin/python tools/calibrate_paper_profile.py --seeds 1 --profile path/to/trial.toml
    .venv/bin/python tools/calibrate_paper_profile.py --derive        # also the white/coloured split

The four figures (Lassak and Draganova 2016), each from a run at 100 Hz, Z up, DLPF_CFG 3:
  1. gyro noise sigma: std of the raw gyro Y rate (counts / 14.375) over the run;
  2. drift: cumsum(raw gyro Y rate) * 0.01 s at the end of the run (raw: no bias removed);
  3. accelerometer pitch sigma: std of atan2(-ax, sqrt(ay^2 + az^2)) from the raw counts;
  4. CF pitch sigma: std of run_chain(FilterParams(), gyro, accel).pitch_deg (b 0.985, median 5, average 5).
This is how the paper profile was tuned (docs/sim-paper-profile.md). The test tests/sim/test_sensors.py
imports paper_figures() from here, so the figures have one definition.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import numpy.typing as npt

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hilstation.filters import FilterParams, run_chain
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorSimulator

GYRO_LSB_PER_DPS = 14.375
TS_S = 0.01
RATE_HZ = 100


@dataclass(frozen=True)
class PaperFigures:
    """The paper's four figures: deg/s, deg, deg, deg."""

    gyro_sigma_dps: float
    drift_deg: float
    accel_pitch_sigma_deg: float
    cf_pitch_sigma_deg: float

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.gyro_sigma_dps, self.drift_deg, self.accel_pitch_sigma_deg, self.cf_pitch_sigma_deg)


PAPER = PaperFigures(gyro_sigma_dps=0.0473, drift_deg=15.0, accel_pitch_sigma_deg=0.7872, cf_pitch_sigma_deg=0.1610)
LABELS = ("gyro sigma deg/s", "drift deg", "accel pitch sigma deg", "CF pitch sigma deg")


def paper_figures(gyro_raw_lsb: npt.ArrayLike, accel_raw_lsb: npt.ArrayLike, ts_s: float = TS_S) -> PaperFigures:
    """The four figures from raw counts: gyro (n, 3) ITG-3200 LSB, accel (n, 3) ADXL345 LSB, read every ts_s."""
    gyro = np.asarray(gyro_raw_lsb)
    accel = np.asarray(accel_raw_lsb, dtype=np.float64)
    rate_y_dps = gyro[:, 1] / GYRO_LSB_PER_DPS
    drift_deg = float(np.cumsum(rate_y_dps)[-1] * ts_s)
    pitch_deg = np.degrees(np.arctan2(-accel[:, 0], np.hypot(accel[:, 1], accel[:, 2])))
    cf = run_chain(replace(FilterParams(), ts_s=ts_s), gyro, accel_raw_lsb).pitch_deg
    return PaperFigures(float(np.std(rate_y_dps)), drift_deg, float(np.std(pitch_deg)), float(np.std(cf)))


def simulate(profile: str, seed: int, hours: float) -> tuple[PaperFigures, float]:
    """One stationary run; returns its figures and the generation time in seconds."""
    sim = SensorSimulator(load_profile(profile), seed=seed, orientation="+z", divider=10, gyro_dlpf_cfg=3)
    t0 = time.perf_counter()
    block = sim.next_block(round(hours * 3600 * RATE_HZ))
    elapsed = time.perf_counter() - t0
    return paper_figures(block.gyro_raw_lsb, block.accel_raw_lsb), elapsed


def derive(profile: str, seeds: list[int], hours: float) -> None:
    """Print the white/coloured split of the accelerometer noise that figures 3 and 4 ask for.

    Both figures are sums of a white and a coloured (Gauss-Markov wander) pitch variance:
        sigma_A^2  = s_w A_w + s_c A_c            (figure 3)
        sigma_CF^2 = s_w F_w + s_c F_c + F_g      (figure 4)
    where A_w, F_w are measured with the wander off, A_c, F_c with the white noise off (each averaged over
    the seeds), F_g is the gyro's share, and s_w, s_c scale the profile's two variances. The wander-only
    runs use 10x the wander (then divided by 100): without white noise to dither it, the quantization error
    of a slow signal is itself slow and would not add linearly. The analytic CF
    gain on the wander, G = (1-b)(1+rho b) / ((1+b)(1-rho b)) with rho = exp(-Ts/tau_c), is printed for
    comparison with the measured F_c / A_c.
    """
    prof = load_profile(profile)
    b = FilterParams().b
    rho = float(np.exp(-TS_S / prof.accel.wander_tau_s))
    gain_analytic = (1 - b) * (1 + rho * b) / ((1 + b) * (1 - rho * b))
    zero = (0.0, 0.0, 0.0)
    wander = prof.accel.wander_g
    runs = {
        "white": replace(prof, accel=replace(prof.accel, wander_g=zero)),
        "wander": replace(prof, accel=replace(prof.accel, vrw_g_rthz=zero, wander_g=tuple(10 * w for w in wander))),
        "gyro": replace(prof, accel=replace(prof.accel, vrw_g_rthz=zero, wander_g=zero)),
    }
    var: dict[str, tuple[float, float]] = {}
    for key, trial in runs.items():
        acc, cf = [], []
        for seed in seeds:
            block = SensorSimulator(trial, seed=seed).next_block(round(hours * 3600 * RATE_HZ))
            fig = paper_figures(block.gyro_raw_lsb, block.accel_raw_lsb)
            acc.append(fig.accel_pitch_sigma_deg**2)
            cf.append(fig.cf_pitch_sigma_deg**2)
        div = 100.0 if key == "wander" else 1.0
        var[key] = (float(np.mean(acc)) / div, float(np.mean(cf)) / div)
    (a_w, f_w), (a_c, f_c), (_, f_g) = var["white"], var["wander"], var["gyro"]
    lhs = np.array([[a_w, a_c], [f_w, f_c]])
    rhs = np.array([PAPER.accel_pitch_sigma_deg**2, PAPER.cf_pitch_sigma_deg**2 - f_g])
    s_w, s_c = np.linalg.solve(lhs, rhs)
    print(f"seeds {seeds}: variances in deg^2 (pitch from raw accel, CF pitch)")
    print(f"  white only  {a_w:.5f}  {f_w:.6f}   CF/raw = {f_w / a_w:.5f} (white through median+average+CF)")
    print(f"  wander only {a_c:.5f}  {f_c:.6f}   CF/raw = {f_c / a_c:.4f} (analytic G = {gain_analytic:.4f})")
    print(f"  gyro share of the CF variance: {f_g:.2e}")
    print(f"to hit figures 3 and 4: white variance x {s_w:.4f}, wander variance x {s_c:.4f}")
    vrw = np.asarray(prof.accel.vrw_g_rthz) * np.sqrt(s_w)
    wander = np.asarray(prof.accel.wander_g) * np.sqrt(max(s_c, 0.0))
    print(f"  vrw_g_rthz = {np.round(vrw, 6).tolist()}")
    print(f"  wander_g = {np.round(wander, 6).tolist()}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--profile", default="paper", help="profile name or .toml path (default: paper)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--hours", type=float, default=1.0, help="run length (default: 1)")
    parser.add_argument("--derive", action="store_true", help="also solve for the accelerometer noise split")
    args = parser.parse_args(argv)

    header = "seed  " + "  ".join(f"{label:>24}" for label in LABELS) + "   gen s"
    print(header)
    print("paper " + "  ".join(f"{v:>24.4f}" for v in PAPER.as_tuple()))
    worst = 0.0
    for seed in args.seeds:
        fig, elapsed = simulate(args.profile, seed, args.hours)
        cells = []
        for got, want in zip(fig.as_tuple(), PAPER.as_tuple(), strict=True):
            err = 100.0 * (got - want) / want
            worst = max(worst, abs(err))
            cells.append(f"{got:>15.4f} ({err:+5.1f} %)")
        print(f"{seed:>4}  " + "  ".join(cells) + f"   {elapsed:5.2f}")
    print(f"worst deviation from the paper: {worst:.1f} %")
    if args.derive:
        derive(args.profile, args.seeds, args.hours)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
