"""The chain's parameters as a board holds them: parameter values (by schema id) to FilterParams."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from hilstation.filters.params import (
    ITG3200_TEMP_LSB_PER_DEGC,
    ITG3200_TEMP_OFFSET_DEGC,
    FilterParams,
    ThermalParams,
    Vec3,
)
from hilstation.protocol import PARAMS_BY_ID, PARAMS_BY_NAME, from_bits, to_bits
from hilstation.protocol.messages import DeviceInfo

AXES = ("x", "y", "z")


def gyro_tc_name(order: int, axis: str) -> str:
    """The parameter of the gyro bias' temperature coefficient of order 1..3 on axis x/y/z (params.toml)."""
    return f"gyro_tc{order}_{axis}_dps_per_c" + ("" if order == 1 else str(order))


def accel_tc_name(order: int, axis: str) -> str:
    """The parameter of the accelerometer offset's temperature coefficient of order 1..3 on axis x/y/z."""
    return f"accel_tc{order}_{axis}_g_per_c" + ("" if order == 1 else str(order))


def params_from_board(
    bits: Mapping[int, int],
    *,
    ts_s: float,
    gyro_lsb_per_dps: float,
    accel_lsb_per_g: float,
    temp_lsb_per_degc: float = ITG3200_TEMP_LSB_PER_DEGC,
    temp_offset_degc: float = ITG3200_TEMP_OFFSET_DEGC,
) -> FilterParams:
    """bits: parameter id -> value bits (a board's table, PARAM_GET replies). Ts in s, scales in LSB per unit;
    the temperature's scale (LSB/degC) and offset (degC at raw 0) as DEVICE_INFO gives them."""

    def v(name: str) -> float:
        spec = PARAMS_BY_NAME[name]
        return float(from_bits(spec.type, bits[spec.id]))

    def orders(name: Callable[[int, str], str]) -> tuple[Vec3, Vec3, Vec3]:
        c1, c2, c3 = ((v(name(k, "x")), v(name(k, "y")), v(name(k, "z"))) for k in (1, 2, 3))
        return (c1, c2, c3)

    thermal = ThermalParams(
        enable=v("thermal_enable") != 0,
        t_ref_c=v("thermal_t_ref_c"),
        t_min_c=v("thermal_t_min_c"),
        t_max_c=v("thermal_t_max_c"),
        gyro_c=orders(gyro_tc_name),
        accel_c=orders(accel_tc_name),
    )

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
        thermal=thermal,
        temp_lsb_per_degc=temp_lsb_per_degc,
        temp_offset_degc=temp_offset_degc,
    )


def params_from_values(
    values: Mapping[str, float],
    *,
    ts_s: float,
    gyro_lsb_per_dps: float,
    accel_lsb_per_g: float,
    temp_lsb_per_degc: float = ITG3200_TEMP_LSB_PER_DEGC,
    temp_offset_degc: float = ITG3200_TEMP_OFFSET_DEGC,
) -> FilterParams:
    """values: parameter name -> value (a record's `parameters`); a parameter it does not name takes the schema's
    default, as a board fresh from the firmware build would run it."""
    bits = {spec.id: spec.default_bits for spec in PARAMS_BY_ID.values()}
    for name, value in values.items():
        spec = PARAMS_BY_NAME.get(name)
        if spec is not None:
            bits[spec.id] = to_bits(spec.type, value)
    return params_from_board(
        bits,
        ts_s=ts_s,
        gyro_lsb_per_dps=gyro_lsb_per_dps,
        accel_lsb_per_g=accel_lsb_per_g,
        temp_lsb_per_degc=temp_lsb_per_degc,
        temp_offset_degc=temp_offset_degc,
    )


def params_of_device(bits: Mapping[int, int], info: DeviceInfo) -> FilterParams:
    """The chain a board runs: its parameter table (id -> bits) with the period and scales of its DEVICE_INFO."""
    return params_from_board(
        bits,
        ts_s=info.sample_period_us / 1e6,
        gyro_lsb_per_dps=info.gyro_lsb_per_dps,
        accel_lsb_per_g=info.accel_lsb_per_g,
        temp_lsb_per_degc=info.temp_lsb_per_degc,
        temp_offset_degc=info.temp_offset_degc,
    )
