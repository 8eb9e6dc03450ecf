"""Named sensor profiles: every number of the simulated ITG-3200 + ADXL345, read from a TOML file.

A profile is a frozen value (SensorProfile). Its TOML file documents the schema at the top and the
source of every number (datasheet section, the seed paper, or a derivation); docs/sim-sensor-models.md
explains the models the numbers feed. Every key is required and unknown keys are refused, so a typo
cannot silently fall back to a default. One table is optional as a whole: [thermal] (the bias's curvature,
hysteresis and lag over temperature; hilstation/sim/thermal.py); a profile without it keeps a linear tempco,
and when it is there every one of its keys is required.

Search order for a bare name: hilstation/sim/profiles/<name>.toml (an installed wheel), then
<repo>/calibration/profiles/<name>.toml (an editable checkout).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hilstation.errors import UsageError
from hilstation.user_files import parse_toml

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

PROFILE_DIRS: tuple[Path, ...] = (
    Path(__file__).resolve().parent / "profiles",
    Path(__file__).resolve().parents[2] / "calibration" / "profiles",
)


@dataclass(frozen=True, slots=True)
class GyroModel:
    """ITG-3200. Rates in deg/s, counts in LSB, times in seconds, temperatures in degC."""

    sensitivity_lsb_per_dps: float
    range_lsb: int  # output saturates at +-range_lsb
    dlpf_bandwidth_hz: tuple[float, ...]  # -3 dB bandwidth per DLPF_CFG value (index = cfg)
    dlpf_order: int  # Butterworth order of the model of the digital low-pass
    bias_dps: Vec3  # constant zero-rate offset at temperature.reference_c
    scale_error: Vec3  # sensitivity = nominal * (1 + e), dimensionless
    cross_axis: Mat3  # off-diagonal coupling, dimensionless (diagonal must be 0)
    arw_dps_rthz: Vec3  # white rate noise N (Allan deviation at 1 s), deg/s/sqrt(Hz)
    bias_instability_dps: Vec3  # Gauss-Markov sigma, deg/s
    bias_instability_tau_s: float  # Gauss-Markov correlation time
    rrw_dps_rts: Vec3  # rate random walk K, deg/s/sqrt(s)
    tempco_dps_per_c: Vec3  # bias temperature coefficient
    spike_probability: float  # per output read
    spike_min_lsb: int  # spike offset magnitude range
    spike_max_lsb: int


@dataclass(frozen=True, slots=True)
class AccelModel:
    """ADXL345 in full resolution. Specific force in g, counts in LSB, times in seconds."""

    sensitivity_lsb_per_g: float
    range_min_lsb: int
    range_max_lsb: int
    offset_g: Vec3  # 0 g offset at temperature.reference_c
    scale_error: Vec3
    cross_axis: Mat3
    vrw_g_rthz: Vec3  # white noise density N: per-sample sigma = N * sqrt(max(rate, vrw_min_rate_hz))
    vrw_min_rate_hz: float  # below this output data rate the noise in LSB stops falling
    wander_g: Vec3  # coloured (first-order Gauss-Markov) component, sigma in g
    wander_tau_s: float  # its correlation time
    offset_tempco_g_per_c: Vec3
    spike_probability: float
    spike_min_lsb: int
    spike_max_lsb: int


@dataclass(frozen=True, slots=True)
class TemperatureModel:
    """Die temperature (ITG-3200 sensor) over time and its counts: raw = offset_lsb + (T - offset_at_c) * lsb_per_c."""

    lsb_per_c: float
    offset_lsb: float
    offset_at_c: float
    start_c: float  # at power-up
    warmup_rise_c: float  # self-heating: T = start + rise * (1 - exp(-t / warmup_tau_s)) + wander
    warmup_tau_s: float
    wander_c: float  # Gauss-Markov sigma
    wander_tau_s: float
    noise_c: float  # white noise of each temperature reading
    reference_c: float  # where gyro.bias_dps and accel.offset_g hold


@dataclass(frozen=True, slots=True)
class ThermalModel:
    """The bias's behaviour over temperature beyond the linear tempco (hilstation/sim/thermal.py): per axis,
    bias = c0 + c1 d + c2 d^2 + c3 d^3 + h s with d = T_structure - temperature.reference_c, where T_structure
    lags the die temperature by lag_s and s in [-1, 1] is the hysteresis branch (a play operator of width
    hysteresis_width_c on T_structure). c0, c1 are [gyro] bias_dps, tempco_dps_per_c ([accel] offset_g,
    offset_tempco_g_per_c)."""

    gyro_c2_dps_per_c2: Vec3  # quadratic bias term about reference_c
    gyro_c3_dps_per_c3: Vec3  # cubic bias term
    accel_c2_g_per_c2: Vec3  # the same for the accelerometer's 0 g offset
    accel_c3_g_per_c3: Vec3
    gyro_hysteresis_dps: Vec3  # h: half the gap between the heating (s = +1) and the cooling (s = -1) branch
    accel_hysteresis_g: Vec3
    hysteresis_width_c: float  # degC of travel after a reversal for the branch to switch fully (s: -1 -> +1)
    lag_s: float  # first-order lag of the MEMS structure behind the die sensor; 0 = none


@dataclass(frozen=True, slots=True)
class MountingModel:
    """How far the board sits from level on the bench (degrees, same convention as the tilt formulas)."""

    roll_deg: float
    pitch_deg: float


@dataclass(frozen=True, slots=True)
class SensorProfile:
    """One named simulated board: every number its sensor models use."""

    name: str
    description: str
    source: str  # the TOML file it came from
    gyro: GyroModel
    accel: AccelModel
    temperature: TemperatureModel
    mounting: MountingModel
    thermal: ThermalModel | None = None  # the optional [thermal] table; None: the bias is linear in temperature


def available_profiles() -> list[str]:
    """The profile names that load_profile() finds, sorted."""
    names = {p.stem for d in PROFILE_DIRS if d.is_dir() for p in d.glob("*.toml")}
    return sorted(names)


def load_profile(name_or_path: str) -> SensorProfile:
    """A profile by name (searched in PROFILE_DIRS) or by the path of a .toml file.

    Raises UsageError for an unknown name, a missing file, bad TOML or a bad value, naming the file and key.
    """
    if name_or_path.endswith(".toml"):
        path = Path(name_or_path)
        if not path.is_file():
            raise UsageError(f"sensor profile file {path} does not exist")
    else:
        found = [d / f"{name_or_path}.toml" for d in PROFILE_DIRS if (d / f"{name_or_path}.toml").is_file()]
        if not found or "/" in name_or_path or "\\" in name_or_path:
            available = ", ".join(available_profiles()) or "none found"
            raise UsageError(f"unknown sensor profile {name_or_path!r} (available: {available})")
        path = found[0]
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"sensor profile {path}: {exc}") from exc
    data = parse_toml(text, source=f"sensor profile {path}", what="a sensor profile")
    return _parse(data, path)


# -- parsing and validation ---------------------------------------------------------------------------


class _Table:
    """One TOML table, read key by key; every read is checked and every key must be read."""

    def __init__(self, data: Any, where: str, path: Path) -> None:
        if not isinstance(data, dict):
            raise UsageError(f"sensor profile {path}: [{where}] must be a table")
        self.data: dict[str, Any] = data
        self.where = where
        self.path = path
        self.used: set[str] = set()

    def fail(self, key: str, what: str) -> UsageError:
        prefix = f"[{self.where}]." if self.where else ""
        return UsageError(f"sensor profile {self.path}: {prefix}{key} {what}")

    def raw(self, key: str) -> Any:
        if key not in self.data:
            raise self.fail(key, "is missing")
        self.used.add(key)
        return self.data[key]

    def text(self, key: str) -> str:
        value = self.raw(key)
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, got {value!r}")
        return value

    def num(self, key: str, *, low: float = -math.inf, high: float = math.inf, low_open: bool = False) -> float:
        value = self.raw(key)
        return self._check(key, value, low, high, low_open)

    def integer(self, key: str, *, low: int, high: int) -> int:
        value = self.raw(key)
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise self.fail(key, f"must be an integer in [{low}, {high}], got {value!r}")
        return value

    def vec3(self, key: str, *, low: float = -math.inf, high: float = math.inf) -> Vec3:
        value = self.raw(key)
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(key, f"must be a list of 3 numbers (x, y, z), got {value!r}")
        x, y, z = (self._check(key, v, low, high, False) for v in value)
        return (x, y, z)

    def mat3(self, key: str, *, bound: float) -> Mat3:
        value = self.raw(key)
        if (
            not isinstance(value, list)
            or len(value) != 3
            or not all(isinstance(r, list) and len(r) == 3 for r in value)
        ):
            raise self.fail(key, f"must be a 3x3 list of lists, got {value!r}")
        rows = tuple(tuple(self._check(key, v, -bound, bound, False) for v in row) for row in value)
        if any(rows[i][i] != 0.0 for i in range(3)):
            raise self.fail(key, "must have a zero diagonal (per-axis scale lives in scale_error)")
        r0, r1, r2 = rows
        return ((r0[0], r0[1], r0[2]), (r1[0], r1[1], r1[2]), (r2[0], r2[1], r2[2]))

    def _check(self, key: str, value: Any, low: float, high: float, low_open: bool) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"must be a number, got {value!r}")
        v = float(value)
        ok = math.isfinite(v) and (low < v if low_open else low <= v) and v <= high
        if not ok:
            bracket = "(" if low_open else "["
            raise self.fail(key, f"must be a finite number in {bracket}{low}, {high}], got {value!r}")
        return v

    def finish(self) -> None:
        extra = sorted(set(self.data) - self.used)
        if extra:
            raise self.fail(extra[0], "is not a known key (see the schema at the top of the profile files)")


def _parse(data: dict[str, Any], path: Path) -> SensorProfile:
    top = _Table(data, "", path)
    name = top.text("name")
    description = top.text("description")
    gyro = _gyro(_Table(top.raw("gyro"), "gyro", path))
    accel = _accel(_Table(top.raw("accel"), "accel", path))
    temperature = _temperature(_Table(top.raw("temperature"), "temperature", path))
    mounting = _mounting(_Table(top.raw("mounting"), "mounting", path))
    thermal = _thermal(_Table(top.raw("thermal"), "thermal", path)) if "thermal" in top.data else None
    top.finish()
    if name != path.stem:
        raise top.fail("name", f"must match the file name {path.stem!r}, got {name!r}")
    return SensorProfile(name, description, str(path), gyro, accel, temperature, mounting, thermal)


def _gyro(t: _Table) -> GyroModel:
    range_lsb = t.integer("range_lsb", low=1, high=32767)
    bw = t.raw("dlpf_bandwidth_hz")
    if not isinstance(bw, list) or len(bw) != 7:
        raise t.fail("dlpf_bandwidth_hz", f"must list 7 bandwidths (DLPF_CFG 0..6), got {bw!r}")
    bandwidths = tuple(t._check("dlpf_bandwidth_hz", v, 0.0, 400.0, True) for v in bw)
    spike_min = t.integer("spike_min_lsb", low=0, high=2 * range_lsb)
    model = GyroModel(
        sensitivity_lsb_per_dps=t.num("sensitivity_lsb_per_dps", low=0.0, low_open=True),
        range_lsb=range_lsb,
        dlpf_bandwidth_hz=bandwidths,
        dlpf_order=t.integer("dlpf_order", low=1, high=8),
        bias_dps=t.vec3("bias_dps", low=-2000.0, high=2000.0),
        scale_error=t.vec3("scale_error", low=-0.5, high=0.5),
        cross_axis=t.mat3("cross_axis", bound=0.2),
        arw_dps_rthz=t.vec3("arw_dps_rthz", low=0.0, high=10.0),
        bias_instability_dps=t.vec3("bias_instability_dps", low=0.0, high=100.0),
        bias_instability_tau_s=t.num("bias_instability_tau_s", low=0.0, low_open=True),
        rrw_dps_rts=t.vec3("rrw_dps_rts", low=0.0, high=10.0),
        tempco_dps_per_c=t.vec3("tempco_dps_per_c", low=-10.0, high=10.0),
        spike_probability=t.num("spike_probability", low=0.0, high=1.0),
        spike_min_lsb=spike_min,
        spike_max_lsb=t.integer("spike_max_lsb", low=spike_min, high=2 * range_lsb),
    )
    t.finish()
    return model


def _accel(t: _Table) -> AccelModel:
    range_min = t.integer("range_min_lsb", low=-32768, high=-1)
    range_max = t.integer("range_max_lsb", low=1, high=32767)
    spike_min = t.integer("spike_min_lsb", low=0, high=range_max - range_min)
    model = AccelModel(
        sensitivity_lsb_per_g=t.num("sensitivity_lsb_per_g", low=0.0, low_open=True),
        range_min_lsb=range_min,
        range_max_lsb=range_max,
        offset_g=t.vec3("offset_g", low=-2.0, high=2.0),
        scale_error=t.vec3("scale_error", low=-0.5, high=0.5),
        cross_axis=t.mat3("cross_axis", bound=0.2),
        vrw_g_rthz=t.vec3("vrw_g_rthz", low=0.0, high=1.0),
        vrw_min_rate_hz=t.num("vrw_min_rate_hz", low=0.0),
        wander_g=t.vec3("wander_g", low=0.0, high=1.0),
        wander_tau_s=t.num("wander_tau_s", low=0.0, low_open=True),
        offset_tempco_g_per_c=t.vec3("offset_tempco_g_per_c", low=-0.1, high=0.1),
        spike_probability=t.num("spike_probability", low=0.0, high=1.0),
        spike_min_lsb=spike_min,
        spike_max_lsb=t.integer("spike_max_lsb", low=spike_min, high=range_max - range_min),
    )
    t.finish()
    return model


def _temperature(t: _Table) -> TemperatureModel:
    model = TemperatureModel(
        lsb_per_c=t.num("lsb_per_c", low=0.0, low_open=True),
        offset_lsb=t.num("offset_lsb", low=-32768.0, high=32767.0),
        offset_at_c=t.num("offset_at_c", low=-100.0, high=200.0),
        start_c=t.num("start_c", low=-40.0, high=85.0),
        warmup_rise_c=t.num("warmup_rise_c", low=-50.0, high=50.0),
        warmup_tau_s=t.num("warmup_tau_s", low=0.0, low_open=True),
        wander_c=t.num("wander_c", low=0.0, high=20.0),
        wander_tau_s=t.num("wander_tau_s", low=0.0, low_open=True),
        noise_c=t.num("noise_c", low=0.0, high=10.0),
        reference_c=t.num("reference_c", low=-40.0, high=85.0),
    )
    t.finish()
    return model


def _mounting(t: _Table) -> MountingModel:
    model = MountingModel(
        roll_deg=t.num("roll_deg", low=-45.0, high=45.0),
        pitch_deg=t.num("pitch_deg", low=-45.0, high=45.0),
    )
    t.finish()
    return model


def _thermal(t: _Table) -> ThermalModel:
    # bounds: over the parts' whole -40..85 degC (|d| up to 125 degC about the reference) a term at its bound
    # is of the order of the full scale (+-2000 deg/s, +-16 g): anything larger is a typo, not a part
    model = ThermalModel(
        gyro_c2_dps_per_c2=t.vec3("gyro_c2_dps_per_c2", low=-0.1, high=0.1),
        gyro_c3_dps_per_c3=t.vec3("gyro_c3_dps_per_c3", low=-1e-3, high=1e-3),
        accel_c2_g_per_c2=t.vec3("accel_c2_g_per_c2", low=-1e-3, high=1e-3),
        accel_c3_g_per_c3=t.vec3("accel_c3_g_per_c3", low=-1e-5, high=1e-5),
        gyro_hysteresis_dps=t.vec3("gyro_hysteresis_dps", low=-100.0, high=100.0),
        accel_hysteresis_g=t.vec3("accel_hysteresis_g", low=-1.0, high=1.0),
        hysteresis_width_c=t.num("hysteresis_width_c", low=0.0, high=100.0, low_open=True),
        lag_s=t.num("lag_s", low=0.0, high=3600.0),
    )
    t.finish()
    return model
