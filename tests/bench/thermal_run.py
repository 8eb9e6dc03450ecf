"""A synthetic soak-and-warm run (numpy, seeded): a chamber program, a bias and an offset that follow the
temperature along a known curve, white noise, and stretches where the board is moved. For the thermal watch's tests
and the Thermal tab's snapshot: what a board would stream, without a board."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

F64 = npt.NDArray[np.float64]

GYRO_BIAS_DPS = np.array([0.5, -0.3, 0.1])
GYRO_C1_DPS_PER_C = np.array([0.02, -0.015, 0.03])
GYRO_C2_DPS_PER_C2 = np.array([4e-4, -2e-4, 1e-4])
ACCEL_C1_G_PER_C = np.array([5e-4, -4e-4, 2e-3])
T_REF_C = 25.0


@dataclass(frozen=True)
class Run:
    """time_s (N,), temp_degc (N,) the die temperature as read, gyro_dps and accel_g (N, 3)."""

    time_s: F64
    temp_degc: F64
    gyro_dps: F64
    accel_g: F64

    def window(self, start_s: float, stop_s: float) -> Run:
        """The samples with start_s <= time < stop_s."""
        keep = (self.time_s >= start_s) & (self.time_s < stop_s)
        return Run(self.time_s[keep], self.temp_degc[keep], self.gyro_dps[keep], self.accel_g[keep])

    def without(self, spans_s: list[tuple[float, float]]) -> Run:
        """The samples outside these (start, stop) spans of time."""
        keep = np.ones(self.time_s.size, dtype=np.bool_)
        for a, b in spans_s:
            keep &= (self.time_s < a) | (self.time_s >= b)
        return Run(self.time_s[keep], self.temp_degc[keep], self.gyro_dps[keep], self.accel_g[keep])


def chamber(
    program: list[tuple[float, float]],
    *,
    rate_hz: float = 10.0,
    moved: list[tuple[float, float]] | None = None,
    lag_s: float = 0.0,
    seed: int = 1,
) -> Run:
    """A run through a piecewise-linear program of (time s, degC) points, sampled at rate_hz from 0 to the last
    point's time; the board moved (shaken by hand: 20 deg/s, 0.3 g at 0.7 Hz) in the `moved` (start, stop) spans.
    With lag_s, the bias and the offsets follow the die temperature through a first-order lag of that time constant
    (the MEMS structure behind the die sensor: heating and cooling then disagree)."""
    rng = np.random.default_rng(seed)
    times, temps = zip(*program, strict=True)
    t = np.arange(0.0, times[-1], 1.0 / rate_hz)
    true_c = np.interp(t, times, temps)
    structure_c = true_c
    if lag_s > 0:
        k = 1.0 / (rate_hz * lag_s)
        structure_c, _ = lfilter([k], [1.0, k - 1.0], true_c, zi=[true_c[0] * (1.0 - k)])
    d = (structure_c - T_REF_C)[:, None]
    gyro = GYRO_BIAS_DPS + GYRO_C1_DPS_PER_C * d + GYRO_C2_DPS_PER_C2 * d * d + rng.normal(0, 0.05, (t.size, 3))
    accel = np.array([0.0, 0.0, 1.0]) + ACCEL_C1_G_PER_C * d + rng.normal(0, 0.004, (t.size, 3))
    for a, b in moved or []:
        inside = (t >= a) & (t < b)
        wave = np.sin(2 * np.pi * 0.7 * t[inside])[:, None]
        gyro[inside] += 20.0 * wave
        accel[inside] += 0.3 * wave
    return Run(t, true_c + rng.normal(0, 0.05, t.size), gyro, accel)
