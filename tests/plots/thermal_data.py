"""A thermal calibration of known shape for the figure's and the report's tests: a chamber run (lo -> hi degC and
back at 1.6 degC/min, a hold between) of a board whose gyro bias and accelerometer reading are cubics of the
temperature with a heating-cooling gap and white noise, fitted by the core (calib/thermal.py) and made the
record's thermal section as `calibrate --thermal` makes it; and the same run as a capture of the reference board
(its counts, as `hilstation import` writes one) for the CLI."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hilstation.calib.record import thermal_record
from hilstation.calib.record_thermal import ThermalSection
from hilstation.calib.thermal import fit_thermal

F64 = npt.NDArray[np.float64]
T0_DEGC = 25.0
GYRO_DPS = ((-2.6, 0.03, 8e-4, 3e-5), (1.9, -0.02, -6e-4, -5e-5), (0.7, 0.045, 5e-4, -4e-5))  # c0..c3 about T0
ACCEL_G = ((0.04, 8e-4, 3e-5, 1e-6), (-0.001, -8e-4, -2e-5, -1e-6), (1.09, 4.5e-3, 6e-5, -3e-6))
HALF_GAP_DPS, HALF_GAP_G = (-0.03, 0.03, -0.025), (-8e-4, 8e-4, -2e-3)
GYRO_LSB_PER_DPS, ACCEL_LSB_PER_G = 14.375, 256.0


def chamber_run(
    seed: int = 1, *, lo_degc: float = 5.0, hi_degc: float = 45.0, cool: bool = True, ts_s: float = 0.2
) -> tuple[F64, F64, F64, F64]:
    """(temperature degC (N,), time s (N,), gyro deg/s (N, 3), accel g (N, 3)) of one seeded chamber run."""
    rng = np.random.default_rng(seed)
    up_s = (hi_degc - lo_degc) / 1.6 * 60.0
    hold_s = 300.0
    end_s = up_s + hold_s + (up_s if cool else 0.0)
    t = np.arange(0.0, end_s, ts_s)
    temp = np.interp(t, [0.0, up_s, up_s + hold_s, 2 * up_s + hold_s], [lo_degc, hi_degc, hi_degc, lo_degc])
    branch = np.where(t < up_s + hold_s, 1.0, -1.0)
    d = temp - T0_DEGC
    gyro, accel = np.empty((t.size, 3)), np.empty((t.size, 3))
    for j in range(3):
        g, a = GYRO_DPS[j], ACCEL_G[j]
        gyro[:, j] = g[0] + g[1] * d + g[2] * d**2 + g[3] * d**3 + HALF_GAP_DPS[j] * branch
        accel[:, j] = a[0] + a[1] * d + a[2] * d**2 + a[3] * d**3 + HALF_GAP_G[j] * branch
    gyro += rng.normal(0.0, 0.03 / math.sqrt(ts_s), gyro.shape)
    accel += rng.normal(0.0, 1.2e-3 / math.sqrt(ts_s), accel.shape)
    return temp + rng.normal(0.0, 0.05, t.size), t, gyro, accel


def chamber_section(seed: int = 1, *, hi_degc: float = 45.0, cool: bool = True) -> ThermalSection:
    """The record's thermal section of a chamber run's fit (5 degC to hi_degc, and back with cool)."""
    return thermal_record(fit_thermal(*chamber_run(seed, hi_degc=hi_degc, cool=cool)))


def write_chamber_capture(path: Path, seed: int = 7, ts_s: float = 0.1) -> Path:
    """A 5 -> 45 -> 5 degC chamber run as a capture of the reference board at 1 / ts_s Hz (counts of its scales,
    its die temperature in the ITG-3200's counts)."""
    from hilstation.cli.import_cmd import write_import
    from hilstation.log.importers import PRESETS, ImportedData

    temp, _, gyro, accel = chamber_run(seed, ts_s=ts_s)
    preset = PRESETS["itg3200-adxl345"]
    data = ImportedData(
        gyro_raw_lsb=np.rint(gyro * GYRO_LSB_PER_DPS).astype(np.int64),
        accel_raw_lsb=np.rint(accel * ACCEL_LSB_PER_G).astype(np.int64),
        temp_raw_lsb=np.rint((temp - preset.temp_offset_degc) * preset.temp_lsb_per_degc).astype(np.int64),
        sample_period_us=round(ts_s * 1e6),
        gyro_lsb_per_dps=GYRO_LSB_PER_DPS,
        accel_lsb_per_g=ACCEL_LSB_PER_G,
        temp_lsb_per_degc=preset.temp_lsb_per_degc,
        temp_offset_degc=preset.temp_offset_degc,
        source={"files": [{"path": "chamber", "sha256": "0" * 64}], "preset": "itg3200-adxl345", "timing": "chamber"},
    )
    write_import(data, path, label="chamber", overwrite=True)
    return path
