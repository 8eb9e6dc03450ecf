"""The calibration record's sections of a run's estimates (docs/calibration-record.md) and exports of the noise
terms (pure)."""

from __future__ import annotations

import math

from hilstation.calib.accel import MultiPosition
from hilstation.calib.allan import AllanCurve, NoiseFit
from hilstation.calib.calibrate import Stationary
from hilstation.calib.gyro import GyroAxis
from hilstation.calib.record_sections import (
    AccelFigures,
    AllanFigures,
    ExcludedSegment,
    GyroFigures,
    MultiPositionSection,
    RunSource,
    SinglePositionFigures,
    StationarySection,
    TemperatureFigures,
    TermFigures,
)
from hilstation.calib.record_thermal import (
    ThermalAxisFigures,
    ThermalBinsFigures,
    ThermalSection,
    ThermalSensorFigures,
)
from hilstation.calib.thermal import ThermalAxis, ThermalFit, ThermalSensor
from hilstation.units import G_MPS2, RAD_PER_DEG

# each term in the rate's units: Q rate*s, N rate*sqrt(s), B rate, K rate/sqrt(s), R rate/s (the rate is in deg/s
# for the gyro, in g for the accelerometer)
_UNITS = {"Q": "deg", "N": "deg/sqrt(s)", "B": "deg/s", "K": "deg/s/sqrt(s)", "R": "deg/s^2"}
_ACCEL_UNITS = {"Q": "g*s", "N": "g*sqrt(s)", "B": "g", "K": "g/sqrt(s)", "R": "g/s"}


def _terms(fit: NoiseFit, units: dict[str, str]) -> dict[str, TermFigures]:
    return {name: TermFigures(t.value, t.ci95, units[name], t.tau_range_s, t.note) for name, t in fit.terms.items()}


def _curve(curve: AllanCurve) -> AllanFigures:
    return AllanFigures(
        tuple(curve.tau_s.tolist()), tuple(curve.adev.tolist()), tuple(curve.lo.tolist()), tuple(curve.hi.tolist())
    )


def _gyro(g: GyroAxis) -> GyroFigures:
    return GyroFigures(
        g.bias_dps,
        g.bias_lsb,
        g.bias_ci95_dps,
        g.bias_ci95_naive_dps,
        g.sigma_dps,
        g.drift_deg,
        g.drift_after_bias_deg,
        g.max_abs_angle_after_bias_deg,
        g.arw_deg_per_sqrt_h,
        g.bias_instability_deg_per_h,
        g.rrw_deg_per_h_per_sqrt_h,
        g.quantization_deg,
        bias_ci95_reading=g.bias_reading.value,
        allan_terms=_terms(g.fit, _UNITS),
        allan=_curve(g.curve),
    )


def stationary_record(st: Stationary, source: RunSource) -> StationarySection:
    """The record's stationary section of a run's estimates; source: the capture they came from."""
    accel = {
        a.axis: AccelFigures(a.sigma_g, a.vrw_mps_per_sqrt_h, _terms(a.fit, _ACCEL_UNITS), _curve(a.curve))
        for a in st.accel
    }
    temp = None
    if st.temperature is not None:
        t = st.temperature
        temp = TemperatureFigures(t.range_degc, t.slope_dps_per_degc, t.slope_ci95_dps_per_degc, t.note)
    single = st.accel_offsets
    return StationarySection(
        source=source,
        duration_s=st.duration_s,
        used_segments=tuple((i.start, i.stop) for i in st.used),
        excluded_segments=tuple(ExcludedSegment((e.interval.start, e.interval.stop), e.reason) for e in st.excluded),
        gyro={g.axis: _gyro(g) for g in st.gyro},
        accel=accel,
        accel_single_position=SinglePositionFigures(single.up, single.offset_g, single.note),
        accel_pitch_sigma_deg=st.accel_pitch_sigma_deg,
        accel_roll_sigma_deg=st.accel_roll_sigma_deg,
        temperature=temp,
    )


def multi_record(mp: MultiPosition, source: RunSource) -> MultiPositionSection:
    """The record's multi_position section of a tumble run's fit; source: the capture it came from."""
    return MultiPositionSection(
        source=source,
        offset_g=mp.offset_g,
        scale_error=mp.scale_error,
        misalignment_deg=mp.misalignment_deg,
        offset_se_g=mp.offset_se_g,
        scale_se=mp.scale_se,
        misalignment_se_deg=mp.misalignment_se_deg,
        condition=mp.condition if math.isfinite(mp.condition) else None,
        notes=tuple(mp.notes),
        poses=mp.poses,
        residual_rms_mg=mp.residual_rms_mg,
        residual_max_mg=mp.residual_max_mg,
        residual_before_rms_mg=mp.residual_before_rms_mg,
        residuals_mg=tuple(mp.residuals_mg),
        pose_samples=tuple((i.start, i.stop) for i in mp.intervals),
    )


def _thermal_axis(a: ThermalAxis) -> ThermalAxisFigures:
    return ThermalAxisFigures(
        order=a.order,
        at_ref=a.at_ref,
        at_ref_ci95=a.at_ref_ci95,
        coeffs=a.coeffs,
        coeffs_ci95=a.coeffs_ci95,
        cv_rmse=a.cv_rmse,
        residual_rms=a.residual_rms,
        residual_max=a.residual_max,
        fit_p2p=a.fit_p2p,
        raw_p2p=a.raw_p2p,
        gap=a.gap,
        gap_max=a.gap_max,
    )


def _thermal_sensor(s: ThermalSensor) -> ThermalSensorFigures:
    x, y, z = (_thermal_axis(a) for a in s.axes)
    return ThermalSensorFigures(s.unit, (x, y, z))


def thermal_record(fit: ThermalFit) -> ThermalSection:
    """The record's thermal section of a warm-up's thermal fit (`calibrate --thermal`)."""
    b = fit.bins
    return ThermalSection(
        t_ref_degc=fit.t_ref_degc,
        t_min_degc=fit.t_min_degc,
        t_max_degc=fit.t_max_degc,
        range_degc=fit.range_degc,
        ramp_max_degc_per_min=fit.ramp_max_degc_per_min,
        samples=fit.samples,
        enough=fit.enough,
        notes=fit.notes,
        gyro=_thermal_sensor(fit.gyro),
        accel=_thermal_sensor(fit.accel),
        bins=ThermalBinsFigures(b.temp_degc, b.heating, b.n, b.gyro_dps, b.accel_g),
    )


def parameters_from(st: Stationary | None, mp: MultiPosition | None) -> dict[str, float]:
    """Firmware parameters ready to push: gyro biases, and accelerometer offsets (multi-position if fitted)."""
    out: dict[str, float] = {}
    if st is not None:
        for g in st.gyro:
            out[f"gyro_bias_{g.axis}_dps"] = g.bias_dps
        offsets = st.accel_offsets.offset_g
    else:
        offsets = (0.0, 0.0, 0.0)
    if mp is not None:
        offsets = mp.offset_g
    for axis, value in zip("xyz", offsets, strict=True):
        out[f"accel_offset_{axis}_g"] = value
    return out


def kalibr_random_walk_bound(curves: list[AllanCurve]) -> float:
    """Upper bound on K (the curves' units per sqrt(s)), the worst of the curves: sigma^2(tau) >= K^2 tau / 3 at
    every tau, so the +1/2 line through the longest cluster's upper 95% limit bounds K (one-sided 97.5%).
    Through the point itself it would fall below the truth whenever that point, on few degrees of freedom,
    came out low."""
    return max(float(c.hi[-1] * math.sqrt(3.0 / c.tau_s[-1])) for c in curves)


def kalibr_yaml(st: Stationary, *, rate_hz: float, topic: str = "/imu/data", thermal: bool = False) -> str:
    """Kalibr's imu.yaml: continuous-time noise densities and random walks in SI units.

    The noise density is N (the -1/2 line's value at tau = 1 s; per sqrt(s) is per sqrt(Hz)), the random
    walk is K. Where K's slope region is not reached, the value written is an upper bound from the curve: the
    +1/2 line through the longest cluster's upper 95% confidence limit; where N's is not, the shortest tau's
    reading. The comment says which. The worst of the three axes is taken, as Kalibr has one number per sensor.
    rostopic is the sensor_msgs/Imu topic of `hilstation convert --to ros1` (a capture's own /imu/sample is
    not sensor_msgs/Imu, which Kalibr reads). thermal: the record turns the board's thermal compensation on,
    which the file cannot hold: a comment says so.
    """

    def worst(values: list[float | None]) -> float | None:
        known = [v for v in values if v is not None]
        return max(known) if known else None

    rad = RAD_PER_DEG
    g_n = worst([g.fit.terms["N"].value for g in st.gyro])
    g_k = worst([g.fit.terms["K"].value for g in st.gyro])
    a_n = worst([a.fit.terms["N"].value for a in st.accel])
    a_k = worst([a.fit.terms["K"].value for a in st.accel])
    lines = ["# Kalibr IMU noise model, written by hilstation calibrate (continuous time, SI units)"]
    if thermal:
        lines.append(
            "# Kalibr has no temperature model: the board's thermal compensation (the record's thermal_*) is not"
            " here; give Kalibr bags made with `hilstation convert --calibrated`, which apply it"
        )
    entries = [
        ("accelerometer_noise_density", a_n, G_MPS2, "m/s^2/sqrt(Hz)", [a.curve for a in st.accel], False),
        ("accelerometer_random_walk", a_k, G_MPS2, "m/s^3/sqrt(Hz)", [a.curve for a in st.accel], True),
        ("gyroscope_noise_density", g_n, rad, "rad/s/sqrt(Hz)", [g.curve for g in st.gyro], False),
        ("gyroscope_random_walk", g_k, rad, "rad/s^2/sqrt(Hz)", [g.curve for g in st.gyro], True),
    ]
    for key, value, factor, unit, curves, is_rw in entries:
        if value is not None:
            lines.append(f"{key}: {value * factor:.6e}   # [{unit}] fitted")
        elif is_rw:
            lines.append(
                f"{key}: {kalibr_random_walk_bound(curves) * factor:.6e}   "
                f"# [{unit}] upper bound (97.5%): slope +1/2 not reached"
            )
        else:
            lines.append(
                f"{key}: {float(curves[0].adev[0] * math.sqrt(curves[0].tau_s[0])) * factor:.6e}"
                f"   # [{unit}] from the shortest tau: slope -1/2 not isolated"
            )
    lines.append(f"rostopic: {topic}")
    lines.append(f"update_rate: {rate_hz:.6g}   # [Hz]")
    return "\n".join(lines) + "\n"
