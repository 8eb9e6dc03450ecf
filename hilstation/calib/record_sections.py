"""The calibration record's stationary and multi-position sections, typed (docs/calibration-record.md; pure).

Each is a frozen dataclass with one read (`from_json`, from a `Fields` of the parsed file: every value it holds
type-checked, one UsageError line naming the file and key otherwise) and one write (`to_json`). Values are
in the units their names carry; a figure a run could not determine (a term whose slope region the curve
does not reach) is None, as the record's null. `kept` carries what the read found beyond the fields (a newer
hilstation's keys, a user's), so that a record read and written again loses nothing. Built from a run's
estimates by hilstation.calib.record.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from hilstation.calib.record_json import Fields, JsonValue, Kept, Span, emit


def _list(values: tuple[object, ...] | None) -> list[object] | None:
    return None if values is None else list(values)


def _spans(spans: tuple[Span, ...] | None) -> list[list[int]] | None:
    return None if spans is None else [[a, b] for a, b in spans]


@dataclass(frozen=True)
class RunSource:
    """The capture a section was estimated from (calibrate's own summary of it)."""

    device_uid: str | None
    board: str | None
    capture: str | None  # its path as given
    samples: int | None
    lost_samples: int | None
    truncated: str | None  # what was cut from its end; None: nothing
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> RunSource:
        return cls(
            f.text("device_uid"),
            f.text("board"),
            f.text("capture"),
            f.integer("samples"),
            f.integer("lost_samples"),
            f.text("truncated"),
            f.kept(),
        )

    def to_json(self) -> dict[str, JsonValue]:
        return emit(
            {
                "device_uid": self.device_uid,
                "board": self.board,
                "capture": self.capture,
                "samples": self.samples,
                "lost_samples": self.lost_samples,
                "truncated": self.truncated,
            },
            self.kept,
        )

    @property
    def extra(self) -> Mapping[str, JsonValue]:
        """Fields of the source this hilstation does not know (shown as text)."""
        return self.kept.extra


@dataclass(frozen=True)
class TermFigures:
    """One Allan term (Q, N, B, K, R) in its unit: value (None: not reported), its 95% interval, the tau range
    it dominates (s), and the note saying how it was read or why not."""

    value: float | None
    ci95: tuple[float, float] | None
    unit: str | None
    tau_range_s: tuple[float, float] | None
    note: str | None
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> TermFigures:
        return cls(f.number("value"), f.pair("ci95"), f.text("unit"), f.pair("tau_range_s"), f.text("note"), f.kept())

    def to_json(self) -> dict[str, JsonValue]:
        return emit(
            {
                "value": self.value,
                "ci95": _list(self.ci95),
                "unit": self.unit,
                "tau_range_s": _list(self.tau_range_s),
                "note": self.note,
            },
            self.kept,
        )


@dataclass(frozen=True)
class AllanFigures:
    """An Allan deviation curve: tau (s), the deviation and its 95% limits (the sensor's rate units), (M,) each."""

    tau_s: tuple[float, ...]
    adev: tuple[float, ...]
    ci95_lo: tuple[float, ...]
    ci95_hi: tuple[float, ...]
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> AllanFigures:
        curves = [f.numbers(k) for k in ("tau_s", "adev", "ci95_lo", "ci95_hi")]
        if len({len(c or ()) for c in curves}) != 1:
            raise f.wrong("adev", "", "as long as tau_s (and ci95_lo, ci95_hi)")
        tau, adev, lo, hi = (c or () for c in curves)
        return cls(tau, adev, lo, hi, f.kept())

    def to_json(self) -> dict[str, JsonValue]:
        return emit(
            {
                "tau_s": list(self.tau_s),
                "adev": list(self.adev),
                "ci95_lo": list(self.ci95_lo),
                "ci95_hi": list(self.ci95_hi),
            },
            self.kept,
        )


def _terms(f: Fields) -> dict[str, TermFigures]:
    return {name: TermFigures.from_json(t) for name, t in f.objects("allan_terms").items()}


def _allan(f: Fields) -> AllanFigures | None:
    curve = f.object("allan")
    return None if curve is None else AllanFigures.from_json(curve)


_GYRO_NUMBERS = (
    "bias_dps",
    "bias_lsb",
    "bias_ci95_dps",
    "bias_ci95_naive_dps",
    "sigma_dps",
    "drift_deg",
    "drift_after_bias_deg",
    "max_abs_angle_after_bias_deg",
    "arw_deg_per_sqrt_h",
    "bias_instability_deg_per_h",
    "rrw_deg_per_h_per_sqrt_h",
    "quantization_deg",
)


@dataclass(frozen=True)
class GyroFigures:
    """One gyro axis of a stationary run (the table of docs/calibration-record.md: deg/s, counts, deg, deg/h)."""

    bias_dps: float | None
    bias_lsb: float | None
    bias_ci95_dps: float | None
    bias_ci95_naive_dps: float | None
    sigma_dps: float | None
    drift_deg: float | None
    drift_after_bias_deg: float | None
    max_abs_angle_after_bias_deg: float | None
    arw_deg_per_sqrt_h: float | None
    bias_instability_deg_per_h: float | None
    rrw_deg_per_h_per_sqrt_h: float | None
    quantization_deg: float | None
    # what the bias interval assumes of the slow noise: "flicker", "flicker or random walk", "random walk hidden
    # under white noise" (calib/readings.py); None in records written before it was kept
    bias_ci95_reading: str | None = None
    allan_terms: Mapping[str, TermFigures] = field(default_factory=dict)
    allan: AllanFigures | None = None
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> GyroFigures:
        n = f.number
        return cls(
            n("bias_dps"),
            n("bias_lsb"),
            n("bias_ci95_dps"),
            n("bias_ci95_naive_dps"),
            n("sigma_dps"),
            n("drift_deg"),
            n("drift_after_bias_deg"),
            n("max_abs_angle_after_bias_deg"),
            n("arw_deg_per_sqrt_h"),
            n("bias_instability_deg_per_h"),
            n("rrw_deg_per_h_per_sqrt_h"),
            n("quantization_deg"),
            f.text("bias_ci95_reading"),
            _terms(f),
            _allan(f),
            f.kept(),
        )

    def to_json(self) -> dict[str, JsonValue]:
        out: dict[str, JsonValue] = {k: getattr(self, k) for k in _GYRO_NUMBERS}
        out["bias_ci95_reading"] = self.bias_ci95_reading
        out["allan_terms"] = {name: t.to_json() for name, t in self.allan_terms.items()}
        out["allan"] = None if self.allan is None else self.allan.to_json()
        return emit(out, self.kept)


@dataclass(frozen=True)
class AccelFigures:
    """One accelerometer axis of a stationary run: noise (g), velocity random walk (m/s/sqrt(h)), terms, curve."""

    sigma_g: float | None
    vrw_mps_per_sqrt_h: float | None
    allan_terms: Mapping[str, TermFigures] = field(default_factory=dict)
    allan: AllanFigures | None = None
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> AccelFigures:
        return cls(f.number("sigma_g"), f.number("vrw_mps_per_sqrt_h"), _terms(f), _allan(f), f.kept())

    def to_json(self) -> dict[str, JsonValue]:
        return emit(
            {
                "sigma_g": self.sigma_g,
                "vrw_mps_per_sqrt_h": self.vrw_mps_per_sqrt_h,
                "allan_terms": {name: t.to_json() for name, t in self.allan_terms.items()},
                "allan": None if self.allan is None else self.allan.to_json(),
            },
            self.kept,
        )


@dataclass(frozen=True)
class SinglePositionFigures:
    """Accelerometer offsets (g, x y z) from one pose, the axis said to point up, and what that assumes."""

    up: str | None
    offset_g: tuple[float, ...] | None
    note: str | None
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> SinglePositionFigures:
        return cls(f.text("up"), f.numbers("offset_g", 3), f.text("note"), f.kept())

    def to_json(self) -> dict[str, JsonValue]:
        return emit({"up": self.up, "offset_g": _list(self.offset_g), "note": self.note}, self.kept)


@dataclass(frozen=True)
class TemperatureFigures:
    """The run's temperature range (degC, lo hi) and the gyro bias slopes (deg/s/degC, x y z) with 95%
    half-widths; the slopes None when the range is too small (the note says so)."""

    range_degc: tuple[float, float] | None
    slope_dps_per_degc: tuple[float | None, ...] | None
    slope_ci95_dps_per_degc: tuple[float | None, ...] | None
    note: str | None
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> TemperatureFigures:
        return cls(
            f.pair("range_degc"),
            f.maybe_numbers("slope_dps_per_degc"),
            f.maybe_numbers("slope_ci95_dps_per_degc"),
            f.text("note"),
            f.kept(),
        )

    def to_json(self) -> dict[str, JsonValue]:
        return emit(
            {
                "range_degc": _list(self.range_degc),
                "slope_dps_per_degc": _list(self.slope_dps_per_degc),
                "slope_ci95_dps_per_degc": _list(self.slope_ci95_dps_per_degc),
                "note": self.note,
            },
            self.kept,
        )


@dataclass(frozen=True)
class ExcludedSegment:
    """A stretch of a stationary run left out ([start, stop) sample indices) and why."""

    samples: Span | None
    reason: str | None
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> ExcludedSegment:
        return cls(f.span("samples"), f.text("reason"), f.kept())

    def to_json(self) -> dict[str, JsonValue]:
        return emit({"samples": _list(self.samples), "reason": self.reason}, self.kept)


def _each(f: Fields, key: str) -> list[Fields] | None:
    """The objects of a list of objects at key; None if absent."""
    value = f.get(key)
    if value is None:
        return None
    if not isinstance(value, list):
        raise f.wrong(key, value, "a list")
    return [Fields(v, source=f.source, where=f"{f.path(key)}[{i}]") for i, v in enumerate(value)]


@dataclass(frozen=True)
class StationarySection:
    """What a stationary run estimated (docs/calibration-record.md, `stationary`): the still stretches used
    and left out, per axis the gyro and accelerometer figures (by axis name, x y z), the single-position
    offsets, the accelerometer's pitch and roll noise (deg), the temperature figures."""

    source: RunSource | None
    duration_s: float | None
    used_segments: tuple[Span, ...] | None
    excluded_segments: tuple[ExcludedSegment, ...] | None
    gyro: Mapping[str, GyroFigures]
    accel: Mapping[str, AccelFigures]
    accel_single_position: SinglePositionFigures | None
    accel_pitch_sigma_deg: float | None
    accel_roll_sigma_deg: float | None
    temperature: TemperatureFigures | None
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> StationarySection:
        source = f.object("source")
        excluded = _each(f, "excluded_segments")
        single = f.object("accel_single_position")
        temp = f.object("temperature")
        return cls(
            source=None if source is None else RunSource.from_json(source),
            duration_s=f.number("duration_s"),
            used_segments=f.spans("used_segments"),
            excluded_segments=None if excluded is None else tuple(ExcludedSegment.from_json(e) for e in excluded),
            gyro={axis: GyroFigures.from_json(g) for axis, g in f.objects("gyro").items()},
            accel={axis: AccelFigures.from_json(a) for axis, a in f.objects("accel").items()},
            accel_single_position=None if single is None else SinglePositionFigures.from_json(single),
            accel_pitch_sigma_deg=f.number("accel_pitch_sigma_deg"),
            accel_roll_sigma_deg=f.number("accel_roll_sigma_deg"),
            temperature=None if temp is None else TemperatureFigures.from_json(temp),
            kept=f.kept(),
        )

    def to_json(self) -> dict[str, JsonValue]:
        excluded = self.excluded_segments
        single, temp = self.accel_single_position, self.temperature
        return emit(
            {
                "source": None if self.source is None else self.source.to_json(),
                "duration_s": self.duration_s,
                "used_segments": _spans(self.used_segments),
                "excluded_segments": None if excluded is None else [e.to_json() for e in excluded],
                "gyro": {axis: g.to_json() for axis, g in self.gyro.items()},
                "accel": {axis: a.to_json() for axis, a in self.accel.items()},
                "accel_single_position": None if single is None else single.to_json(),
                "accel_pitch_sigma_deg": self.accel_pitch_sigma_deg,
                "accel_roll_sigma_deg": self.accel_roll_sigma_deg,
                "temperature": None if temp is None else temp.to_json(),
            },
            self.kept,
        )


@dataclass(frozen=True)
class MultiPositionSection:
    """The multi-position accelerometer fit (docs/calibration-record.md, `multi_position`): per axis x y z the
    offset (g), scale error (1) and misalignment (deg, None when the poses cannot determine it), each with one
    standard error; the fit's condition number (None: infinite), notes, poses and residuals (mg)."""

    source: RunSource | None
    offset_g: tuple[float, ...] | None
    scale_error: tuple[float, ...] | None
    misalignment_deg: tuple[float, ...] | None
    offset_se_g: tuple[float, ...] | None
    scale_se: tuple[float, ...] | None
    misalignment_se_deg: tuple[float, ...] | None
    condition: float | None
    notes: tuple[str, ...] | None
    poses: int | None  # how many static poses the fit used
    residual_rms_mg: float | None
    residual_max_mg: float | None
    residual_before_rms_mg: float | None
    residuals_mg: tuple[float, ...] | None  # per pose, |a| - 1 g after the fit
    pose_samples: tuple[Span, ...] | None
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> MultiPositionSection:
        source = f.object("source")
        return cls(
            source=None if source is None else RunSource.from_json(source),
            offset_g=f.numbers("offset_g", 3),
            scale_error=f.numbers("scale_error", 3),
            misalignment_deg=f.numbers("misalignment_deg", 3),
            offset_se_g=f.numbers("offset_se_g", 3),
            scale_se=f.numbers("scale_se", 3),
            misalignment_se_deg=f.numbers("misalignment_se_deg", 3),
            condition=f.number("condition"),
            notes=f.texts("notes"),
            poses=f.integer("poses"),
            residual_rms_mg=f.number("residual_rms_mg"),
            residual_max_mg=f.number("residual_max_mg"),
            residual_before_rms_mg=f.number("residual_before_rms_mg"),
            residuals_mg=f.numbers("residuals_mg"),
            pose_samples=f.spans("pose_samples"),
            kept=f.kept(),
        )

    def to_json(self) -> dict[str, JsonValue]:
        return emit(
            {
                "source": None if self.source is None else self.source.to_json(),
                "offset_g": _list(self.offset_g),
                "scale_error": _list(self.scale_error),
                "misalignment_deg": _list(self.misalignment_deg),
                "offset_se_g": _list(self.offset_se_g),
                "scale_se": _list(self.scale_se),
                "misalignment_se_deg": _list(self.misalignment_se_deg),
                "condition": self.condition,
                "notes": _list(self.notes),
                "poses": self.poses,
                "residual_rms_mg": self.residual_rms_mg,
                "residual_max_mg": self.residual_max_mg,
                "residual_before_rms_mg": self.residual_before_rms_mg,
                "residuals_mg": _list(self.residuals_mg),
                "pose_samples": _spans(self.pose_samples),
            },
            self.kept,
        )
