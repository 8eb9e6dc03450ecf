"""The thermal fit (hilstation/calib/thermal.py) on chamber runs of known truth, the record's thermal section
(calib/record_thermal.py) and `hilstation calibrate --thermal` end to end."""

from __future__ import annotations

import copy
import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from hilstation.bench.calibrate import CalibrateRequest, calibrate
from hilstation.calib.accel import CalibrationRefused
from hilstation.calib.calibrate import Inputs, stationary, thermal
from hilstation.calib.record import thermal_record
from hilstation.calib.record_model import CalibrationRecord
from hilstation.calib.thermal import NO_TEMPERATURE, ThermalAxis, ThermalFit, fit_thermal
from hilstation.cli.import_cmd import write_import
from hilstation.errors import UsageError
from hilstation.log.importers import PRESETS, ImportedData
from tests.calib.truth import flicker
from tests.conftest import SUMMARY, hilstation, thermal_chamber_capture

F64 = npt.NDArray[np.float64]
Poly = tuple[float, float, float]
T0_DEGC = 25.0  # the truth's polynomials are about this temperature
# the itg3200-adxl345 profile's curves (calibration/profiles/itg3200-adxl345.toml): c1 c2 c3 about 25 degC
CUBIC_DPS: tuple[Poly, Poly, Poly] = ((0.03, 8e-4, 3e-5), (-0.02, -6e-4, -5e-5), (0.045, 5e-4, -4e-5))
CUBIC_G: tuple[Poly, Poly, Poly] = ((8e-4, 3e-5, 1e-6), (-8e-4, -2e-5, -1e-6), (4.5e-3, 6e-5, -3e-6))
LINE_DPS: tuple[Poly, Poly, Poly] = ((0.03, 0.0, 0.0), (-0.02, 0.0, 0.0), (0.045, 0.0, 0.0))
LINE_G: tuple[Poly, Poly, Poly] = ((8e-4, 0.0, 0.0), (-8e-4, 0.0, 0.0), (4.5e-3, 0.0, 0.0))
PARABOLA_DPS: tuple[Poly, Poly, Poly] = ((0.03, 8e-4, 0.0), (-0.02, -6e-4, 0.0), (0.045, 5e-4, 0.0))
PARABOLA_G: tuple[Poly, Poly, Poly] = ((8e-4, 3e-5, 0.0), (-8e-4, -2e-5, 0.0), (4.5e-3, 6e-5, 0.0))
BIAS_DPS, READING_G = (1.0, -0.5, 0.3), (0.02, -0.01, 1.0)


@dataclass(frozen=True)
class Chamber:
    """A chamber program and the board in it: lo -> hi degC at rate degC/min, a hold, back down (cool); the
    truth's c1 c2 c3 about T0_DEGC per axis, the half-gap (heating reads + half_gap, cooling - half_gap), the
    noise: white (deg/s or g per sqrt(Hz)), flicker B and rate random walk K of the gyro, the accelerometer's
    white noise; the temperature reading's noise (degC)."""

    ts_s: float = 0.2
    lo_degc: float = 5.0
    hi_degc: float = 45.0
    rate_degc_per_min: float = 1.6
    hold_min: float = 5.0
    cool: bool = True
    gyro: tuple[Poly, Poly, Poly] = CUBIC_DPS
    accel: tuple[Poly, Poly, Poly] = CUBIC_G
    half_gap_dps: tuple[float, float, float] = (-0.025, 0.025, -0.02)
    half_gap_g: tuple[float, float, float] = (-7e-4, 7e-4, -2e-3)
    n_dps: float = 0.0262
    b_dps: float = 0.003
    k_dps: float = 3e-5
    n_g: float = 2.9e-4
    temp_noise_degc: float = 0.05

    def run(self, seed: int) -> tuple[F64, F64, F64, F64]:
        """(temperature degC, time s, gyro deg/s (N, 3), accel g (N, 3)) of one seeded run."""
        rng = np.random.default_rng(seed)
        up_s = (self.hi_degc - self.lo_degc) / self.rate_degc_per_min * 60.0
        hold_s = self.hold_min * 60.0
        end_s = up_s + hold_s + (up_s if self.cool else 0.0)
        t = np.arange(0.0, end_s, self.ts_s)
        corners_s = [0.0, up_s, up_s + hold_s, 2 * up_s + hold_s]
        temp = np.interp(t, corners_s, [self.lo_degc, self.hi_degc, self.hi_degc, self.lo_degc])
        branch = np.where(t < up_s + hold_s, 1.0, -1.0)
        n = t.size
        gyro, accel = np.empty((n, 3)), np.empty((n, 3))
        for j in range(3):
            walk = np.cumsum(rng.normal(0.0, self.k_dps * math.sqrt(self.ts_s), n))
            noise = rng.normal(0.0, self.n_dps / math.sqrt(self.ts_s), n) + flicker(n, self.ts_s, self.b_dps, rng)
            gyro[:, j] = _curve(BIAS_DPS[j], self.gyro[j], temp) + self.half_gap_dps[j] * branch + noise + walk
            white = rng.normal(0.0, self.n_g / math.sqrt(self.ts_s), n)
            accel[:, j] = _curve(READING_G[j], self.accel[j], temp) + self.half_gap_g[j] * branch + white
        return temp + rng.normal(0.0, self.temp_noise_degc, n), t, gyro, accel


def _curve(c0: float, poly: Poly, temp: F64) -> F64:
    d = temp - T0_DEGC
    return np.asarray(c0 + poly[0] * d + poly[1] * d**2 + poly[2] * d**3, dtype=np.float64)


def truth_about(c0: float, poly: Poly, t_ref_degc: float) -> tuple[float, float, float, float]:
    """The truth as the fit states it: the value at T_ref and c1 c2 c3 about T_ref (Taylor's coefficients)."""
    c1, c2, c3 = poly
    e = t_ref_degc - T0_DEGC
    return (c0 + c1 * e + c2 * e**2 + c3 * e**3, c1 + 2 * c2 * e + 3 * c3 * e**2, c2 + 3 * c3 * e, c3)


def _fit(chamber: Chamber, seed: int = 1) -> ThermalFit:
    return fit_thermal(*chamber.run(seed))


def _estimates(a: ThermalAxis) -> tuple[tuple[float, ...], tuple[float, ...]]:
    return (a.at_ref, *a.coeffs), (a.at_ref_ci95, *a.coeffs_ci95)


def test_the_intervals_hold_the_truth_at_their_rate() -> None:
    """50 chamber runs (5 -> 45 -> 5 degC, three axes of each sensor, the profile's noise: white, flicker and a
    random walk on the gyro, white on the accelerometer): each 95% interval holds the truth on 88-99% of the gyro's
    axes, and at least 90% of the accelerometer's (white-dominated: the slow noise the fit reads is an upper one)."""
    chamber = Chamber()
    hits: dict[tuple[str, int], list[bool]] = {}
    gaps: list[float] = []
    for seed in range(50):
        fit = _fit(chamber, seed)
        for name, sensor, c0, polys, half_gap in (
            ("gyro", fit.gyro, BIAS_DPS, chamber.gyro, chamber.half_gap_dps),
            ("accel", fit.accel, READING_G, chamber.accel, chamber.half_gap_g),
        ):
            for j, a in enumerate(sensor.axes):
                assert a.order == 3, (seed, name, a.axis)
                truth = truth_about(c0[j], polys[j], fit.t_ref_degc)
                est, half = _estimates(a)
                for k in range(4):
                    hits.setdefault((name, k), []).append(abs(est[k] - truth[k]) <= half[k])
                assert a.gap is not None
                gaps.append(a.gap / (2 * half_gap[j]))
    rates = {key: float(np.mean(v)) for key, v in hits.items()}
    for k in range(4):
        assert 0.88 <= rates[("gyro", k)] <= 0.99, rates
        assert rates[("accel", k)] >= 0.90, rates
    assert abs(float(np.median(gaps)) - 1.0) < 0.02
    line = ", ".join(f"{n} {('at_ref', 'c1', 'c2', 'c3')[k]} {r:.0%}" for (n, k), r in sorted(rates.items()))
    SUMMARY.append(f"thermal fit, 50 chamber runs x 3 axes: 95% intervals hold the truth on {line}")


@pytest.mark.parametrize(
    ("gyro", "accel", "order"),
    [(LINE_DPS, LINE_G, 1), (PARABOLA_DPS, PARABOLA_G, 2), (CUBIC_DPS, CUBIC_G, 3)],
    ids=["line", "parabola", "cubic"],
)
def test_the_order_is_chosen_from_the_data(
    gyro: tuple[Poly, Poly, Poly], accel: tuple[Poly, Poly, Poly], order: int
) -> None:
    chamber = Chamber(gyro=gyro, accel=accel)
    fits = [_fit(chamber, seed) for seed in range(5)]
    assert [a.order for fit in fits for a in (*fit.gyro.axes, *fit.accel.axes)] == [order] * 30
    for a in (*fits[1].gyro.axes, *fits[1].accel.axes):
        assert all(c == 0.0 for c in (*a.coeffs[order:], *a.coeffs_ci95[order:]))  # zeros above the order
        line, _, cubic = a.cv_rmse
        # a line's higher orders predict held-out bins no better; a curve's line misses them by far
        assert cubic > 0.9 * line if order == 1 else cubic < 0.5 * line, (a.axis, a.cv_rmse)


def test_the_gap_is_the_hysteresis_and_the_residual_leaves_it() -> None:
    chamber = Chamber()
    fit = _fit(chamber)
    for sensor, half_gap in ((fit.gyro, chamber.half_gap_dps), (fit.accel, chamber.half_gap_g)):
        for a, h in zip(sensor.axes, half_gap, strict=True):
            assert a.gap is not None and a.gap_max is not None
            assert abs(a.gap - 2 * h) < 0.25 * abs(2 * h), (a.axis, a.gap, 2 * h)
            assert a.gap_max >= abs(a.gap)
            # the midline leaves half the gap on each side: the residuals are about +-h, never more than p-p
            assert 0.5 * abs(h) < a.residual_rms < 0.5 * a.raw_p2p
            assert a.residual_max < a.raw_p2p and 0.9 < a.fit_p2p / a.raw_p2p < 1.1
    assert fit.enough and fit.notes == ()
    heating_only = _fit(Chamber(cool=False))
    assert all(a.gap is None and a.gap_max is None for a in heating_only.gyro.axes)
    assert set(heating_only.bins.heating) == {True}
    assert heating_only.enough and heating_only.notes[0].startswith("heating only")


def _hole(run: tuple[F64, F64, F64, F64], lo_degc: float, hi_degc: float) -> tuple[F64, F64, F64, F64]:
    temp, t, gyro, accel = run
    keep = ~((temp > lo_degc) & (temp < hi_degc))
    return temp[keep], t[keep], gyro[keep], accel[keep]


@pytest.mark.parametrize(
    ("make", "says"),
    [
        (lambda: _fit(Chamber(lo_degc=20.0, hi_degc=26.0)), "degC), less than 10 degC"),
        (lambda: _fit(Chamber(rate_degc_per_min=5.0, hold_min=2.0)), "faster than 2 degC/min"),
        (lambda: fit_thermal(*_hole(Chamber().run(1), 30.0, 34.0)), "no still samples between 30.00 and 34.00 degC"),
        (lambda: _fit(Chamber(lo_degc=20.0, hi_degc=32.0, rate_degc_per_min=1.9, cool=False, hold_min=0.0)),
         "s of still samples in the bins (less than 10 min)"),
    ],
    ids=["6-degC-range", "5-degC-per-min", "4-degC-hole", "6-min"],
)  # fmt: skip
def test_the_guidance_says_what_the_run_lacks(make: Callable[[], ThermalFit], says: str) -> None:
    fit = make()
    assert not fit.enough
    assert sum(says in n for n in fit.notes) == 1, fit.notes
    short = [n for n in fit.notes if "heating only" not in n]
    assert len(short) == 1, fit.notes  # the one thing wrong, not a list of everything
    if "degC/min" in says:
        assert 4.8 < fit.ramp_max_degc_per_min < 5.2


def test_refusals_are_one_line_with_the_reason() -> None:
    temp, t, gyro, accel = Chamber(lo_degc=20.0, hi_degc=21.0).run(1)
    with pytest.raises(CalibrationRefused, match="fewer than the 8 a thermal fit needs") as caught:
        fit_thermal(temp, t, gyro, accel)
    assert "\n" not in str(caught.value)
    temp[100] = math.nan
    with pytest.raises(CalibrationRefused, match="not a number on 1 still samples"):
        fit_thermal(temp, t, gyro, accel)
    inputs = Inputs.in_units(gyro, accel, None, 0.2, gyro_lsb_per_dps=14.375, accel_lsb_per_g=256.0)
    with pytest.raises(CalibrationRefused) as caught:
        thermal(inputs, stationary(inputs))
    assert str(caught.value) == NO_TEMPERATURE


def test_a_glitch_does_not_move_a_bin() -> None:
    temp, t, gyro, accel = Chamber().run(1)
    clean = fit_thermal(temp, t, gyro, accel)
    spiky = gyro.copy()
    spiky[[1000, 5000, 9000], 1] += 1400.0  # I2C spikes of 1,400 deg/s
    fit = fit_thermal(temp, t, spiky, accel)
    assert "3 still samples left out as glitches" in fit.notes[0]
    a, b = clean.gyro.axes[1], fit.gyro.axes[1]
    assert a.order == b.order and abs(a.coeffs[0] - b.coeffs[0]) < 0.05 * a.coeffs_ci95[0]


def test_the_midline_is_clipped_to_the_range_it_was_fitted_on() -> None:
    fit = _fit(Chamber())
    a = fit.gyro.axes[0]
    inside = fit.at(a, [fit.t_ref_degc, fit.t_max_degc])
    assert inside[0] == a.at_ref
    assert fit.at(a, fit.t_max_degc + 20.0) == inside[1]
    assert fit.t_min_degc <= fit.t_ref_degc <= fit.t_max_degc and fit.t_ref_degc == round(fit.t_ref_degc, 1)


# -- the record's section -----------------------------------------------------------------------------------------

AXIS_KEYS = {"order", "at_ref", "at_ref_ci95", "coeffs", "coeffs_ci95", "cv_rmse", "residual_rms", "residual_max",
             "fit_p2p", "raw_p2p", "gap", "gap_max"}  # fmt: skip
SECTION_KEYS = {"t_ref_degc", "t_min_degc", "t_max_degc", "range_degc", "ramp_max_degc_per_min", "samples", "enough",
                "notes", "gyro", "accel", "bins"}  # fmt: skip


@pytest.fixture(scope="module")
def section() -> dict[str, Any]:
    record = CalibrationRecord(device_uid="ab", thermal=thermal_record(_fit(Chamber(cool=False))))
    out: dict[str, Any] = json.loads(json.dumps(record.to_json()))
    return out


def test_the_section_is_the_format_and_reads_back_as_written(section: dict[str, Any]) -> None:
    th = section["thermal"]
    assert set(th) == SECTION_KEYS
    assert th["gyro"]["unit"] == "deg/s" and th["accel"]["unit"] == "g"
    for sensor in ("gyro", "accel"):
        assert set(th[sensor]) == {"unit", "axes"} and len(th[sensor]["axes"]) == 3
        assert all(set(a) == AXIS_KEYS for a in th[sensor]["axes"])
    assert set(th["bins"]) == {"temp_degc", "heating", "n", "gyro_dps", "accel_g"}
    assert sum(th["bins"]["n"]) == th["samples"]
    record = CalibrationRecord.from_json(section, source="r.json")
    assert record.thermal is not None and record.thermal.gyro.axes[2].order == th["gyro"]["axes"][2]["order"]
    assert record.to_json() == section
    extra = copy.deepcopy(section)
    extra["thermal"]["gyro"]["axes"][0]["later"] = [1, 2]  # a newer writer's key survives a read and a write
    assert CalibrationRecord.from_json(extra, source="r.json").to_json() == extra


def test_a_record_without_the_section_reads_as_before() -> None:
    golden = Path(__file__).resolve().parents[1] / "loop" / "golden" / "tuned-record.json"
    text = golden.read_text()
    record = CalibrationRecord.from_json(json.loads(text), source=str(golden))
    assert record.thermal is None
    assert json.dumps(record.to_json(), indent=1) + "\n" == text
    assert "thermal" in {f.name for f in fields(CalibrationRecord)}


def _set(path: str, value: object) -> Callable[[dict[str, Any]], None]:
    def change(obj: dict[str, Any]) -> None:
        *parents, last = path.split(".")
        node: Any = obj["thermal"]
        for key in parents:
            node = node[int(key)] if key.isdigit() else node[key]
        if value is KeyError:
            del node[last]
        else:
            node[int(last) if last.isdigit() else last] = value

    return change


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (_set("t_ref_degc", KeyError), "thermal.t_ref_degc is missing"),
        (_set("gyro.axes.0.coeffs", [0.1, 0.2]), "thermal.gyro.axes[0].coeffs [0.1, 0.2] is not a list of 3 finite"),
        (_set("accel.axes.1.order", 4), "thermal.accel.axes[1].order 4 is not a whole number 1..3"),
        (_set("gyro.axes.2.at_ref", math.nan), "thermal.gyro.axes[2].at_ref nan is not a finite number"),
        (_set("gyro.axes", []), "thermal.gyro.axes [] is not a list of 3 axes"),
        (_set("gyro.unit", "rad/s"), "thermal.gyro.unit 'rad/s' is not 'deg/s'"),
        (_set("bins.heating", [1]), "thermal.bins.heating [1] is not a list of true and false"),
        (_set("bins.n", [5]), "thermal.bins.n [5] is not as long as temp_degc"),
        (_set("samples", 3), "thermal.samples 3 is not the bins' count"),
        (_set("t_ref_degc", 99.0), "thermal.t_ref_degc 99.0 is not inside [t_min_degc, t_max_degc]"),
        (_set("gyro.axes.0.gap_max", 0.1), "thermal.gyro.axes[0].gap_max 0.1 is not null exactly when gap is"),
        (_set("notes", "short"), "thermal.notes 'short' is not a list of strings"),
        (_set("enough", "yes"), "thermal.enough 'yes' is not true or false"),
    ],
    ids=lambda v: v if isinstance(v, str) else "",
)
def test_a_hostile_or_truncated_section_is_one_line(
    section: dict[str, Any], change: Callable[[dict[str, Any]], None], says: str
) -> None:
    obj = copy.deepcopy(section)
    change(obj)
    with pytest.raises(UsageError) as caught:
        CalibrationRecord.from_json(obj, source="r.json")
    message = str(caught.value)
    assert message.startswith("r.json: thermal.") and says in message and "\n" not in message


def test_coefficients_above_the_order_are_refused(section: dict[str, Any]) -> None:
    obj = copy.deepcopy(section)
    axis = obj["thermal"]["accel"]["axes"][0]
    axis["order"] = 1
    with pytest.raises(UsageError, match=r"thermal.accel.axes\[0\].coeffs .* is not zero above the order \(1\)"):
        CalibrationRecord.from_json(obj, source="r.json")
    obj["thermal"] = [1]
    with pytest.raises(UsageError, match=r"r\.json: thermal is list, not an object"):
        CalibrationRecord.from_json(obj, source="r.json")


# -- calibrate --thermal ------------------------------------------------------------------------------------------

GYRO_LSB, ACCEL_LSB = 14.375, 256.0


def write_chamber_capture(path: Path, chamber: Chamber, *, temperature: bool = True) -> Path:
    """A chamber run as a capture of the reference board (counts of its scales), as `hilstation import` writes one."""
    temp, _, gyro, accel = chamber.run(7)
    preset = PRESETS["itg3200-adxl345"]
    data = ImportedData(
        gyro_raw_lsb=np.rint(gyro * GYRO_LSB).astype(np.int64),
        accel_raw_lsb=np.rint(accel * ACCEL_LSB).astype(np.int64),
        temp_raw_lsb=np.rint((temp - preset.temp_offset_degc) * preset.temp_lsb_per_degc).astype(np.int64)
        if temperature
        else None,
        sample_period_us=round(chamber.ts_s * 1e6),
        gyro_lsb_per_dps=GYRO_LSB,
        accel_lsb_per_g=ACCEL_LSB,
        temp_lsb_per_degc=preset.temp_lsb_per_degc,
        temp_offset_degc=preset.temp_offset_degc,
        source={"files": [{"path": "chamber", "sha256": "0" * 64}], "preset": "itg3200-adxl345", "timing": "chamber"},
    )
    write_import(data, path, label="chamber", overwrite=True)
    return path


# 10 Hz, and the accelerometer's noise about one LSB (the counts' rounding is then noise, not a staircase)
CLI_CHAMBER = Chamber(ts_s=0.1, n_g=1.2e-3)


@pytest.fixture(scope="module")
def chamber_capture(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_chamber_capture(tmp_path_factory.mktemp("chamber") / "chamber.mcap", CLI_CHAMBER)


def test_calibrate_thermal_writes_the_section_and_says_it(chamber_capture: Path, tmp_path: Path) -> None:
    record_path = tmp_path / "r.json"
    proc = hilstation("calibrate", str(chamber_capture), "--thermal", "--out", str(record_path))
    assert proc.returncode == 0, proc.stderr
    record = json.loads(record_path.read_text())
    th = record["thermal"]
    assert th["enough"] is True and th["notes"] == [] and th["range_degc"] > 39
    for sensor, c0, polys in (("gyro", BIAS_DPS, CUBIC_DPS), ("accel", READING_G, CUBIC_G)):
        for j, a in enumerate(th[sensor]["axes"]):
            assert a["order"] == 3
            truth = truth_about(c0[j], polys[j], th["t_ref_degc"])
            assert abs(a["coeffs"][0] - truth[1]) <= a["coeffs_ci95"][0], (sensor, j)
            assert a["gap"] is not None
    assert record["stationary"]["gyro"]["x"]["bias_dps"] is not None  # everything calibrate does besides
    assert "thermal: " in proc.stdout and "max/p-p" in proc.stdout
    assert len(re.findall(r"^    [xyz] +3  ", proc.stdout, flags=re.MULTILINE)) == 6  # per sensor and axis: order 3
    again = calibrate(CalibrateRequest(chamber_capture, out=record_path))  # without --thermal
    assert again.thermal is None
    assert json.loads(record_path.read_text())["thermal"] == th  # kept: this run did not fit one
    g = th["gyro"]["axes"]
    c1 = ", ".join(f"{a['coeffs'][0]:+.4f} +- {a['coeffs_ci95'][0]:.4f}" for a in g)
    gaps = ", ".join(f"{a['gap']:+.3f}" for a in g)
    SUMMARY.append(
        f"calibrate --thermal, a 5-45-5 degC chamber capture: gyro c1 {c1} deg/s/degC, gap {gaps} deg/s "
        "(truth -0.050, +0.050, -0.040)"
    )


def test_calibrate_thermal_refuses_a_capture_without_temperature(tmp_path: Path) -> None:
    path = write_chamber_capture(tmp_path / "no-temp.mcap", Chamber(ts_s=0.5, hold_min=0.0), temperature=False)
    proc = hilstation("calibrate", str(path), "--thermal", "--out", str(tmp_path / "r.json"))
    assert proc.returncode == 2
    assert "holds no temperature" in proc.stderr and proc.stderr.count("\n") == 1
    assert not (tmp_path / "r.json").exists()
    both = hilstation("calibrate", str(path), "--thermal", "--tumble", "--out", str(tmp_path / "r.json"))
    assert both.returncode == 2 and "--thermal fits a still warm-up run" in both.stderr


@pytest.mark.slow
def test_calibrate_thermal_on_the_simulated_chamber(tmp_path_factory: pytest.TempPathFactory, tmp_path: Path) -> None:
    """55 minutes of the itg3200-adxl345 board through the simulator's heat-cool program (5 -> 45 -> 5 degC, the
    MEMS structure 15 s behind the die sensor, a hysteresis gap of 0.05 / 0.05 / 0.04 deg/s)."""
    capture = thermal_chamber_capture(tmp_path_factory)
    proc = hilstation("calibrate", str(capture), "--thermal", "--out", str(tmp_path / "r.json"))
    assert proc.returncode == 0, proc.stderr
    th = json.loads((tmp_path / "r.json").read_text())["thermal"]
    assert th["range_degc"] > 35 and th["enough"], th["notes"]
    for a, gap in zip(th["gyro"]["axes"], (-0.05, 0.05, -0.04), strict=True):
        assert a["order"] >= 2 and a["gap"] is not None and a["gap"] * gap > 0
        assert a["residual_max"] < 0.1 * a["raw_p2p"]
    g = th["gyro"]["axes"]
    SUMMARY.append(
        "calibrate --thermal, simulated heat-cool 55 min: gyro orders "
        + "/".join(str(a["order"]) for a in g)
        + ", residual max "
        + "/".join(f"{100 * a['residual_max'] / a['raw_p2p']:.1f}%" for a in g)
        + " of p-p, gap "
        + "/".join(f"{a['gap']:+.3f}" for a in g)
        + " deg/s"
    )
