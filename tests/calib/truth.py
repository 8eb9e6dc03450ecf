"""Gyro records of known truth for the calibration's statistics (seeded, exact spectra).

Each axis is bias + white rate noise (N) + flicker bias instability (B) + rate random walk (K), quantized to
the sensor's LSB when asked. The terms are defined by the Allan variance they produce (IEEE 952):

    sigma^2(tau) = N^2 / tau + (2 ln 2 / pi) B^2 + K^2 tau / 3    (+ 3 Q^2 / tau^2 from the rounding)

Flicker noise has no finite variance of its mean without a low-frequency end: its spectrum, B^2 / (pi f)
one-sided, is made here over six record lengths (a random window of them is the record), where the mean of a
record of length T has about the variance (2 ln 2 / pi) B^2 the Allan model gives at tau = T
(docs/calibration-statistics.md). The random walk starts at the bias: the truth is the rate at the start.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.fft

F64 = npt.NDArray[np.float64]
FLICKER_SPAN = 6  # record lengths of flicker spectrum behind each record


@dataclass(frozen=True)
class GyroTruth:
    """One axis: bias deg/s, N deg/s/sqrt(Hz) (= deg/sqrt(s)), B deg/s, K deg/s/sqrt(s); rounded to
    1/lsb_per_dps deg/s when lsb_per_dps is given. Rounding the rate adds white rate noise of variance
    LSB^2/12 per sample, so it is part of N: `n_total`."""

    bias_dps: float
    n: float
    b: float = 0.0
    k: float = 0.0
    lsb_per_dps: float | None = None
    ts_s: float = 0.01

    @property
    def n_total(self) -> float:
        if self.lsb_per_dps is None:
            return self.n
        return math.sqrt(self.n**2 + self.ts_s / (12 * self.lsb_per_dps**2))

    def avar(self, tau_s: npt.ArrayLike) -> F64:
        t = np.asarray(tau_s, dtype=np.float64)
        white = self.n_total**2 / t
        return np.asarray(white + 2 * math.log(2) / math.pi * self.b**2 + self.k**2 * t / 3, dtype=np.float64)

    def bias_ci95(self, duration_s: float) -> float:
        """The correct 95% half-width of a duration-long mean: 1.96 sqrt(N^2/T + (2 ln 2/pi) B^2 + K^2 T/3)."""
        return 1.959964 * math.sqrt(float(self.avar(duration_s)))


@functools.cache
def _root_j(size: int) -> F64:
    """sqrt(1 .. size - 1), the same for every axis of a population's length (read-only)."""
    root = np.sqrt(np.arange(1, size))
    root.flags.writeable = False
    return root


def flicker(n: int, ts_s: float, b: float, rng: np.random.Generator) -> F64:
    """n samples of flicker rate noise whose Allan deviation is flat at 0.6643 b."""
    if b == 0.0:
        return np.zeros(n)
    m = n * FLICKER_SPAN
    size = m // 2 + 1
    # filled in place, and transformed in single precision (a quarter of the time: the populations make
    # thousands of these; the float32 FFT's error, about 1e-6 of the noise, is far below any figure here)
    spectrum = np.empty(size, dtype=np.complex64)
    spectrum.real = rng.normal(size=size)
    spectrum.imag = rng.normal(size=size)
    amplitude = np.empty(size)
    amplitude[0] = 0.0  # no mean
    # sqrt(m S1(f) / (4 ts)) with S1 = b^2 / (pi f), f = j / (m ts)
    amplitude[1:] = b * np.sqrt(m / (4 * ts_s * math.pi) * (m * ts_s)) / _root_j(size)
    spectrum *= amplitude.astype(np.float32)
    x = scipy.fft.irfft(spectrum, m)
    start = int(rng.integers(0, m - n + 1))
    return np.asarray(x[start : start + n], dtype=np.float64)


def gyro_axis(truth: GyroTruth, n: int, rng: np.random.Generator) -> F64:
    """n samples of one axis every truth.ts_s, deg/s."""
    ts_s = truth.ts_s
    rate = truth.bias_dps + rng.normal(0.0, truth.n / math.sqrt(ts_s), n) + flicker(n, ts_s, truth.b, rng)
    if truth.k:
        walk = np.cumsum(rng.normal(0.0, truth.k * math.sqrt(ts_s), n))
        rate += walk - walk[0]
    if truth.lsb_per_dps is not None:
        rate = np.round(rate * truth.lsb_per_dps) / truth.lsb_per_dps
    return np.asarray(rate, dtype=np.float64)
