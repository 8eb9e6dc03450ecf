"""The filter chain's parameters, on their own: the commands that only read, write or push them (calibrate,
export, report, verify) import this without the chain and the compiled recursions it runs on (filters/iir.py)."""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)
# the ITG-3200's die temperature (datasheet sect. 3.1: 280 LSB/degC, -13200 LSB at 35 degC), as float32 in
# DEVICE_INFO: T = raw / 280 + 82.142857
ITG3200_TEMP_LSB_PER_DEGC = 280.0
ITG3200_TEMP_OFFSET_DEGC = 35.0 + 13200.0 / 280.0


@dataclass(frozen=True, slots=True)
class ThermalParams:
    """The thermal compensation (params.toml thermal_*): with `enable`, the bias and offsets are polynomials of
    the die temperature T (degC) about t_ref_c, T clipped to [t_min_c, t_max_c]:
    bias(T) = gyro_bias_dps + c1 d + c2 d^2 + c3 d^3, d = clip(T) - t_ref_c. gyro_c[k][axis] multiplies
    d^(k+1) (deg/s per degC^(k+1)); accel_c likewise (g per degC^(k+1))."""

    enable: bool = False
    t_ref_c: float = 25.0
    t_min_c: float = -40.0
    t_max_c: float = 85.0
    gyro_c: tuple[Vec3, Vec3, Vec3] = (ZERO3, ZERO3, ZERO3)
    accel_c: tuple[Vec3, Vec3, Vec3] = (ZERO3, ZERO3, ZERO3)


@dataclass(frozen=True, slots=True)
class FilterParams:
    """Everything the chain needs. Lengths in samples, b dimensionless, Ts in seconds."""

    b: float = 0.985
    gyro_median_len: int = 5
    gyro_avg_len: int = 5
    accel_median_len: int = 5
    accel_avg_len: int = 5
    gyro_bias_dps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_offset_g: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ts_s: float = 0.01
    gyro_lsb_per_dps: float = 14.375
    accel_lsb_per_g: float = 256.0
    fusion: int = 0  # 0: the paper's complementary filter; 1: with the gyro-bias integrator (params.toml)
    cf_ki: float = 0.0  # fusion 1's integrator gain, 1/s^2
    thermal: ThermalParams = ThermalParams()
    temp_lsb_per_degc: float = ITG3200_TEMP_LSB_PER_DEGC  # the die temperature's counts (DEVICE_INFO)
    temp_offset_degc: float = ITG3200_TEMP_OFFSET_DEGC
