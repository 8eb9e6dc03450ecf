"""The fusion stage of a tuning candidate as two linear paths (pure).

The complementary filter alpha(k) = b (alpha(k-1) + omega(k) Ts) + (1 - b) alpha_A(k) is linear in its two
inputs, so its output is the sum of a gyro path (the rate, deg/s, through H_g) and an accelerometer path (the
accelerometer angle, deg, through H_a), sharing one denominator. The tuner filters each pre-filtered signal
through its path once per setting and combines every pair afterwards. The firmware's arithmetic is kept: b and
Ts are float32 values, the recursion runs in float64, and the filter starts at the first accelerometer angle
(the accelerometer path at rest on it, the gyro path at zero).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.filters.iir import lfilter_zi
from hilstation.filters.recursive import lfilter_rows, lfilter_rows_sums

F64 = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PathFilter:
    """Numerators of the gyro and accelerometer paths over a shared denominator, coefficients of z^-1."""

    num_gyro: tuple[float, ...]
    num_accel: tuple[float, ...]
    den: tuple[float, ...]

    def gyro(self, rate_dps: F64, zi: F64 | None = None) -> tuple[F64, F64]:
        """rate_dps (R, B) through the gyro path from state zi (R, order; None = at rest at zero): (output deg,
        final state)."""

        if zi is None:
            zi = np.zeros((rate_dps.shape[0], len(self.den) - 1))
        return lfilter_rows(self.num_gyro, self.den, rate_dps, zi)

    def accel(self, angle_deg: F64, zi: F64 | None = None) -> tuple[F64, F64]:
        """angle_deg (R, B) through the accelerometer path from state zi (None = at rest on each row's first
        angle, as the firmware starts): (output deg, final state)."""

        return lfilter_rows(self.num_accel, self.den, angle_deg, self._accel_start(angle_deg, zi))

    def accel_sums(self, angle_deg: F64, zi: F64 | None = None) -> tuple[F64, F64, F64, F64]:
        """accel, and each row's sum of the output and of its square (R,), deg and deg^2, in the same pass."""

        return lfilter_rows_sums(self.num_accel, self.den, angle_deg, self._accel_start(angle_deg, zi))

    def _accel_start(self, angle_deg: F64, zi: F64 | None) -> F64:
        return np.outer(angle_deg[:, 0], self.rest_state()) if zi is None else zi

    def decay_samples(self, below: float = 1e-17) -> int:
        """After how many samples the paths' impulse responses have decayed below `below` of their start."""
        radius = float(np.max(np.abs(np.roots(self.den)))) if len(self.den) > 1 else 0.0
        if radius <= 0.0:
            return len(self.num_gyro) + 1
        return int(np.ceil(np.log(below) / np.log(radius))) + len(self.den) + len(self.num_gyro)

    def rest_state(self) -> F64:
        """The accelerometer path's state at rest on a unit angle (its DC gain is 1)."""
        num = np.asarray(self.num_accel + (0.0,) * (len(self.den) - len(self.num_accel)))
        return np.asarray(lfilter_zi(num, self.den), dtype=np.float64)


@dataclass(frozen=True, slots=True)
class Fusion:
    """One setting of the fusion stage: the complementary filter's constant b (dimensionless, in [0, 1)) and
    the gain ki (1/s^2) of its gyro-bias integrator; ki 0 is the paper's filter.

    With ki > 0 (the firmware's fusion 1, Mahony-style): the rate is corrected by an estimated bias,
        alpha(k) = b (alpha(k-1) + (omega(k) - beta(k-1)) Ts) + (1 - b) alpha_A(k)
        beta(k)  = beta(k-1) + ki Ts (alpha(k) - alpha_A(k)),
    both linear in (omega, alpha_A), with c = ki Ts:
        H_g = b Ts (1 - z^-1) / D,   H_a = ((1 - b) + (b Ts c - (1 - b)) z^-1) / D,
        D = 1 - (1 + b - b Ts c) z^-1 + b z^-2.
    H_g has no gain at 0 Hz: a constant gyro bias leaves the angle alone; H_g + H_a (1 - z^-1) / Ts = 1 on
    the true angle, as a complementary filter must."""

    b: float
    ki: float = 0.0

    def paths(self, ts_s: float) -> PathFilter:
        """The two paths at sample period ts_s, with the firmware's float32 b, Ts and ki."""
        b = float(np.float32(self.b))
        ts = float(np.float32(ts_s))
        if self.ki == 0.0:
            return PathFilter((b * ts,), (1.0 - b,), (1.0, -b))
        c = float(np.float32(self.ki)) * ts
        return PathFilter(
            (b * ts, -b * ts),
            (1.0 - b, b * ts * c - (1.0 - b)),
            (1.0, -(1.0 + b - b * ts * c), b),
        )

    @property
    def label(self) -> str:
        return f"b {self.b:g}" if self.ki == 0.0 else f"b {self.b:g} ki {self.ki:g}"
