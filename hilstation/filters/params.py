"""The filter chain's parameters, on their own: the commands that only read, write or push them (calibrate,
export, report, verify) import this without the chain and the compiled recursions it runs on (filters/iir.py)."""

from __future__ import annotations

from dataclasses import dataclass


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
