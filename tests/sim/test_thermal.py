"""The simulated board's thermal scenario: programs, the [thermal] table, the truth (cubic, lag, hysteresis), the
simulator following it through a chamber run, chunking, and the profiles without the table left as they were."""

from __future__ import annotations

import argparse
import hashlib
import itertools
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hilstation.cli import sim_cmd
from hilstation.errors import UsageError
from hilstation.sim import sensors, thermal
from hilstation.sim.firmware import Firmware
from hilstation.sim.flash import MemoryFlash
from hilstation.sim.options import SimOptions, options_from_pairs, parse_sim_url
from hilstation.sim.profile import SensorProfile, load_profile
from hilstation.sim.sensors import SensorBlock, SensorSimulator
from hilstation.sim.thermal import ProgramKind, Sensor, parse_program

ROOT = Path(__file__).resolve().parents[2]
ITG_TOML = ROOT / "calibration" / "profiles" / "itg3200-adxl345.toml"
HEAT_COOL_READS = 330_000  # 55 minutes at 100 Hz


@pytest.fixture(scope="module")
def itg() -> SensorProfile:
    return load_profile("itg3200-adxl345")


@pytest.fixture(scope="module")
def paper() -> SensorProfile:
    return load_profile("paper")


def _temp_c(block: SensorBlock) -> np.ndarray:
    """The die temperature as a host decodes it from the counts (the ITG-3200 datasheet's formula)."""
    return 35.0 + (block.temp_raw_lsb.astype(np.float64) + 13200.0) / 280.0


# -- programs -------------------------------------------------------------------------------------------


def test_presets_follow_their_definitions() -> None:
    warmup = parse_program("warmup")
    assert warmup.kind is ProgramKind.EXPONENTIAL
    np.testing.assert_allclose(
        warmup.temperature_c([0.0, 480.0, 1800.0]), [5.0, 5 + 40 * (1 - np.exp(-1)), 44.06], atol=0.01
    )
    heat_cool = parse_program("heat-cool")
    minutes = np.array([0, 12.5, 25, 27.5, 30, 42.5, 55, 120])
    np.testing.assert_allclose(heat_cool.temperature_c(minutes * 60), [5, 25, 45, 45, 45, 25, 5, 5])
    assert heat_cool.duration_s == 55 * 60
    np.testing.assert_allclose(parse_program("cool").temperature_c([0, 900, 1800, 4000]), [45, 25, 5, 5])
    np.testing.assert_allclose(parse_program(" Ramp ").temperature_c([0, 900, 1800, 4000]), [5, 25, 45, 45])


def test_a_custom_program_is_piecewise_linear_and_holds_its_last_value() -> None:
    program = parse_program("-10@0, 60@1h30m, 60@7200, 20@2.5h,25@9060s")
    assert program.times_s == (0.0, 5400.0, 7200.0, 9000.0, 9060.0)
    np.testing.assert_allclose(
        program.temperature_c([-5.0, 2700.0, 6000.0, 8100.0, 9030.0, 1e6]), [-10, 25, 60, 40, 22.5, 25]
    )
    assert parse_program("25@0").temperature_c(np.array([0.0, 1e5])).tolist() == [25.0, 25.0]
    assert parse_program("5@0s,45@30m").times_s == parse_program("5@0.0m,45@1800").times_s == (0.0, 1800.0)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("hot", r"unknown thermal program 'hot': a preset \(warmup, heat-cool, cool, ramp\)"),
        ("5@0,45@30m,40@30m", r"times must increase \('40@30m' does not\)"),
        ("5@0,45@30m,40@20m", r"times must increase"),
        ("5@10s,45@30m", r"the first point must be at time 0"),
        ("5@0,90@30m", r"90 degC is outside -40..85 degC"),
        ("-41@0", r"-41 degC is outside"),
        ("nan@0", r"nan degC is outside"),
        ("5@0,warm@30m", r"'warm' is not a temperature in degC"),
        ("5@0,45@soon", r"'soon' is not a time"),
        ("5@0,45@inf", r"'inf' is not a finite time"),
        ("5@0,45@-30m", r"'-30m' is not a time"),
        ("5@0,,45@30m", r"'' is not TEMP_C@TIME"),
        ("5@0,45", r"thermal program '5@0,45': '45' is not TEMP_C@TIME"),
    ],
)
def test_bad_programs_are_refused_in_one_line(text: str, message: str) -> None:
    with pytest.raises(UsageError, match=message) as info:
        parse_program(text)
    assert "\n" not in str(info.value)


def test_the_option_travels_through_urls_and_flags() -> None:
    url = "sim://?profile=itg3200-adxl345&thermal=heat-cool&speed=max"
    assert parse_sim_url(url).thermal == "heat-cool"
    assert parse_sim_url("sim://?thermal=5@0,45@30m").thermal == "5@0,45@30m"
    assert parse_sim_url("sim://?thermal=none").thermal is None and SimOptions().thermal is None
    with pytest.raises(UsageError, match="times must increase"):
        parse_sim_url("sim://?thermal=5@0,45@0")
    parser = argparse.ArgumentParser()
    sim_cmd.add_arguments(parser)
    args = parser.parse_args(["--profile", "itg3200-adxl345", "--thermal", "heat-cool"])
    assert options_from_pairs(sim_cmd._pairs(args)).thermal == "heat-cool"


def test_hilstation_sim_refuses_a_bad_program_in_one_line() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "hilstation", "sim", "--thermal", "5@0,99@1h"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode != 0
    assert proc.stderr == "hilstation: error: thermal program '5@0,99@1h': 99 degC is outside -40..85 degC\n"


def test_the_boards_sensors_get_the_program() -> None:
    options = parse_sim_url("sim://?profile=itg3200-adxl345&thermal=heat-cool&speed=max&flash=none")
    sensors_ = Firmware(options, MemoryFlash()).sensors
    assert sensors_.thermal is not None and sensors_.thermal.text == "heat-cool"


# -- the [thermal] table ---------------------------------------------------------------------------------


def test_only_the_datasheet_profile_has_a_thermal_table(itg: SensorProfile, paper: SensorProfile) -> None:
    assert paper.thermal is None and load_profile("ideal").thermal is None
    assert itg.thermal is not None
    assert 10.0 <= itg.thermal.lag_s <= 30.0 and 2.0 <= itg.thermal.hysteresis_width_c <= 5.0


def test_the_thermal_table_is_checked_key_by_key(tmp_path: Path) -> None:
    text = ITG_TOML.read_text()
    bad = tmp_path / "itg3200-adxl345.toml"
    bad.write_text(re.sub(r"\nlag_s = .*\n", "\n", text))
    with pytest.raises(UsageError, match=r"\[thermal\]\.lag_s is missing"):
        load_profile(str(bad))
    bad.write_text(text.replace("\nlag_s = ", "\nlag_sec = 1.0\nlag_s = "))
    with pytest.raises(UsageError, match=r"\[thermal\]\.lag_sec is not a known key"):
        load_profile(str(bad))
    bad.write_text(re.sub(r"\nhysteresis_width_c = [^ ]*", "\nhysteresis_width_c = 0.0", text))
    with pytest.raises(UsageError, match=r"\[thermal\]\.hysteresis_width_c must be a finite number in \(0.0"):
        load_profile(str(bad))
    bad.write_text(re.sub(r"\ngyro_c3_dps_per_c3 = [^#]*", "\ngyro_c3_dps_per_c3 = [1e-5, 1e-5]  ", text))
    with pytest.raises(UsageError, match=r"\[thermal\]\.gyro_c3_dps_per_c3 must be a list of 3 numbers"):
        load_profile(str(bad))


# -- the truth -----------------------------------------------------------------------------------------


def test_the_midline_is_a_visible_curve_of_the_stated_size(itg: SensorProfile) -> None:
    temp_c = np.linspace(5.0, 45.0, 401)
    for sensor, span in ((Sensor.GYRO, (1.0, 2.0)), (Sensor.ACCEL, (0.03, 0.2))):
        curve = thermal.midline(itg, sensor, temp_c)
        coeffs = thermal.midline_coefficients(itg, sensor)
        d = temp_c - itg.temperature.reference_c
        np.testing.assert_allclose(curve, np.polynomial.polynomial.polyval(d, coeffs).T, rtol=0, atol=1e-12)
        p2p = np.ptp(curve, axis=0)
        assert np.all((span[0] <= p2p) & (p2p <= span[1])), p2p
        line = np.polynomial.polynomial.polyfit(d, curve, 1)
        miss = np.abs(curve - np.polynomial.polynomial.polyval(d, line).T).max(axis=0)
        assert np.all(miss > 0.15 * p2p), miss / p2p  # not a line: a linear fit misses by 15 % of the span
        gap = 2 * np.abs(thermal.hysteresis(itg, sensor))
        assert np.all((0.02 * p2p <= gap) & (gap <= 0.04 * p2p)), gap / p2p


UP_AND_DOWN = "5@0,5@1h,45@1h40m,45@2h40m,5@3h20m,5@4h20m"  # 1 degC/min, an hour's hold at each end
DT_S = 0.1  # a coarser grid than the simulator's for the long trajectories: the truth takes any dt_s


def _up_and_down() -> np.ndarray:
    return parse_program(UP_AND_DOWN).temperature_c(np.arange(0, 15_600, DT_S))


def test_heating_minus_cooling_is_twice_the_hysteresis_after_a_full_reversal(itg: SensorProfile) -> None:
    temp_c = _up_and_down()
    r = thermal.structure_response(itg, temp_c, dt_s=DT_S)
    assert r.branch[0] == -1.0 and r.structure_c[0] == temp_c[0]
    assert r.branch.min() == -1.0 and r.branch.max() == 1.0
    heating, cooling = slice(36_000, 60_000), slice(96_000, 120_000)  # the two ramps, 3600-6000 s, 9600-12000 s
    # ten minutes into a ramp (10 degC) the branch has switched fully: the width is 3 degC
    assert np.all(r.branch[heating][6000:] == 1.0) and np.all(r.branch[cooling][6000:] == -1.0)
    assert -1.0 < r.branch[heating][1000] < 1.0  # ... and not at once
    for sensor in Sensor:
        bias = thermal.bias_at(itg, sensor, r.structure_c, r.branch)
        at = np.array([15.0, 25.0, 35.0])  # past the switching width after each reversal
        up = np.stack([np.interp(at, r.structure_c[heating], bias[heating][:, j]) for j in range(3)], axis=1)
        down_t, down_b = r.structure_c[cooling][::-1], bias[cooling][::-1]
        down = np.stack([np.interp(at, down_t, down_b[:, j]) for j in range(3)], axis=1)
        np.testing.assert_allclose(up - down, np.broadcast_to(2 * thermal.hysteresis(itg, sensor), (3, 3)), atol=1e-9)
        np.testing.assert_allclose((up + down) / 2, thermal.midline(itg, sensor, at), atol=1e-9)


def test_the_structure_lags_the_die_by_lag_s(itg: SensorProfile) -> None:
    assert itg.thermal is not None
    ramp = parse_program("5@0,45@30m").temperature_c(np.arange(0, 1800, 0.01))
    r = thermal.structure_response(itg, ramp)
    rate_c_per_s = 40.0 / 1800.0
    # a first-order lag behind a ramp settles lag_s behind it (less half a step: the zero-order hold)
    assert abs((ramp[-1] - r.structure_c[-1]) / rate_c_per_s - itg.thermal.lag_s) < 0.01
    no_lag = replace(itg, thermal=replace(itg.thermal, lag_s=0.0))
    assert np.array_equal(thermal.structure_response(no_lag, ramp).structure_c, ramp)


def test_a_profile_without_the_table_is_linear_in_the_die_temperature(paper: SensorProfile) -> None:
    temp_c = parse_program("heat-cool").temperature_c(np.arange(0, 3300, 0.5))
    r = thermal.structure_response(paper, temp_c, dt_s=0.5)
    assert np.array_equal(r.structure_c, temp_c) and np.all(r.branch == 0.0)
    d = (temp_c - paper.temperature.reference_c)[:, None]
    expected = np.asarray(paper.gyro.bias_dps) + d * np.asarray(paper.gyro.tempco_dps_per_c)
    assert np.array_equal(thermal.true_gyro_bias_dps(paper, temp_c, dt_s=0.5), expected)
    expected_g = np.asarray(paper.accel.offset_g) + d * np.asarray(paper.accel.offset_tempco_g_per_c)
    assert np.array_equal(thermal.true_accel_offset_g(paper, temp_c, dt_s=0.5), expected_g)


def test_the_truth_goes_on_from_a_state_to_the_same_bits(itg: SensorProfile) -> None:
    temp_c = _up_and_down() + np.random.default_rng(3).normal(0.0, 0.05, 156_000)  # a noisy reading, too
    whole = thermal.structure_response(itg, temp_c)
    cuts = [0, 1, 400, 401, 90_000, 150_003, temp_c.size]  # a piece of one sample, one across a reversal
    state = None
    parts_t, parts_s = [], []
    for a, b in itertools.pairwise(cuts):
        r = thermal.structure_response(itg, temp_c[a:b], state=state)
        parts_t.append(r.structure_c)
        parts_s.append(r.branch)
        state = r.state
    assert np.array_equal(np.concatenate(parts_t), whole.structure_c)
    assert np.array_equal(np.concatenate(parts_s), whole.branch)
    assert state == whole.state
    tail = thermal.true_gyro_bias_dps(itg, temp_c[1000:], state=thermal.structure_response(itg, temp_c[:1000]).state)
    assert np.array_equal(tail, thermal.true_gyro_bias_dps(itg, temp_c)[1000:])


# -- the simulator --------------------------------------------------------------------------------------


def _fields(block: SensorBlock) -> list[np.ndarray]:
    b = block
    return [
        b.gyro_raw_lsb,
        b.accel_raw_lsb,
        b.temp_raw_lsb,
        b.true_rate_dps,
        b.true_temp_c,
        b.true_gyro_bias_dps,
        b.true_accel_offset_g,
    ]


def test_chunk_boundaries_change_nothing(itg: SensorProfile, monkeypatch: pytest.MonkeyPatch) -> None:
    """The same record made in 4 s and in 1 s internal chunks, read in uneven blocks: the lag filter and the
    hysteresis state carry across, so every count and every truth is the same bit for bit."""
    program = "5@0,45@2m,45@2.5m,5@4.5m"  # both reversals inside the record, 27,000 reads
    whole = SensorSimulator(itg, seed=5, thermal=program, motion="sine:axis=pitch,amp=3,freq=0.2").next_block(27_000)
    monkeypatch.setattr(sensors, "CHUNK_S", 1)
    sim = SensorSimulator(itg, seed=5, thermal=program, motion="sine:axis=pitch,amp=3,freq=0.2")
    blocks = [sim.next_block(n) for n in (1, 99, 3_333, 10_000, 13_567)]
    for got, want in zip(zip(*(_fields(b) for b in blocks), strict=True), _fields(whole), strict=True):
        assert np.array_equal(np.concatenate(got), want)
    assert np.ptp(whole.true_gyro_bias_dps[:, 0]) > 0.5  # the record did cross the curve


@pytest.fixture(scope="module")
def chamber(itg: SensorProfile) -> SensorBlock:
    """A 55-minute heat-cool chamber run of the datasheet board at 100 Hz (about 1.5 s)."""
    return SensorSimulator(itg, seed=1, thermal="heat-cool").next_block(HEAT_COOL_READS)


def _bin_means(values: np.ndarray, temp_c: np.ndarray, select: np.ndarray, outlier: float) -> dict[float, np.ndarray]:
    """Per 1 degC bin of temp_c (from 5 to 45) among the selected samples: the mean of values (N, 3), the I2C
    spikes (farther than `outlier` from the bin's median) left out."""
    out: dict[float, np.ndarray] = {}
    low = np.floor(temp_c)
    for edge in np.arange(5.0, 45.0):
        rows = values[select & (low == edge)]
        if rows.shape[0] >= 1000:
            rows = rows[np.all(np.abs(rows - np.median(rows, axis=0)) < outlier, axis=1)]
            out[float(edge)] = rows.mean(axis=0)
    return out


def test_a_chamber_run_follows_the_program(itg: SensorProfile, chamber: SensorBlock) -> None:
    t_s = np.arange(HEAT_COOL_READS) * 0.01
    program_c = parse_program("heat-cool").temperature_c(t_s)
    wander = itg.temperature.wander_c
    assert np.abs(chamber.true_temp_c - program_c).max() < 5 * wander  # the program plus the room's wander
    assert np.abs(_temp_c(chamber) - chamber.true_temp_c).std() < 1.5 * itg.temperature.noise_c


def test_the_gyro_and_the_accelerometer_follow_the_truth_through_heating_and_cooling(
    itg: SensorProfile, chamber: SensorBlock
) -> None:
    """Bin means of the counts against the truth computed from the temperature a host reads: within the noise
    (the white noise over ~3,700 reads, the bias instability and random walk: a few mdeg/s), the hysteresis
    gap as the truth has it, and the accelerometer reading minus its true offset flat while the offset moves."""
    t_s = np.arange(HEAT_COOL_READS) * 0.01
    temp_c = _temp_c(chamber)
    gyro_dps = chamber.gyro_raw_lsb / itg.gyro.sensitivity_lsb_per_dps
    accel_g = chamber.accel_raw_lsb / itg.accel.sensitivity_lsb_per_g
    true_gyro = thermal.true_gyro_bias_dps(itg, temp_c)
    true_accel = thermal.true_accel_offset_g(itg, temp_c)
    # five minutes into each ramp: past the branch's switching width
    branches = {"heating": (t_s > 300) & (t_s < 1500), "cooling": (t_s > 2100) & (t_s < 3300)}
    measured, truth = {}, {}
    for name, select in branches.items():
        measured[name] = _bin_means(gyro_dps, temp_c, select, outlier=5.0)
        truth[name] = _bin_means(true_gyro, temp_c, select, outlier=5.0)
        assert len(measured[name]) >= 30
        worst = max(float(np.abs(measured[name][k] - truth[name][k]).max()) for k in measured[name])
        assert worst < 0.03, (name, worst)
        residual = _bin_means(accel_g, temp_c, select, outlier=0.1)
        offset = _bin_means(true_accel, temp_c, select, outlier=0.1)
        gravity = np.array([residual[k] - offset[k] for k in residual])
        moved = np.ptp(np.array(list(offset.values())), axis=0)
        assert np.all(moved > 0.02), moved  # the offsets moved by 20 mg and more
        assert np.all(np.ptp(gravity, axis=0) < 0.0025), np.ptp(gravity, axis=0)  # ... and the counts with them
    both = [k for k in measured["heating"] if k in measured["cooling"] and 15.0 <= k < 35.0]
    gap = np.mean([measured["heating"][k] - measured["cooling"][k] for k in both], axis=0)
    true_gap = np.mean([truth["heating"][k] - truth["cooling"][k] for k in both], axis=0)
    np.testing.assert_allclose(gap, true_gap, atol=0.01)
    # visible: beyond 2h itself, the lag adds (the heating branch reads as a cooler part)
    assert np.all(np.abs(gap) > 2 * np.abs(thermal.hysteresis(itg, Sensor.GYRO)))
    assert np.all(np.sign(gap) == np.sign(thermal.hysteresis(itg, Sensor.GYRO)))


def test_the_blocks_truth_is_the_thermal_truth_plus_the_random_bias(itg: SensorProfile, chamber: SensorBlock) -> None:
    thermal_part = thermal.true_gyro_bias_dps(itg, chamber.true_temp_c)
    random_part = chamber.true_gyro_bias_dps - thermal_part
    # the bias instability (3 mdeg/s) and the random walk (3e-5 deg/s/sqrt(s) over 55 min): small beside the curve
    assert np.abs(random_part).max() < 0.02 and np.ptp(thermal_part[:, 0]) > 1.0
    offset = chamber.true_accel_offset_g - thermal.true_accel_offset_g(itg, chamber.true_temp_c)
    assert np.abs(offset).max() < 6 * max(itg.accel.wander_g)


# -- the profiles without the table ---------------------------------------------------------------------


# sha256 of the gyro, accelerometer and temperature counts of the first 30,000 reads (seed 3), made by the
# simulator before the [thermal] table existed: a profile without it must keep every bit
PAPER_DIGESTS = {
    None: "8b9147b54026e2bbd960861e71e7de9a50085e1c20eecfd50b6ff682d170a4b4",
    "steps:axis=pitch,amp=10,dwell=5,rise=0.2": "0f9e7b5d97c645d02e99604fcc3a4c5511c785d9a27d5983f4cbd03233e87afe",
}


@pytest.mark.parametrize("motion", list(PAPER_DIGESTS))
def test_the_paper_profile_is_unchanged_bit_for_bit(paper: SensorProfile, motion: str | None) -> None:
    block = SensorSimulator(paper, seed=3, motion=motion).next_block(30_000)
    digest = hashlib.sha256()
    for counts in (block.gyro_raw_lsb, block.accel_raw_lsb, block.temp_raw_lsb):
        digest.update(np.ascontiguousarray(counts).tobytes())
    assert digest.hexdigest() == PAPER_DIGESTS[motion]


def test_a_program_on_the_paper_profile_moves_only_its_temperature(paper: SensorProfile) -> None:
    """Without a [thermal] table a program replaces the warm-up and nothing else: the same wander on top, and the
    bias and offset linear in the die temperature, with the same random terms."""
    t_s = np.arange(6000) * 0.01
    plain = SensorSimulator(paper, seed=2).next_block(6000)
    ramped = SensorSimulator(paper, seed=2, thermal="5@0,45@1m").next_block(6000)
    t = paper.temperature
    warmup_c = t.start_c + t.warmup_rise_c * (1 - np.exp(-t_s / t.warmup_tau_s))
    program_c = parse_program("5@0,45@1m").temperature_c(t_s)
    np.testing.assert_allclose(ramped.true_temp_c - program_c, plain.true_temp_c - warmup_c, rtol=0, atol=1e-12)
    moved_c = (ramped.true_temp_c - plain.true_temp_c)[:, None]
    np.testing.assert_allclose(
        ramped.true_gyro_bias_dps - plain.true_gyro_bias_dps, moved_c * paper.gyro.tempco_dps_per_c, atol=1e-12
    )
    np.testing.assert_allclose(
        ramped.true_accel_offset_g - plain.true_accel_offset_g, moved_c * paper.accel.offset_tempco_g_per_c, atol=1e-12
    )
