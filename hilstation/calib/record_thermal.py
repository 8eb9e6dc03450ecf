"""The calibration record's thermal section, typed (docs/calibration-record.md, `thermal`; pure).

Written whole by `hilstation calibrate --thermal` (hilstation/calib/thermal.py's fit) and read by code that applies
it (push), so the read is strict where the other sections are lenient: every key must be there with a value of its
type, numbers finite, lists of their length (three axes; three coefficients; the bins' arrays as long as each
other), the order 1-3 with zeros above it, T_ref inside [T_min, T_max], the bins' counts adding up to `samples`.
Anything else is one UsageError line naming the file and the key. Keys beyond the format (a newer writer's, a
user's) are kept through a read and a write, as elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hilstation.calib.record_json import Fields, JsonValue, Kept, emit
from hilstation.errors import UsageError

Row3 = tuple[float, float, float]
GYRO_UNIT = "deg/s"
ACCEL_UNIT = "g"


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


class _Strict:
    """One object of the thermal section, every key required (null only where the format allows it)."""

    def __init__(self, f: Fields) -> None:
        self.f = f
        self._names = set(f.names())

    def value(self, key: str) -> JsonValue:
        if key not in self._names:
            raise UsageError(
                f"{self.f.source}: {self.f.path(key)} is missing (calibrate --thermal writes the thermal section "
                "whole; re-run it)"
            )
        return self.f.get(key)

    def wrong(self, key: str, value: object, what: str) -> UsageError:
        return self.f.wrong(key, value, what)

    def number(self, key: str, *, low: float = -math.inf) -> float:
        value = self.value(key)
        if not _is_number(value) or value < low:
            what = "a finite number" if low == -math.inf else f"a finite number of at least {low:g}"
            raise self.wrong(key, value, what)
        return value  # type: ignore[no-any-return]

    def maybe_number(self, key: str, *, low: float = -math.inf) -> float | None:
        value = self.value(key)
        if value is None:
            return None
        if not _is_number(value) or value < low:
            raise self.wrong(key, value, f"null or a finite number{'' if low == -math.inf else f' >= {low:g}'}")
        return value  # type: ignore[no-any-return]

    def integer(self, key: str, *, low: int, high: int | None = None) -> int:
        value = self.value(key)
        ok = isinstance(value, int) and not isinstance(value, bool) and value >= low
        if not ok or (high is not None and value > high):
            limits = f"from {low}" if high is None else f"{low}..{high}"
            raise self.wrong(key, value, f"a whole number {limits}")
        return value  # type: ignore[no-any-return]

    def flag(self, key: str) -> bool:
        value = self.value(key)
        if not isinstance(value, bool):
            raise self.wrong(key, value, "true or false")
        return value

    def text(self, key: str, expected: str) -> str:
        value = self.value(key)
        if value != expected:
            raise self.wrong(key, value, f"{expected!r}")
        return expected

    def texts(self, key: str) -> tuple[str, ...]:
        value = self.value(key)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.wrong(key, value, "a list of strings")
        return tuple(value)

    def numbers(self, key: str, count: int | None = None, *, low: float = -math.inf) -> tuple[float, ...]:
        value = self.value(key)
        ok = isinstance(value, list) and all(_is_number(v) and v >= low for v in value)
        if not ok or (count is not None and len(value) != count):
            size = "any" if count is None else str(count)
            bound = "" if low == -math.inf else f" >= {low:g}"
            raise self.wrong(key, value, f"a list of {size} finite numbers{bound}")
        return tuple(value)

    def three(self, key: str, *, low: float = -math.inf) -> Row3:
        got = self.numbers(key, 3, low=low)
        return (got[0], got[1], got[2])

    def flags(self, key: str) -> tuple[bool, ...]:
        value = self.value(key)
        if not isinstance(value, list) or not all(isinstance(v, bool) for v in value):
            raise self.wrong(key, value, "a list of true and false")
        return tuple(value)

    def counts(self, key: str) -> tuple[int, ...]:
        value = self.value(key)
        ok = isinstance(value, list) and all(isinstance(v, int) and not isinstance(v, bool) and v >= 1 for v in value)
        if not ok:
            raise self.wrong(key, value, "a list of whole numbers from 1")
        return tuple(value)

    def rows(self, key: str) -> tuple[Row3, ...]:
        value = self.value(key)
        ok = isinstance(value, list) and all(
            isinstance(r, list) and len(r) == 3 and all(_is_number(v) for v in r) for r in value
        )
        if not ok:
            raise self.wrong(key, value, "a list of [x, y, z] finite numbers")
        return tuple((r[0], r[1], r[2]) for r in value)

    def object(self, key: str) -> Fields:
        value = self.value(key)
        return Fields(value, source=self.f.source, where=self.f.path(key))


@dataclass(frozen=True)
class ThermalAxisFigures:
    """One axis (docs/calibration-record.md, AXIS): the order (1-3), the midline at T_ref (gyro: the bias, deg/s;
    accel: the mean reading, g) and its 95% half-width, c1 c2 c3 (unit/degC^k, zeros above the order) and their
    half-widths, the cross-validated error of orders 1-3, what the fit leaves (rms and largest |.| of the bins'
    residuals), the fitted curve's and the raw bins' peak-to-peak, the heating-cooling gap (mean, largest |.|;
    None when the directions do not overlap). Units: the sensor's."""

    order: int
    at_ref: float
    at_ref_ci95: float
    coeffs: Row3
    coeffs_ci95: Row3
    cv_rmse: Row3
    residual_rms: float
    residual_max: float
    fit_p2p: float
    raw_p2p: float
    gap: float | None
    gap_max: float | None
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> ThermalAxisFigures:
        s = _Strict(f)
        order = s.integer("order", low=1, high=3)
        coeffs, halves = s.three("coeffs"), s.three("coeffs_ci95", low=0.0)
        for key, values in (("coeffs", coeffs), ("coeffs_ci95", halves)):
            if any(v != 0 for v in values[order:]):
                raise s.wrong(key, list(values), f"zero above the order ({order})")
        gap, gap_max = s.maybe_number("gap"), s.maybe_number("gap_max", low=0.0)
        if (gap is None) != (gap_max is None):
            raise s.wrong("gap_max", gap_max, "null exactly when gap is")
        return cls(
            order=order,
            at_ref=s.number("at_ref"),
            at_ref_ci95=s.number("at_ref_ci95", low=0.0),
            coeffs=coeffs,
            coeffs_ci95=halves,
            cv_rmse=s.three("cv_rmse", low=0.0),
            residual_rms=s.number("residual_rms", low=0.0),
            residual_max=s.number("residual_max", low=0.0),
            fit_p2p=s.number("fit_p2p", low=0.0),
            raw_p2p=s.number("raw_p2p", low=0.0),
            gap=gap,
            gap_max=gap_max,
            kept=f.kept(),
        )

    def to_json(self) -> dict[str, JsonValue]:
        return emit(
            {
                "order": self.order,
                "at_ref": self.at_ref,
                "at_ref_ci95": self.at_ref_ci95,
                "coeffs": list(self.coeffs),
                "coeffs_ci95": list(self.coeffs_ci95),
                "cv_rmse": list(self.cv_rmse),
                "residual_rms": self.residual_rms,
                "residual_max": self.residual_max,
                "fit_p2p": self.fit_p2p,
                "raw_p2p": self.raw_p2p,
                "gap": self.gap,
                "gap_max": self.gap_max,
            },
            self.kept,
        )


@dataclass(frozen=True)
class ThermalSensorFigures:
    """One sensor's axes x y z and the unit of their values ("deg/s" for the gyro, "g" for the accelerometer)."""

    unit: str
    axes: tuple[ThermalAxisFigures, ThermalAxisFigures, ThermalAxisFigures]
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields, unit: str) -> ThermalSensorFigures:
        s = _Strict(f)
        got = s.text("unit", unit)
        value = s.value("axes")
        if not isinstance(value, list) or len(value) != 3:
            raise s.wrong("axes", value, "a list of 3 axes (x, y, z)")
        axes = [
            ThermalAxisFigures.from_json(Fields(v, source=f.source, where=f"{f.path('axes')}[{i}]"))
            for i, v in enumerate(value)
        ]
        return cls(got, (axes[0], axes[1], axes[2]), f.kept())

    def to_json(self) -> dict[str, JsonValue]:
        return emit({"unit": self.unit, "axes": [a.to_json() for a in self.axes]}, self.kept)


@dataclass(frozen=True)
class ThermalBinsFigures:
    """The temperature bins the fit was made on, (M,) each: mean temperature (degC), heating (True) or cooling,
    the still samples in it, the mean rates (deg/s) and readings (g), [x, y, z] each."""

    temp_degc: tuple[float, ...]
    heating: tuple[bool, ...]
    n: tuple[int, ...]
    gyro_dps: tuple[Row3, ...]
    accel_g: tuple[Row3, ...]
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> ThermalBinsFigures:
        s = _Strict(f)
        out = cls(s.numbers("temp_degc"), s.flags("heating"), s.counts("n"), s.rows("gyro_dps"), s.rows("accel_g"))
        size = len(out.temp_degc)
        for key in ("heating", "n", "gyro_dps", "accel_g"):
            values = getattr(out, key)
            if len(values) != size:
                raise s.wrong(key, f.get(key), f"as long as temp_degc ({size} bins)")
        if size == 0:
            raise s.wrong("temp_degc", [], "a list of at least one bin")
        return cls(out.temp_degc, out.heating, out.n, out.gyro_dps, out.accel_g, f.kept())

    def to_json(self) -> dict[str, JsonValue]:
        return emit(
            {
                "temp_degc": list(self.temp_degc),
                "heating": list(self.heating),
                "n": list(self.n),
                "gyro_dps": [list(r) for r in self.gyro_dps],
                "accel_g": [list(r) for r in self.accel_g],
            },
            self.kept,
        )


@dataclass(frozen=True)
class ThermalSection:
    """`hilstation calibrate --thermal`'s fit (docs/calibration-record.md, `thermal`): T_ref and the range the bins
    cover [T_min, T_max] (degC), the fastest 60 s ramp (degC/min), the still samples in the bins, whether the run
    was enough and the notes that say why not (and what else was found), per axis the gyro's bias(T) and the
    accelerometer's reading(T), the bins."""

    t_ref_degc: float
    t_min_degc: float
    t_max_degc: float
    range_degc: float
    ramp_max_degc_per_min: float
    samples: int
    enough: bool
    notes: tuple[str, ...]
    gyro: ThermalSensorFigures
    accel: ThermalSensorFigures
    bins: ThermalBinsFigures
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> ThermalSection:
        s = _Strict(f)
        t_min, t_max = s.number("t_min_degc"), s.number("t_max_degc")
        t_ref = s.number("t_ref_degc")
        if not t_min <= t_ref <= t_max:
            raise s.wrong("t_ref_degc", t_ref, f"inside [t_min_degc, t_max_degc] = [{t_min:g}, {t_max:g}]")
        samples = s.integer("samples", low=0)
        bins = ThermalBinsFigures.from_json(s.object("bins"))
        if sum(bins.n) != samples:
            raise s.wrong("samples", samples, f"the bins' count ({sum(bins.n)})")
        return cls(
            t_ref_degc=t_ref,
            t_min_degc=t_min,
            t_max_degc=t_max,
            range_degc=s.number("range_degc", low=0.0),
            ramp_max_degc_per_min=s.number("ramp_max_degc_per_min", low=0.0),
            samples=samples,
            enough=s.flag("enough"),
            notes=s.texts("notes"),
            gyro=ThermalSensorFigures.from_json(s.object("gyro"), GYRO_UNIT),
            accel=ThermalSensorFigures.from_json(s.object("accel"), ACCEL_UNIT),
            bins=bins,
            kept=f.kept(),
        )

    def to_json(self) -> dict[str, JsonValue]:
        return emit(
            {
                "t_ref_degc": self.t_ref_degc,
                "t_min_degc": self.t_min_degc,
                "t_max_degc": self.t_max_degc,
                "range_degc": self.range_degc,
                "ramp_max_degc_per_min": self.ramp_max_degc_per_min,
                "samples": self.samples,
                "enough": self.enough,
                "notes": list(self.notes),
                "gyro": self.gyro.to_json(),
                "accel": self.accel.to_json(),
                "bins": self.bins.to_json(),
            },
            self.kept,
        )
