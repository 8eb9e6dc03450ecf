"""Frequency response of the filter chain's two paths to the true angle (pure).

The complementary filter alpha(k) = b (alpha(k-1) + omega(k) Ts) + (1 - b) alpha_A(k) sums two paths:

- the gyro path, from the true angle theta through its rate (omega(k) Ts = theta(k) - theta(k-1), the mean
  rate over a sample interval), the gyro pre-filters G_g and the integrator:
  H_g(z) = b (1 - z^-1) / (1 - b z^-1) * G_g(z);
- the accelerometer path, from theta through its tilt angle and the accelerometer pre-filters G_a:
  H_a(z) = (1 - b) / (1 - b z^-1) * G_a(z).

With no pre-filters H_g + H_a = 1: the filter passes the true angle unchanged, and the pre-filters are all
that delay or shape it. The crossover is where |H_g| = |H_a|: below it the accelerometer path carries the
angle, above it the gyro path. For the bare filter 2 sin(pi f Ts) = (1 - b) / b (0.242 Hz at b 0.985 and
100 Hz).

Each pre-filter is a moving median then a moving average. The average is linear: (1/n) sum z^-k. The median
is not; for signals slow against its window (monotone runs) it passes the input delayed by (n - 1) / 2
samples, which is what it is taken as here (exact for odd n on a monotone signal; for even n, the mean of
a rising and a falling run's delays). tests/tune/test_response.py measures the real chain against this.

The filter with the gyro-bias integrator (ki > 0, tune/fusion.py) has second-order paths with the same
structure; both come from the fusion stage's PathFilter: H_g = N_g / D (1 - z^-1) / Ts G_g, H_a = N_a / D G_a.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.tune.fusion import Fusion

F64 = npt.NDArray[np.float64]
C128 = npt.NDArray[np.complex128]
Windows = tuple[int, int, int, int]  # gyro median, gyro average, accelerometer median, accelerometer average
POINTS_PER_DECADE = 10  # in the JSON: 38 frequencies from 0.01 Hz to 50 Hz at 100 Hz sampling


def frequencies_hz(ts_s: float, *, low_hz: float = 0.01) -> F64:
    """Log-spaced frequencies from low_hz to just below Nyquist (1 / (2 Ts)), POINTS_PER_DECADE a decade."""
    nyquist = 0.5 / ts_s
    decades = math.log10(nyquist / low_hz)
    n = max(2, math.ceil(decades * POINTS_PER_DECADE) + 1)
    return np.asarray(np.logspace(math.log10(low_hz), math.log10(nyquist * 0.999), n), dtype=np.float64)


def prefilter(median_len: int, avg_len: int, z_inv: C128) -> C128:
    """G(z) of a moving median (as its delay) then a moving average, at z^-1 = z_inv."""
    median = z_inv ** ((median_len - 1) / 2) if median_len > 1 else np.ones_like(z_inv)
    average = sum(z_inv**k for k in range(avg_len)) / avg_len
    return np.asarray(median * average, dtype=np.complex128)


def _z_inv(freqs_hz: F64, ts_s: float) -> C128:
    return np.asarray(np.exp(-2j * np.pi * np.asarray(freqs_hz) * ts_s), dtype=np.complex128)


def _poly(coefs: tuple[float, ...], z_inv: C128) -> C128:
    return np.asarray(sum(c * z_inv**k for k, c in enumerate(coefs)), dtype=np.complex128)


def paths(b: float, windows: Windows, ts_s: float, freqs_hz: F64, ki: float = 0.0) -> tuple[C128, C128]:
    """H_g and H_a (complex, one per frequency): the output's response to the true angle through each path.
    windows: gyro median, gyro average, accelerometer median, accelerometer average lengths (samples); ki: the
    gyro-bias integrator's gain (1/s^2, 0 = the paper's filter)."""
    gyro_median_len, gyro_avg_len, accel_median_len, accel_avg_len = windows
    zi = _z_inv(freqs_hz, ts_s)
    path = Fusion(b, ki).paths(ts_s)
    den = _poly(path.den, zi)
    ts = float(np.float32(ts_s))
    gyro = _poly(path.num_gyro, zi) / den * (1.0 - zi) / ts * prefilter(gyro_median_len, gyro_avg_len, zi)
    accel = _poly(path.num_accel, zi) / den * prefilter(accel_median_len, accel_avg_len, zi)
    return np.asarray(gyro, dtype=np.complex128), np.asarray(accel, dtype=np.complex128)


def bare_crossover_hz(b: float, ts_s: float) -> float:
    """Where |H_g| = |H_a| without pre-filters: 2 sin(pi f Ts) = (1 - b) / b (Hz); Nyquist if b <= 0.5."""
    x = (1.0 - b) / (2.0 * b)
    return 0.5 / ts_s if x >= 1.0 else math.asin(x) / (math.pi * ts_s)


def crossover_hz(b: float, windows: Windows, ts_s: float, ki: float = 0.0) -> float:
    """Where |H_g| = |H_a| with the pre-filters (Hz), found by bisection from the bare crossover's bracket.

    The pre-filters barely change it (their magnitudes are near 1 that low), so it stays a function of b."""

    def gap(f: float) -> float:
        g, a = paths(b, windows, ts_s, np.array([f]), ki)
        return float(abs(g[0]) - abs(a[0]))

    f0 = bare_crossover_hz(b, ts_s)
    lo, hi = f0 / 4, min(f0 * 4, 0.5 / ts_s * 0.999)
    if gap(lo) > 0 or gap(hi) < 0:
        return f0  # no sign change in the bracket (b near 0 or 1): the bare value
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        if gap(mid) < 0:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


@dataclass(frozen=True, slots=True)
class Response:
    """A configuration's frequency response: per frequency (Hz), each path's and their sum's magnitude (dB)
    and phase (deg, unwrapped, negative = lag), and the crossover (Hz)."""

    freqs_hz: F64
    gyro_db: F64
    gyro_phase_deg: F64
    accel_db: F64
    accel_phase_deg: F64
    total_db: F64
    total_phase_deg: F64
    crossover_hz: float


def _db(h: C128) -> F64:
    return np.asarray(20.0 * np.log10(np.maximum(np.abs(h), 1e-12)), dtype=np.float64)


def _phase_deg(h: C128) -> F64:
    return np.asarray(np.degrees(np.unwrap(np.angle(h))), dtype=np.float64)


def response(b: float, windows: Windows, ts_s: float, freqs_hz: F64 | None = None, ki: float = 0.0) -> Response:
    """The response of one configuration at freqs_hz (default: frequencies_hz(ts_s))."""
    f = frequencies_hz(ts_s) if freqs_hz is None else np.asarray(freqs_hz, dtype=np.float64)
    g, a = paths(b, windows, ts_s, f, ki)
    total = g + a
    return Response(
        f,
        _db(g),
        _phase_deg(g),
        _db(a),
        _phase_deg(a),
        _db(total),
        _phase_deg(total),
        crossover_hz(b, windows, ts_s, ki),
    )


def response_record(r: Response) -> dict[str, object]:
    """The response as the tuning JSON holds it (units in the keys, 4 significant digits)."""

    def rounded(values: F64) -> list[float]:
        return [float(f"{v:.4g}") for v in values]

    return {
        "crossover_hz": float(f"{r.crossover_hz:.4g}"),
        "frequencies_hz": rounded(r.freqs_hz),
        "gyro_path_db": rounded(r.gyro_db),
        "gyro_path_phase_deg": rounded(r.gyro_phase_deg),
        "accel_path_db": rounded(r.accel_db),
        "accel_path_phase_deg": rounded(r.accel_phase_deg),
        "total_db": rounded(r.total_db),
        "total_phase_deg": rounded(r.total_phase_deg),
    }
