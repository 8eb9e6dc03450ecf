"""Gyro calibration figures from a stationary record (pure). Rates in deg/s, times in seconds."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.special import stdtrit

from hilstation.calib.allan import AllanCurve, NoiseFit, allan_curves, fit_noise

F64 = npt.NDArray[np.float64]
Z95 = 1.959964


@dataclass(frozen=True)
class GyroAxis:
    axis: str
    bias_dps: float
    bias_lsb: float
    bias_ci95_dps: float  # half-width: the fitted noise model's sd of a record-long mean, Student-t on its dof
    bias_ci95_naive_dps: float  # sigma / sqrt(N), shown for comparison
    sigma_dps: float  # std of the rate at the sample rate (N - 1 normalisation)
    drift_deg: float  # raw rate integrated over the run, bias not removed
    drift_after_bias_deg: float  # the same after removing the estimated bias (ends at 0 by construction)
    max_abs_angle_after_bias_deg: float
    curve: AllanCurve
    fit: NoiseFit

    @property
    def arw_deg_per_sqrt_h(self) -> float | None:
        n = self.fit.terms["N"].value
        return None if n is None else n * 60.0

    @property
    def bias_instability_deg_per_h(self) -> float | None:
        b = self.fit.terms["B"].value
        return None if b is None else b * 3600.0

    @property
    def rrw_deg_per_h_per_sqrt_h(self) -> float | None:
        k = self.fit.terms["K"].value
        return None if k is None else k * 3600.0 * 60.0

    @property
    def quantization_deg(self) -> float | None:
        return self.fit.terms["Q"].value


def gyro_axes(
    rate_dps: npt.ArrayLike, ts_s: float, lsb_per_dps: float, segments: Sequence[tuple[int, int]] | None = None
) -> list[GyroAxis]:
    """Everything per axis for rate_dps of shape (N, 3), from the samples of `segments` ((start, stop)
    ranges; default: all). Drift figures integrate the used samples one after the other."""
    whole = np.asarray(rate_dps, dtype=np.float64)
    spans = [(0, whole.shape[0])] if segments is None else list(segments)
    y = np.concatenate([whole[a:b] for a, b in spans]) if segments is not None else whole
    n = y.shape[0]
    duration_s = n * ts_s
    curves = allan_curves(whole, ts_s, segments=spans)
    out = []
    for j, axis in enumerate("xyz"):
        r = y[:, j]
        bias = float(r.mean())
        sigma = float(r.std(ddof=1))
        fit = fit_noise(curves[j])
        sd, dof = fit.mean_sd(duration_s)  # the mean's sd under the fitted noise model
        half = (float(stdtrit(dof, 0.975)) if math.isfinite(dof) else Z95) * sd
        angle = np.cumsum(r - bias) * ts_s
        out.append(
            GyroAxis(
                axis=axis,
                bias_dps=bias,
                bias_lsb=bias * lsb_per_dps,
                bias_ci95_dps=half,
                bias_ci95_naive_dps=Z95 * sigma / math.sqrt(n),
                sigma_dps=sigma,
                drift_deg=float(r.sum() * ts_s),
                drift_after_bias_deg=float(angle[-1]),
                max_abs_angle_after_bias_deg=float(np.max(np.abs(angle))),
                curve=curves[j],
                fit=fit,
            )
        )
    return out


@dataclass(frozen=True)
class TempSlope:
    range_degc: tuple[float, float]
    slope_dps_per_degc: tuple[float, float, float] | None
    note: str


def temperature_slope(
    rate_dps: npt.ArrayLike, temp_degc: npt.ArrayLike, ts_s: float, *, min_range_degc: float = 1.0, bin_s: float = 10.0
) -> TempSlope:
    """Bias against temperature: a straight line through bin averages, when the temperature moved enough."""
    y = np.asarray(rate_dps, dtype=np.float64)
    t = np.asarray(temp_degc, dtype=np.float64)
    lo, hi = float(t.min()), float(t.max())
    if hi - lo < min_range_degc:
        return TempSlope(
            (lo, hi),
            None,
            f"temperature moved {hi - lo:.2f} degC, less than {min_range_degc:g} degC: "
            "no slope can be told from the noise",
        )
    w = max(1, int(bin_s / ts_s))
    nb = y.shape[0] // w
    yb = y[: nb * w].reshape(nb, w, 3).mean(axis=1)
    tb = t[: nb * w].reshape(nb, w).mean(axis=1)
    slopes = tuple(float(np.polyfit(tb, yb[:, j], 1)[0]) for j in range(3))
    return TempSlope((lo, hi), (slopes[0], slopes[1], slopes[2]), f"least squares over {nb} bins of {bin_s:g} s")
