"""The chain's thermal compensation, in float32 and in the C core's order (firmware_proto/c/hs_filter.c):

    T = raw / temp_lsb_per_degc + temp_offset_degc,  d = clip(T, t_min, t_max) - t_ref
    rate -= ((c3 d + c2) d + c1) d,                   accel -= ((a3 d + a2) d + a1) d

The constants of the two polynomials are the chain's gyro_bias_dps and accel_offset_g (the bias and offsets at
t_ref). docs/thermal.md states what the board does outside [t_min, t_max]: compensates as at the nearer end and
flags the sample."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hilstation.filters.params import FilterParams, ThermalParams

F32Array = npt.NDArray[np.float32]
BoolArray = npt.NDArray[np.bool_]


def die_temperature_c(temp_raw_lsb: npt.ArrayLike, temp_lsb_per_degc: float, temp_offset_degc: float) -> F32Array:
    """The die temperature (degC, float32, shape of temp_raw_lsb) as the board computes it from its counts."""
    f32 = np.float32
    return np.asarray(temp_raw_lsb).astype(np.float32) / f32(temp_lsb_per_degc) + f32(temp_offset_degc)


def thermal_poly(coeffs: npt.ArrayLike, d_c: F32Array) -> F32Array:
    """((c3 d + c2) d + c1) d per axis in float32: coeffs (3 orders, 3 axes), d_c (B,) -> (B, 3)."""
    c = np.asarray(coeffs, dtype=np.float32)
    d = d_c[:, None]
    out: F32Array = ((c[2] * d + c[1]) * d + c[0]) * d
    return out


class ThermalCompensation:
    """Subtracts bias(T) - bias(t_ref) and offset(T) - offset(t_ref) in place; a no-op when not enabled."""

    def __init__(self, params: FilterParams) -> None:
        th = params.thermal
        f32 = np.float32
        self.enable = th.enable
        self._t_ref, self._t_min, self._t_max = f32(th.t_ref_c), f32(th.t_min_c), f32(th.t_max_c)
        self._gyro_c = np.asarray(th.gyro_c, dtype=np.float32)
        self._accel_c = np.asarray(th.accel_c, dtype=np.float32)
        self._temp_scale = (params.temp_lsb_per_degc, params.temp_offset_degc)

    def offsets(self, temp_raw_lsb: npt.ArrayLike) -> tuple[F32Array, F32Array, BoolArray]:
        """bias(T) - bias(t_ref) (deg/s) and offset(T) - offset(t_ref) (g), (B, 3) float32 each, and which
        samples were clipped (B,), for the die temperature's counts (B,). Only when enabled."""
        temp_c = np.atleast_1d(die_temperature_c(temp_raw_lsb, *self._temp_scale))
        clipped = (temp_c < self._t_min) | (temp_c > self._t_max)
        # the C core's if/else if: below t_min wins (they differ only for t_min > t_max, refused by push/plan.py)
        d = np.where(temp_c < self._t_min, self._t_min, np.where(temp_c > self._t_max, self._t_max, temp_c))
        d = (d - self._t_ref).astype(np.float32)
        return thermal_poly(self._gyro_c, d), thermal_poly(self._accel_c, d), clipped

    def apply(self, temp_raw_lsb: npt.ArrayLike | None, rate_dps: F32Array, accel_g: F32Array) -> BoolArray:
        """rate_dps, accel_g: (B, 3) float32, compensated in place; returns thermal_clipped (B,)."""
        n = rate_dps.shape[0]
        if not self.enable:
            return np.zeros(n, dtype=np.bool_)
        if temp_raw_lsb is None:
            raise ValueError("thermal compensation is on: the chain needs the die temperature's counts")
        if np.shape(temp_raw_lsb) != (n,):
            raise ValueError(f"temp_raw_lsb has shape {np.shape(temp_raw_lsb)}, the block {n} samples")
        gyro, accel, clipped = self.offsets(temp_raw_lsb)
        rate_dps -= gyro
        accel_g -= accel
        return clipped


def thermal_offsets(
    thermal: ThermalParams, temp_c: npt.ArrayLike
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], BoolArray]:
    """What the compensation subtracts, in float64 for analysis (convert, plots): the gyro's bias(T) - bias(t_ref)
    (deg/s, (N, 3)), the accelerometer's offset(T) - offset(t_ref) (g, (N, 3)) and which samples lay outside
    [t_min_c, t_max_c] (N,), for die temperatures temp_c (degC, (N,)). Zeros when not enabled."""
    t = np.asarray(temp_c, dtype=np.float64)
    n = t.shape[0]
    if not thermal.enable:
        return np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n, dtype=np.bool_)
    clipped = (t < thermal.t_min_c) | (t > thermal.t_max_c)
    d = (np.clip(t, thermal.t_min_c, thermal.t_max_c) - thermal.t_ref_c)[:, None]
    g, a = np.asarray(thermal.gyro_c, dtype=np.float64), np.asarray(thermal.accel_c, dtype=np.float64)
    return ((g[2] * d + g[1]) * d + g[0]) * d, ((a[2] * d + a[1]) * d + a[0]) * d, clipped
