#!/usr/bin/env python3
"""Write the filter-chain vectors (firmware_proto/vectors/filter/*.txt) from the Python chain.

Each file: a `# params` line and a `# thermal` line, then one line per sample: gyro x y z, accel x y z, the
die temperature (raw counts), then the Python chain's rate_dps x y z, accel_g x y z, accel_pitch_deg,
accel_roll_deg, pitch_deg, roll_deg and thermal_clipped (0/1). The C test (tests/test_filter.c) runs the C
chain on the same counts and compares within the stated tolerance.

Usage: python firmware_proto/gen/make_filter_vectors.py [--check]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from hilstation.filters import FilterParams, run_chain
from hilstation.filters.params import ThermalParams
from hilstation.log.reader import load_capture
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorSimulator

OUT = ROOT / "firmware_proto" / "vectors" / "filter"
REAL = ROOT / "sample_logs" / "mpu6050-rotate-z-up.mcap"  # every count of the public recording (sample_logs/)
N = 3000


Counts = tuple[np.ndarray, np.ndarray, np.ndarray]


def simulated(profile: str, motion: str | None, seed: int) -> Counts:
    sim = SensorSimulator(load_profile(profile), seed=seed, motion=motion)
    block = sim.next_block(N)
    return block.gyro_raw_lsb.astype(np.int64), block.accel_raw_lsb.astype(np.int64), block.temp_raw_lsb


def real_rotation() -> Counts:
    """The MPU-6050 turned about Z, board turned over about X (y, z negated, exact in counts): away from +-180."""
    samples = load_capture(REAL).samples
    gyro, accel = samples["gyro_raw_lsb"].astype(np.int64), samples["accel_raw_lsb"].astype(np.int64)
    flip = np.array([1, -1, -1])
    return gyro[:N] * flip, accel[:N] * flip, samples["temp_raw_lsb"][:N]


def temperature_sweep(gyro: np.ndarray, accel: np.ndarray) -> Counts:
    """The counts of a die temperature that sweeps -5 .. 55 degC and back (ITG-3200 scale, with reading noise):
    through a calibrated range of 5 .. 45 degC and out of both ends, so the clipping is exercised."""
    rng = np.random.default_rng(35)
    half = np.linspace(-5.0, 55.0, N // 2)
    temp_c = np.concatenate([half, half[::-1]])[:N] + 0.05 * rng.standard_normal(N)
    raw = np.rint(-13200.0 + (temp_c - 35.0) * 280.0).astype(np.int64)
    return gyro, accel, raw


def cases() -> list[tuple[str, FilterParams, np.ndarray, np.ndarray, np.ndarray]]:
    paper = FilterParams()
    tuned = FilterParams(
        b=0.98,
        gyro_median_len=3,
        gyro_avg_len=9,
        accel_median_len=7,
        accel_avg_len=4,
        gyro_bias_dps=(0.01, -0.02, 0.005),
        accel_offset_g=(0.01, -0.005, 0.02),
    )
    mpu = FilterParams(
        b=0.99,
        gyro_median_len=1,
        gyro_avg_len=1,
        accel_median_len=31,
        accel_avg_len=64,
        gyro_lsb_per_dps=131.0,
        accel_lsb_per_g=4096.0,
    )
    # fusion 1 with a bias left in the rate (0.5 deg/s on Y, -0.3 on X) for the integrator to find, on a board
    # whose bias moves with its temperature, in motion
    bias_integrator = FilterParams(
        b=0.985,
        gyro_median_len=3,
        gyro_avg_len=3,
        accel_median_len=5,
        accel_avg_len=5,
        gyro_bias_dps=(0.3, -0.5, 0.0),
        fusion=1,
        cf_ki=0.5,
    )
    # a thermal calibration of the itg3200-adxl345 board's size: cubic bias and offset curves about 25 degC,
    # calibrated over 5 .. 45 degC, with the die temperature sweeping beyond both ends
    thermal = FilterParams(
        b=0.985,
        gyro_median_len=3,
        gyro_avg_len=5,
        accel_median_len=5,
        accel_avg_len=4,
        gyro_bias_dps=(-2.6, 1.9, 0.7),
        accel_offset_g=(0.035, -0.022, 0.061),
        thermal=ThermalParams(
            enable=True,
            t_ref_c=25.0,
            t_min_c=5.0,
            t_max_c=45.0,
            gyro_c=((0.03, -0.02, 0.045), (-4.0e-4, 2.5e-4, 6.0e-4), (1.2e-5, -8.0e-6, -2.0e-5)),
            accel_c=((8.0e-4, -8.0e-4, 4.5e-3), (1.0e-5, 2.0e-5, -4.0e-5), (-3.0e-7, 2.0e-7, 9.0e-7)),
        ),
    )
    c1 = simulated("paper", None, 1)
    c2 = simulated("paper", "steps:axis=pitch,amp=10,dwell=5;ramp:axis=roll,rate=5,amp=20,hold=2", 2)
    c3 = real_rotation()
    c4 = simulated("itg3200-adxl345", "sine:axis=pitch,amp=10,freq=0.5;steps:axis=roll,amp=10,dwell=4,rise=0.2", 4)
    c5 = temperature_sweep(*simulated("itg3200-adxl345", "sine:axis=roll,amp=15,freq=0.3", 5)[:2])
    return [
        ("paper_stationary", paper, *c1),
        ("sim_steps_ramps", tuned, *c2),
        ("mpu6050_rotation", mpu, *c3),
        ("bias_integrator_motion", bias_integrator, *c4),
        ("thermal_sweep", thermal, *c5),
    ]


def render(name: str, p: FilterParams, gyro: np.ndarray, accel: np.ndarray, temp: np.ndarray) -> str:
    out = run_chain(p, gyro, accel, temp)
    th = p.thermal
    thermal = (
        f"# thermal enable={int(th.enable)} temp_lsb_per_degc={p.temp_lsb_per_degc!r} "
        f"temp_offset_degc={p.temp_offset_degc!r} t_ref_c={th.t_ref_c!r} t_min_c={th.t_min_c!r} "
        f"t_max_c={th.t_max_c!r} gyro_c={' '.join(repr(c) for order in th.gyro_c for c in order)} "
        f"accel_c={' '.join(repr(c) for order in th.accel_c for c in order)}"
    )
    head = (
        f"# params b={p.b!r} gyro_median_len={p.gyro_median_len} gyro_avg_len={p.gyro_avg_len} "
        f"accel_median_len={p.accel_median_len} accel_avg_len={p.accel_avg_len} "
        f"gyro_bias_dps={' '.join(map(repr, p.gyro_bias_dps))} "
        f"accel_offset_g={' '.join(map(repr, p.accel_offset_g))} ts_s={p.ts_s!r} "
        f"gyro_lsb_per_dps={p.gyro_lsb_per_dps!r} accel_lsb_per_g={p.accel_lsb_per_g!r} "
        f"fusion={p.fusion} cf_ki={p.cf_ki!r}"
    )
    lines = [f"# {name}: generated by firmware_proto/gen/make_filter_vectors.py from hilstation.filters", head, thermal]
    for i in range(gyro.shape[0]):
        vals = [*gyro[i], *accel[i], temp[i]]
        exp = [
            *out.rate_dps[i],
            *out.accel_g[i],
            out.accel_pitch_deg[i],
            out.accel_roll_deg[i],
            out.pitch_deg[i],
            out.roll_deg[i],
        ]
        lines.append(
            " ".join(str(int(v)) for v in vals)
            + " "
            + " ".join(f"{float(v):.9g}" for v in exp)
            + f" {int(out.thermal_clipped[i])}"
        )
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if a vector is stale")
    args = parser.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    stale = []
    for name, params, gyro, accel, temp in cases():
        path = OUT / f"{name}.txt"
        text = render(name, params, gyro, accel, temp)
        if (path.read_text() if path.exists() else None) != text:
            stale.append(path)
            if not args.check:
                path.write_text(text)
    if args.check and stale:
        print("stale filter vectors:", *stale, sep="\n  ", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
