"""The complementary filter alpha(k) = b*(alpha(k-1) + omega(k)*Ts) + (1-b)*alpha_A(k), and its variant with
a gyro-bias integrator (the firmware's fusion 1, Mahony-style):

    alpha(k) = b*(alpha(k-1) + (omega(k) - beta(k-1))*Ts) + (1-b)*alpha_A(k)
    beta(k)  = beta(k-1) + ki*Ts*(alpha(k) - alpha_A(k))
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hilstation.filters.iir import lfilter, lfiltic_outputs

F32Array = npt.NDArray[np.float32]


class ComplementaryFilter:
    """One angle. After a reset the filter starts at the first accelerometer angle (no settling from 0).

    Time constant tau = b*Ts/(1-b): 0.657 s for b = 0.985 at Ts = 0.01 s.
    The recurrence runs in float64 (lfilter, filters/iir.py); the firmware runs it in float32, and the two agree
    to well under 1e-4 deg over an hour (docs/filter-chain.md).
    """

    def __init__(self, b: float, ts_s: float, fusion: int = 0, ki: float = 0.0) -> None:
        if not 0.0 <= b < 1.0:
            raise ValueError(f"b must be in [0, 1), got {b}")
        if fusion not in (0, 1):
            raise ValueError(f"fusion must be 0 or 1, got {fusion}")
        if not ki >= 0.0:
            raise ValueError(f"ki must be >= 0, got {ki}")
        self.b = float(np.float32(b))
        self.ts_s = float(np.float32(ts_s))
        self.fusion = fusion
        self.ki = float(np.float32(ki))
        self._alpha: float | None = None
        self._bias_dps = 0.0  # beta, fusion 1's estimate of the rate's remaining bias

    def reset(self) -> None:
        self._alpha = None
        self._bias_dps = 0.0

    def start_at(self, angle_deg: float, bias_dps: float = 0.0) -> None:
        """Continue from this angle as the last output (e.g. a device's reported angle, to follow it) and, for
        fusion 1, this bias estimate."""
        self._alpha = float(angle_deg)
        self._bias_dps = float(bias_dps)

    def continue_from(self, other: ComplementaryFilter) -> None:
        """Take over the other filter's angle (a new b or ki applies from the next sample on) and, for the same
        fusion stage, its bias estimate (a new stage starts its estimate at 0, as the firmware does)."""
        self._alpha = other.angle_deg
        self._bias_dps = other.bias_dps if other.fusion == self.fusion else 0.0

    @property
    def bias_dps(self) -> float:
        """fusion 1's bias estimate beta (deg/s); 0 for fusion 0."""
        return self._bias_dps

    @property
    def angle_deg(self) -> float | None:
        """The last output, or None before the first sample."""
        return self._alpha

    def process(self, rate_dps: npt.ArrayLike, accel_angle_deg: npt.ArrayLike) -> F32Array:
        """rate_dps, accel_angle_deg: shape (B,). Returns the filtered angle in degrees, float32, shape (B,)."""
        w = np.asarray(rate_dps, dtype=np.float64)
        a = np.asarray(accel_angle_deg, dtype=np.float64)
        if w.shape[0] == 0:
            return np.zeros(0, dtype=np.float32)
        if self._alpha is None:
            self._alpha = float(a[0])
        if self.fusion == 1:
            return self._process_bias(w, a, self._alpha)
        b = self.b
        drive = b * w * self.ts_s + (1.0 - b) * a
        out, _ = lfilter([1.0], [1.0, -b], drive, [b * self._alpha])
        self._alpha = float(out[-1])
        result: F32Array = out.astype(np.float32)
        return result

    def _process_bias(self, w: npt.NDArray[np.float64], a: npt.NDArray[np.float64], alpha0: float) -> F32Array:
        """fusion 1 over a block: linear in (w, a), so the output is each input through its path from rest
        plus the free response of the state (alpha, beta) it starts from (hilstation/tune/fusion.py has
        the paths); float64, like the plain filter."""
        b, ts = self.b, self.ts_s
        c = self.ki * ts
        den = [1.0, -(1.0 + b - b * ts * c), b]
        beta0 = self._bias_dps
        at_rest = np.zeros(2)
        gyro_path = lfilter([b * ts, -b * ts], den, w, at_rest)[0]
        out = gyro_path + lfilter([1.0 - b, b * ts * c - (1.0 - b)], den, a, at_rest)[0]
        free0 = b * alpha0 - b * ts * beta0  # the state's own next output, inputs aside
        free = np.empty(w.shape[0])
        free[0] = free0
        if w.shape[0] > 1:  # the free response follows the denominator's recurrence from (free0, alpha0)
            zi = lfiltic_outputs(den, [free0, alpha0])
            free[1:] = lfilter([1.0], den, np.zeros(w.shape[0] - 1), zi)[0]
        out += free
        self._alpha = float(out[-1])
        self._bias_dps = beta0 + c * float(np.sum(out - a))
        result: F32Array = out.astype(np.float32)
        return result
