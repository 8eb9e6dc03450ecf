"""Gyro calibration figures from a stationary record (pure). Rates in deg/s, times in seconds."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from hilstation.calib.allan import AllanCurve, NoiseFit, allan_curves, fit_noise
from hilstation.calib.noise_posterior import BiasInterval, bias_interval
from hilstation.calib.readings import BiasReading, two_readings
from hilstation.calib.stationary import join

F64 = npt.NDArray[np.float64]
Z95 = 1.959964


@dataclass(frozen=True)
class GyroAxis:
    axis: str
    bias_dps: float
    bias_lsb: float
    bias_ci95_dps: float  # half-width under the fitted noise model and its uncertainty (calib/noise_posterior.py)
    bias_ci95_naive_dps: float  # sigma / sqrt(N), shown for comparison
    sigma_dps: float  # std of the rate at the sample rate (N - 1 normalisation)
    drift_deg: float  # raw rate integrated over the run, bias not removed
    drift_after_bias_deg: float  # the same after removing the estimated bias (ends at 0 by construction)
    max_abs_angle_after_bias_deg: float
    curve: AllanCurve
    fit: NoiseFit
    bias_reading: BiasReading = BiasReading.FLICKER  # what the interval assumes of the slow noise (calib/readings.py)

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
    y = whole if _covers(spans, whole.shape[0]) else join(whole, spans)  # spans end to end need no copy
    n = y.shape[0]
    duration_s = n * ts_s
    curves = allan_curves(whole, ts_s, segments=spans)
    out = []
    for j, axis in enumerate("xyz"):
        r = y[:, j]
        bias = float(r.mean())
        sigma = float(r.std(ddof=1))
        fit = fit_noise(curves[j])
        interval = bias_interval(curves[j], fit.coefficients["Q"] ** 2, fit.coefficients["N"] ** 2, duration_s)
        fit = _flicker_only_where_told(fit, curves[j], interval)
        angle = np.cumsum(r - bias) * ts_s
        out.append(
            GyroAxis(
                axis=axis,
                bias_dps=bias,
                bias_lsb=bias * lsb_per_dps,
                bias_ci95_dps=interval.half_width,
                bias_ci95_naive_dps=Z95 * sigma / math.sqrt(n),
                sigma_dps=sigma,
                drift_deg=float(r.sum() * ts_s),
                drift_after_bias_deg=float(angle[-1]),
                max_abs_angle_after_bias_deg=float(np.max(np.abs(angle))),
                curve=curves[j],
                fit=fit,
                bias_reading=interval.reading,
            )
        )
    return out


def _flicker_only_where_told(fit: NoiseFit, curve: AllanCurve, interval: BiasInterval) -> NoiseFit:
    """The fit with bias instability withheld where the curve does not tell flicker from a random walk: a
    plateau of the last octaves that a walk would make as well is no bias instability (a board without any
    was reported 2.16 deg/h). The note says what the excess could be and how long a record would tell."""
    b = fit.terms["B"]
    if b.value is None or interval.reading is BiasReading.FLICKER:
        return fit
    readings = two_readings(curve)
    b_dps, k_dps, tells_s = readings.b, readings.k, readings.record_that_tells_s()
    longer = (
        f"a record of about {tells_s / 3600:.2g} h would tell"
        if tells_s
        else "no record 1,000 times as long would tell"
    )
    note = (
        f"slope 0 not told apart from +0.5: the excess at the longest taus is flicker of B {b_dps * 3600:.3g} deg/h "
        f"or a rate random walk of K {k_dps * 3600 * 60:.3g} deg/h/sqrt(h) as well; {longer}"
    )
    return replace(fit, terms={**fit.terms, "B": replace(b, value=None, ci95=None, note=note)})


def _covers(spans: Sequence[tuple[int, int]], n: int) -> bool:
    """Whether the spans lie end to end from 0 to n."""
    at = 0
    for a, b in spans:
        if a != at:
            return False
        at = b
    return at == n


@dataclass(frozen=True)
class TempSlope:
    range_degc: tuple[float, float]
    slope_dps_per_degc: tuple[float, float, float] | None
    note: str
    slope_ci95_dps_per_degc: tuple[float, float, float] | None = None  # half-widths


def _x2lnx(x: F64) -> F64:
    """x^2 ln x, 0 at x = 0."""
    return np.where(x > 0, x * x * np.log(np.maximum(x, 1.0)), 0.0)


def bin_structure(lags: npt.ArrayLike, bin_s: float, fit: NoiseFit) -> F64:
    """Structure function of the bin means of noise with the fitted model: E[(e[i + k] - e[i])^2] at lag k
    bins of bin_s, exact for each term. White: 2 N^2 / bin (k >= 1); rate random walk: K^2 bin (k - 1/3);
    flicker (one-sided spectrum B^2 / (pi f), flat Allan variance (2 ln 2 / pi) B^2): (2 B^2 / pi) g(k) with
    g(k) = ((k+1)^2 ln(k+1) + (k-1)^2 ln(k-1) - 2 k^2 ln k) / 2, which is 2 ln 2 at k = 1."""
    k = np.asarray(lags, dtype=np.float64)
    n2, b2, k2 = (fit.coefficients[name] ** 2 for name in ("N", "B", "K"))
    g = (_x2lnx(k + 1) + _x2lnx(np.abs(k - 1)) - 2 * _x2lnx(k)) / 2
    d = 2 * n2 / bin_s + k2 * bin_s * (k - 1 / 3) + 2 * b2 / math.pi * g
    return np.asarray(np.where(k >= 1, d, 0.0), dtype=np.float64)


def _projection_variance(weights: F64, bin_s: float, fit: NoiseFit) -> float:
    """Variance of sum(weights * e), e the bin means of the fitted noise, for weights summing to 0:
    -1/2 sum_ij w_i w_j D(|i - j|) with D the bins' structure function (so the bias and the start of a random
    walk drop out)."""
    c = np.correlate(weights, weights, mode="full")[weights.size - 1 :]  # c[k] = sum_i w[i] w[i + k]
    d = bin_structure(np.arange(weights.size), bin_s, fit)
    return max(0.0, -float(np.dot(d[1:], c[1:])))


def _slope_with_interval(
    temp_bins: F64, rate_bins: F64, rate: F64, temp: F64, *, ts_s: float, bin_s: float
) -> tuple[float, float]:
    """Least-squares slope of the bin means and its 95% half-width from the noise of the rate with that slope
    taken out (its own Allan curve and fit): the slow noise (flicker, random walk) that a slow temperature
    change cannot be told from is what decides it."""
    tc = temp_bins - temp_bins.mean()
    sxx = float(np.dot(tc, tc))
    slope = float(np.dot(tc, rate_bins - rate_bins.mean()) / sxx)
    residual = rate - slope * (temp - temp.mean())
    fit = fit_noise(allan_curves(residual, ts_s)[0])
    var = _projection_variance(tc / sxx, bin_s, fit)
    return slope, Z95 * math.sqrt(var)


def temperature_slope(
    rate_dps: npt.ArrayLike, temp_degc: npt.ArrayLike, ts_s: float, *, min_range_degc: float = 1.0, bin_s: float = 10.0
) -> TempSlope:
    """Bias against temperature: a straight line through bin averages, with its 95% interval, when the
    temperature moved enough ("range too small" otherwise)."""
    y = np.asarray(rate_dps, dtype=np.float64)
    t = np.asarray(temp_degc, dtype=np.float64)
    lo, hi = float(t.min()), float(t.max())
    if hi - lo < min_range_degc:
        return TempSlope(
            (lo, hi),
            None,
            f"range too small: the temperature moved {hi - lo:.2f} degC, less than {min_range_degc:g} degC; "
            "no slope can be told from the noise",
        )
    w = max(1, int(bin_s / ts_s))
    nb = y.shape[0] // w
    yb = y[: nb * w].reshape(nb, w, 3).mean(axis=1)
    tb = t[: nb * w].reshape(nb, w).mean(axis=1)
    fits = [
        _slope_with_interval(tb, yb[:, j], y[: nb * w, j], t[: nb * w], ts_s=ts_s, bin_s=w * ts_s) for j in range(3)
    ]
    return TempSlope(
        (lo, hi),
        (fits[0][0], fits[1][0], fits[2][0]),
        f"least squares over {nb} bins of {bin_s:g} s; 95% intervals from the residual rate's noise model",
        (fits[0][1], fits[1][1], fits[2][1]),
    )


def bias_readings_text(axes: Sequence[GyroAxis]) -> str:
    """What the bias intervals assume of the slow noise, axes grouped by reading: "x, y flicker; z random walk
    hidden under white noise" (for the CLI's and the TUI's tables)."""
    groups: dict[str, list[str]] = {}
    for g in axes:
        groups.setdefault(g.bias_reading.value, []).append(g.axis)
    return "; ".join(f"{', '.join(names)} {reading}" for reading, names in groups.items())
