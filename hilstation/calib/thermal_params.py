"""The thermal calibration as firmware parameters, and a constant measured at one temperature moved to T_ref (pure).

With thermal compensation on, the board subtracts gyro_bias_*_dps + c1 d + c2 d^2 + c3 d^3 (d = T - T_ref), so
the constants it holds are the bias and offsets at T_ref (docs/thermal.md). A warm-up's fit gives them there
directly. A later calibration without --thermal (a quick stationary capture at today's temperature, a tumble)
measures them at its own temperatures: they are moved to T_ref along the curve the board already holds, so the
curve's shape comes from the chamber and its level from today's turn-on bias."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from hilstation.calib.accel import UP_AXES
from hilstation.calib.thermal import ThermalFit
from hilstation.filters.board import accel_tc_name, gyro_tc_name
from hilstation.filters.params import ThermalParams
from hilstation.filters.thermal import thermal_offsets

AXES = ("x", "y", "z")


def thermal_parameters(th: ThermalFit, *, up: str) -> dict[str, float]:
    """The parameters that turn the board's compensation on with this fit: thermal_enable 1, T_ref, the range
    it covers, the coefficients (deg/s and g per degC^k), the gyro bias at T_ref (the fit's midline there) and
    the accelerometer offsets at T_ref (the midline reading there less 1 g along `up`, as a single-position
    offset is)."""
    out: dict[str, float] = {
        "thermal_enable": 1,
        "thermal_t_ref_c": th.t_ref_degc,
        "thermal_t_min_c": th.t_min_degc,
        "thermal_t_max_c": th.t_max_degc,
    }
    axis_up, sign = UP_AXES[up]
    for i, (g, a) in enumerate(zip(th.gyro.axes, th.accel.axes, strict=True)):
        name = AXES[i]
        out[f"gyro_bias_{name}_dps"] = g.at_ref
        out[f"accel_offset_{name}_g"] = a.at_ref - (sign if i == axis_up else 0.0)
        for k in (1, 2, 3):
            out[gyro_tc_name(k, name)] = g.coeffs[k - 1]
            out[accel_tc_name(k, name)] = a.coeffs[k - 1]
    return out


def at_ref(
    measured: Mapping[str, float], thermal: ThermalParams, temp_degc: npt.ArrayLike
) -> tuple[dict[str, float], bool]:
    """measured: gyro_bias_*_dps and/or accel_offset_*_g, each the mean over samples at temp_degc (degC, (N,)).
    With the board's compensation on, each moved to T_ref: less the mean of what the compensation subtracts
    at those temperatures. Returns the values and whether they were moved."""
    temps = np.asarray(temp_degc, dtype=np.float64)
    if not thermal.enable or temps.size == 0:
        return dict(measured), False
    gyro, accel, _ = thermal_offsets(thermal, temps)
    gyro_mean, accel_mean = gyro.mean(axis=0), accel.mean(axis=0)
    out = dict(measured)
    for i, name in enumerate(AXES):
        if f"gyro_bias_{name}_dps" in out:
            out[f"gyro_bias_{name}_dps"] -= float(gyro_mean[i])
        if f"accel_offset_{name}_g" in out:
            out[f"accel_offset_{name}_g"] -= float(accel_mean[i])
    return out, True
