"""The chain's parameters as a board holds them: parameter values (by schema id) to FilterParams."""

from __future__ import annotations

from collections.abc import Mapping

from hilstation.filters.params import FilterParams
from hilstation.protocol import PARAMS_BY_ID, PARAMS_BY_NAME, from_bits, to_bits


def params_from_board(
    bits: Mapping[int, int], *, ts_s: float, gyro_lsb_per_dps: float, accel_lsb_per_g: float
) -> FilterParams:
    """bits: parameter id -> value bits (a board's table, PARAM_GET replies). Ts in s, scales in LSB per unit."""

    def v(name: str) -> float:
        spec = PARAMS_BY_NAME[name]
        return float(from_bits(spec.type, bits[spec.id]))

    return FilterParams(
        b=v("cf_b"),
        gyro_median_len=int(v("gyro_median_len")),
        gyro_avg_len=int(v("gyro_avg_len")),
        accel_median_len=int(v("accel_median_len")),
        accel_avg_len=int(v("accel_avg_len")),
        gyro_bias_dps=(v("gyro_bias_x_dps"), v("gyro_bias_y_dps"), v("gyro_bias_z_dps")),
        accel_offset_g=(v("accel_offset_x_g"), v("accel_offset_y_g"), v("accel_offset_z_g")),
        ts_s=ts_s,
        gyro_lsb_per_dps=gyro_lsb_per_dps,
        accel_lsb_per_g=accel_lsb_per_g,
        fusion=int(v("fusion")),
        cf_ki=v("cf_ki"),
    )


def params_from_values(
    values: Mapping[str, float], *, ts_s: float, gyro_lsb_per_dps: float, accel_lsb_per_g: float
) -> FilterParams:
    """values: parameter name -> value (a record's `parameters`); a parameter it does not name takes the schema's
    default, as a board fresh from the firmware build would run it."""
    bits = {spec.id: spec.default_bits for spec in PARAMS_BY_ID.values()}
    for name, value in values.items():
        spec = PARAMS_BY_NAME.get(name)
        if spec is not None:
            bits[spec.id] = to_bits(spec.type, value)
    return params_from_board(bits, ts_s=ts_s, gyro_lsb_per_dps=gyro_lsb_per_dps, accel_lsb_per_g=accel_lsb_per_g)
