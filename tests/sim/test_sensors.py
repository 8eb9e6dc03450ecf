"""The simulated ITG-3200 + ADXL345: determinism, chunking, exact ideal counts, models, and the paper's figures."""

from __future__ import annotations

import importlib.util
import re
import sys
import time
from dataclasses import replace
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from hilstation.errors import UsageError
from hilstation.sim.motion import parse_motion
from hilstation.sim.profile import SensorProfile, available_profiles, load_profile
from hilstation.sim.sensors import ORIENTATIONS, SensorBlock, SensorSimulator
from tests.conftest import SUMMARY

ROOT = Path(__file__).resolve().parents[2]
LSB_DEG = float(np.degrees(1.0 / 256.0))  # one accelerometer count near level, in degrees of tilt


@pytest.fixture(scope="module")
def paper() -> SensorProfile:
    return load_profile("paper")


@pytest.fixture(scope="module")
def ideal() -> SensorProfile:
    return load_profile("ideal")


def _fields(block: SensorBlock) -> list[np.ndarray]:
    b = block
    return [b.gyro_raw_lsb, b.accel_raw_lsb, b.temp_raw_lsb, b.true_rate_dps, b.true_pitch_deg, b.true_roll_deg]


def _concat(blocks: list[SensorBlock]) -> list[np.ndarray]:
    return [np.concatenate(parts) for parts in zip(*(_fields(b) for b in blocks), strict=True)]


def _with_spikes(profile: SensorProfile, p_gyro: float, p_accel: float) -> SensorProfile:
    gyro = replace(profile.gyro, spike_probability=p_gyro, spike_min_lsb=1000, spike_max_lsb=5000)
    accel = replace(profile.accel, spike_probability=p_accel, spike_min_lsb=200, spike_max_lsb=1000)
    return replace(profile, gyro=gyro, accel=accel)


# -- profiles -------------------------------------------------------------------------------------------


def test_the_three_named_profiles_load() -> None:
    assert {"paper", "itg3200-adxl345", "ideal"} <= set(available_profiles())
    for name in ("paper", "itg3200-adxl345", "ideal"):
        assert load_profile(name).name == name


def test_a_profile_loads_by_path() -> None:
    src = ROOT / "calibration" / "profiles" / "ideal.toml"
    assert load_profile(str(src)).name == "ideal"


def test_unknown_profile_names_the_available_ones() -> None:
    with pytest.raises(UsageError, match=r"unknown sensor profile 'nope' \(available: .*paper"):
        load_profile("nope")


def test_a_bad_profile_value_names_file_and_key(tmp_path: Path) -> None:
    text = (ROOT / "calibration" / "profiles" / "ideal.toml").read_text()
    bad = tmp_path / "ideal.toml"
    bad.write_text(text.replace("spike_probability = 0.0", "spike_probability = 1.5", 1))
    with pytest.raises(UsageError, match=r"ideal.toml: \[gyro\]\.spike_probability must be"):
        load_profile(str(bad))
    bad.write_text(text.replace("\n[mounting]\n", "\n[mounting]\nyaw_deg = 1.0\n"))
    with pytest.raises(UsageError, match=r"\[mounting\]\.yaw_deg is not a known key"):
        load_profile(str(bad))


# -- determinism and chunking ---------------------------------------------------------------------------


def test_same_seed_same_output_other_seed_differs(paper: SensorProfile) -> None:
    motion = "steps:axis=pitch,amp=10,dwell=2"
    a = SensorSimulator(paper, seed=7, motion=motion).next_block(1500)
    b = SensorSimulator(paper, seed=7, motion=motion).next_block(1500)
    c = SensorSimulator(paper, seed=8, motion=motion).next_block(1500)
    for x, y in zip(_fields(a), _fields(b), strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a.gyro_raw_lsb, c.gyro_raw_lsb)
    assert not np.array_equal(a.accel_raw_lsb, c.accel_raw_lsb)


def test_output_does_not_depend_on_block_sizes(paper: SensorProfile) -> None:
    whole = SensorSimulator(paper, seed=3).next_block(350)
    sim = SensorSimulator(paper, seed=3)
    parts = [sim.next_block(100), sim.next_block(250)]
    for x, y in zip(_fields(whole), _concat(parts), strict=True):
        np.testing.assert_array_equal(x, y)
    # across several internal chunks, with motion, spikes and odd sizes
    profile = _with_spikes(paper, 0.01, 0.01)
    motion = "ramp:axis=roll,rate=5,amp=10,hold=1;steps:axis=pitch,amp=5,dwell=3"
    whole = SensorSimulator(profile, seed=4, motion=motion).next_block(2000)
    sim = SensorSimulator(profile, seed=4, motion=motion)
    parts = [sim.next_block(n) for n in (1, 37, 400, 0, 999, 563)]
    for x, y in zip(_fields(whole), _concat(parts), strict=True):
        np.testing.assert_array_equal(x, y)
    assert whole.spikes == sum(p.spikes for p in parts) > 0


def test_settings_changes_apply_at_the_same_read_whatever_the_block_sizes(paper: SensorProfile) -> None:
    a = SensorSimulator(paper, seed=5)
    first = a.next_block(300)
    a.set_dlpf(6)
    a.set_divider(4)
    out_a = _concat([first, a.next_block(700)])
    b = SensorSimulator(paper, seed=5)
    blocks = [b.next_block(100), b.next_block(200)]
    b.set_dlpf(6)
    b.set_divider(4)
    blocks += [b.next_block(50), b.next_block(650)]
    for x, y in zip(out_a, _concat(blocks), strict=True):
        np.testing.assert_array_equal(x, y)


def test_switching_spikes_on_leaves_the_noise_alone(paper: SensorProfile) -> None:
    clean = SensorSimulator(paper, seed=2).next_block(5000)
    spiky = SensorSimulator(_with_spikes(paper, 0.01, 0.0), seed=2).next_block(5000)
    np.testing.assert_array_equal(clean.accel_raw_lsb, spiky.accel_raw_lsb)
    np.testing.assert_array_equal(clean.temp_raw_lsb, spiky.temp_raw_lsb)
    differs = np.any(clean.gyro_raw_lsb != spiky.gyro_raw_lsb, axis=1)
    assert differs.sum() == spiky.spikes > 0


# -- the ideal part --------------------------------------------------------------------------------------


EXPECTED_UP = {
    "+z": (0, 0, 256),
    "-z": (0, 0, -256),
    "+x": (256, 0, 0),
    "-x": (-256, 0, 0),
    "+y": (0, 256, 0),
    "-y": (0, -256, 0),
}


@pytest.mark.parametrize("orientation", ORIENTATIONS)
def test_ideal_part_reads_exact_counts_in_each_orientation(ideal: SensorProfile, orientation: str) -> None:
    block = SensorSimulator(ideal, seed=1, orientation=orientation).next_block(600)
    assert block.gyro_raw_lsb.dtype == np.int16 and block.accel_raw_lsb.dtype == np.int16
    assert np.all(block.gyro_raw_lsb == 0)
    assert np.all(block.accel_raw_lsb == np.array(EXPECTED_UP[orientation], dtype=np.int16))
    assert block.spikes == 0


def test_ideal_level_attitude_is_zero(ideal: SensorProfile) -> None:
    block = SensorSimulator(ideal, seed=1).next_block(10)
    assert np.all(block.true_pitch_deg == 0.0) and np.all(block.true_roll_deg == 0.0)
    assert np.all(block.true_rate_dps == 0.0)


def test_unknown_orientation_lists_the_valid_ones(ideal: SensorProfile) -> None:
    with pytest.raises(UsageError, match=r"unknown orientation 'z' \(valid: \+z, -z, \+x, -x, \+y, -y\)"):
        SensorSimulator(ideal, seed=1, orientation="z")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"divider": 0}, "divider must be an integer in 1..100"),
        ({"gyro_dlpf_cfg": 7}, "DLPF_CFG must be an integer in 0..6"),
        ({"seed": -1}, "seed must be a non-negative integer"),
        ({"base_rate_hz": 999}, "base_rate_hz must be"),
        ({"motion": "spin:axis=yaw"}, "unknown kind 'spin'"),
        ({"motion": "steps:axis=yaw,amp=1,dwell=1"}, "axis must be one of pitch, roll"),
        ({"motion": "steps:axis=pitch,amp=1"}, "steps is missing dwell"),
        ({"motion": "ramp:axis=roll,rate=fast,amp=1"}, "rate='fast' is not a number"),
        ({"motion": "static:pitch=60;steps:axis=pitch,amp=40,dwell=1"}, "pitch reaches 100 deg"),
    ],
)
def test_bad_options_raise_usage_errors(ideal: SensorProfile, kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(UsageError, match=message):
        SensorSimulator(ideal, **{"seed": 1, **kwargs})  # type: ignore[arg-type]


def test_bad_block_length_and_settings(ideal: SensorProfile) -> None:
    sim = SensorSimulator(ideal, seed=1)
    with pytest.raises(UsageError, match="non-negative"):
        sim.next_block(-1)
    with pytest.raises(UsageError, match=r"1\.\.100"):
        sim.set_divider(101)
    with pytest.raises(UsageError, match=r"0\.\.6"):
        sim.set_dlpf(-1)
    assert sim.next_block(0).gyro_raw_lsb.shape == (0, 3)


# -- range, quantization, DLPF, spikes -------------------------------------------------------------------


def test_outputs_saturate_at_the_range_limits(ideal: SensorProfile) -> None:
    gyro = replace(ideal.gyro, bias_dps=(3000.0, -3000.0, 100.1))
    high = replace(ideal, gyro=gyro, accel=replace(ideal.accel, offset_g=(20.0, -20.0, 0.0)))
    block = SensorSimulator(high, seed=1).next_block(50)
    assert np.all(block.gyro_raw_lsb == np.array([32767, -32767, 1439], dtype=np.int16))
    assert np.all(block.accel_raw_lsb == np.array([4095, -4096, 256], dtype=np.int16))


def test_counts_are_the_nearest_integers_of_the_true_values(ideal: SensorProfile) -> None:
    # static tilt: the ideal accelerometer reads rint(256 * gravity in the body), half to even
    block = SensorSimulator(ideal, seed=1, motion="static:pitch=30,roll=-20").next_block(5)
    th, ph = np.radians(30.0), np.radians(-20.0)
    f = np.array([-np.sin(th), np.sin(ph) * np.cos(th), np.cos(ph) * np.cos(th)])
    assert np.all(block.accel_raw_lsb == np.rint(256.0 * f).astype(np.int16))
    # exact half counts round to even: offsets of 1.5 and 0.5 counts on x and z (no filter on this path)
    half = replace(ideal, accel=replace(ideal.accel, offset_g=(1.5 / 256, -2.5 / 256, 0.5 / 256)))
    assert np.all(SensorSimulator(half, seed=1).next_block(5).accel_raw_lsb == np.array([2, -2, 256]))
    # the gyro rounds to the nearest count: 1.5, 0.02 and -0.05 deg/s are 21.56, 0.29 and -0.72 counts
    const = replace(ideal, gyro=replace(ideal.gyro, bias_dps=(1.5, 0.02, -0.05)))
    gyro = SensorSimulator(const, seed=1).next_block(20).gyro_raw_lsb
    assert np.all(gyro == np.array([22, 0, -1], dtype=np.int16))


def test_noisy_output_is_integer_counts(paper: SensorProfile) -> None:
    block = SensorSimulator(paper, seed=1).next_block(1000)
    for arr in (block.gyro_raw_lsb, block.accel_raw_lsb, block.temp_raw_lsb):
        assert arr.dtype == np.int16
    # the gyro noise is below one count: most reads sit on -1, 0 or +1
    assert np.isin(block.gyro_raw_lsb, [-2, -1, 0, 1, 2]).mean() > 0.99


def test_narrower_dlpf_lowers_gyro_noise(paper: SensorProfile) -> None:
    stds = []
    for cfg in (0, 3, 6):
        gyro = SensorSimulator(paper, seed=1, gyro_dlpf_cfg=cfg).next_block(6000).gyro_raw_lsb
        stds.append(float(np.std(gyro[:, 0].astype(float))))
    assert stds[0] > 1.5 * stds[1] > 1.5 * 1.5 * stds[2]
    # switching mid-run: the reads after set_dlpf(6) are quieter than before
    sim = SensorSimulator(paper, seed=1, gyro_dlpf_cfg=0)
    before = sim.next_block(3000).gyro_raw_lsb[:, 0].astype(float)
    sim.set_dlpf(6)
    after = sim.next_block(3000).gyro_raw_lsb[:, 0].astype(float)
    assert sim.dlpf_cfg == 6 and np.std(after) < 0.5 * np.std(before)


def test_spikes_appear_at_about_the_configured_rate(ideal: SensorProfile) -> None:
    p, n = 0.004, 50_000
    block = SensorSimulator(_with_spikes(ideal, p, p), seed=9).next_block(n)
    expected = 2 * p * n  # gyro and accelerometer events
    assert abs(block.spikes - expected) < 5 * np.sqrt(expected)
    # on the ideal part every spike is visible: one axis of one read moved by 1000..5000 (gyro) counts
    gyro_hits = np.count_nonzero(block.gyro_raw_lsb, axis=1)
    accel_hits = np.any(block.accel_raw_lsb != np.array([0, 0, 256]), axis=1)
    assert np.all(gyro_hits <= 1)
    assert gyro_hits.sum() + accel_hits.sum() == block.spikes
    moved = np.abs(block.gyro_raw_lsb[gyro_hits == 1]).max(axis=1)
    assert moved.min() >= 1000 and moved.max() <= 5000


# -- motion ---------------------------------------------------------------------------------------------


def test_steps_give_the_right_true_pitch_and_accelerometer_tilt(ideal: SensorProfile) -> None:
    sim = SensorSimulator(ideal, seed=1, motion="steps:axis=pitch,amp=10,dwell=5")
    block = sim.next_block(2500)  # 25 s at 100 Hz: 0, +10, 0, -10, 0
    t_s = np.arange(2500) * 0.01
    expected = np.select([t_s < 5, t_s < 10, t_s < 15, t_s < 20], [0.0, 10.0, 0.0, -10.0], 0.0)
    np.testing.assert_allclose(block.true_pitch_deg, expected, atol=1e-9)
    np.testing.assert_allclose(block.true_roll_deg, 0.0, atol=1e-12)
    a = block.accel_raw_lsb.astype(float)
    accel_pitch = np.degrees(np.arctan2(-a[:, 0], np.hypot(a[:, 1], a[:, 2])))
    assert np.max(np.abs(accel_pitch - block.true_pitch_deg)) <= LSB_DEG


def test_ramp_rates_drive_the_gyro_and_integrate_to_the_angle(ideal: SensorProfile) -> None:
    sim = SensorSimulator(ideal, seed=1, motion="ramp:axis=roll,rate=5,amp=20,hold=4")
    block = sim.next_block(3000)
    roll = block.true_roll_deg
    # starts at 0 going up at 5 deg/s, holds +20 for 4 s from t = 4 s, then down to -20 by t = 16 s
    np.testing.assert_allclose(roll[[0, 200, 400, 600, 800, 1000, 1600]], [0, 10, 20, 20, 20, 10, -20], atol=1e-9)
    assert set(np.round(np.unique(block.true_rate_dps[:, 0]), 9)) <= {-5.0, 0.0, 5.0}
    # gyro X (roll rate, 14.375 LSB per deg/s) integrated at 100 Hz follows the true roll
    integrated = np.cumsum(block.gyro_raw_lsb[:, 0] / 14.375) * 0.01
    assert np.max(np.abs(integrated - roll)) < 0.2
    a = block.accel_raw_lsb.astype(float)
    accel_roll = np.degrees(np.arctan2(a[:, 1], a[:, 2]))
    assert np.max(np.abs(accel_roll - roll)) <= LSB_DEG


def test_pitch_about_y_is_gyro_y(ideal: SensorProfile) -> None:
    block = SensorSimulator(ideal, seed=1, motion="sine:axis=pitch,amp=5,freq=0.2").next_block(1000)
    rate = block.true_rate_dps
    expected = 5 * 2 * np.pi * 0.2 * np.cos(2 * np.pi * 0.2 * np.arange(1000) * 0.01)
    # backward difference over the last 1 ms; the first read (t = 0) has no motion behind it yet
    assert rate[0, 1] == 0.0
    np.testing.assert_allclose(rate[1:, 1], expected[1:], atol=0.02)
    assert np.all(rate[:, [0, 2]] == 0.0)
    gyro_dps = block.gyro_raw_lsb[:, 1] / 14.375
    assert np.corrcoef(gyro_dps, rate[:, 1])[0, 1] > 0.999


def test_motion_grammar() -> None:
    script = parse_motion("static:pitch=3 ; sine:axis=roll,amp=2,freq=0.5,start=1")
    pitch, roll = script.attitude_deg(np.array([0.0, 1.0, 1.5]))
    np.testing.assert_allclose(pitch, 3.0)
    np.testing.assert_allclose(roll, [0.0, 0.0, 2.0], atol=1e-12)
    assert parse_motion(None).stationary and parse_motion("none").stationary
    steps = parse_motion("steps:axis=pitch,amp=4,dwell=1,rise=0.5")
    np.testing.assert_allclose(steps.attitude_deg(np.array([0.9, 1.25, 1.5, 2.25, 3.5]))[0], [0, 2, 4, 2, -4])


# -- temperature and rate -------------------------------------------------------------------------------


def test_temperature_counts_follow_the_datasheet(ideal: SensorProfile, paper: SensorProfile) -> None:
    raw = SensorSimulator(ideal, seed=1).next_block(10).temp_raw_lsb
    assert np.all(raw == -16000)  # 25 degC: -13200 + (25 - 35) * 280
    assert np.all(35 + (raw + 13200) / 280 == 25.0)
    block = SensorSimulator(paper, seed=1).next_block(60_000)  # 10 min of warm-up
    temp_c = 35 + (block.temp_raw_lsb.astype(float) + 13200) / 280
    t = paper.temperature
    assert abs(temp_c[:100].mean() - t.start_c) < 0.2
    warmed = t.start_c + t.warmup_rise_c * (1 - np.exp(-600 / t.warmup_tau_s))
    assert abs(temp_c[-100:].mean() - warmed) < 0.2


def test_divider_changes_the_sample_period(ideal: SensorProfile) -> None:
    sim = SensorSimulator(ideal, seed=1, motion="ramp:axis=pitch,rate=10,amp=80")
    assert sim.sample_period_us == 10_000
    first = sim.next_block(100)
    assert sim.next_sample_time_us == 1_000_000
    sim.set_divider(4)
    assert sim.sample_period_us == 4_000 and sim.divider == 4
    second = sim.next_block(100)
    # a 10 deg/s ramp moves 0.1 deg per read at 100 Hz, 0.04 deg per read at 250 Hz
    np.testing.assert_allclose(np.diff(first.true_pitch_deg), 0.1, atol=1e-9)
    np.testing.assert_allclose(np.diff(second.true_pitch_deg), 0.04, atol=1e-9)
    np.testing.assert_allclose(second.true_pitch_deg[0] - first.true_pitch_deg[-1], 0.04, atol=1e-9)
    assert SensorSimulator(ideal, seed=1, divider=1).sample_period_us == 1_000


# -- the paper's figures ---------------------------------------------------------------------------------


def _calibration_tool() -> ModuleType:
    spec = importlib.util.spec_from_file_location("calibrate_paper_profile", ROOT / "tools/calibrate_paper_profile.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_paper_profile_reproduces_the_four_figures(paper: SensorProfile) -> None:
    tool = _calibration_tool()
    sim = SensorSimulator(paper, seed=1, orientation="+z", divider=10, gyro_dlpf_cfg=3)
    t0 = time.perf_counter()
    block = sim.next_block(360_000)  # one hour at 100 Hz
    elapsed = time.perf_counter() - t0
    got = tool.paper_figures(block.gyro_raw_lsb, block.accel_raw_lsb).as_tuple()
    want = tool.PAPER.as_tuple()
    errors = [abs(g - w) / w for g, w in zip(got, want, strict=True)]
    SUMMARY.append(
        "paper profile, seed 1, 1 h: "
        + ", ".join(
            f"{label} {g:.4f} ({100 * (g - w) / w:+.1f} %)" for label, g, w in zip(tool.LABELS, got, want, strict=True)
        )
        + f"; generated in {elapsed:.2f} s"
    )
    assert max(errors) < 0.10, dict(zip(tool.LABELS, got, strict=True))
    assert block.spikes == 0


def test_a_tumble_holds_every_pose_and_the_gyro_sees_the_turns(ideal: SensorProfile) -> None:
    from hilstation.sim.motion import TUMBLE_POSES

    dwell, move = 3.0, 2.0
    sim = SensorSimulator(ideal, seed=1, motion=f"tumble:dwell={dwell:g},move={move:g}")
    block = sim.next_block(int(len(TUMBLE_POSES) * (dwell + move) * 100))
    a = block.accel_raw_lsb.astype(float) / 256.0
    for k, (pitch, roll) in enumerate(TUMBLE_POSES):
        i = int((k * (dwell + move) + dwell / 2) * 100)  # the middle of the k-th dwell
        th, ph = np.radians(pitch), np.radians(roll)
        gravity = [-np.sin(th), np.sin(ph) * np.cos(th), np.cos(ph) * np.cos(th)]
        np.testing.assert_allclose(a[i], gravity, atol=1.5 / 256, err_msg=f"pose {k} {pitch, roll}")
        assert np.all(block.true_rate_dps[i] == 0.0)  # held still
    turning = np.linalg.norm(block.true_rate_dps, axis=1) > 0
    assert 0.3 < turning.mean() < 0.5  # 2 s of every 5 s
    assert np.abs(block.true_rate_dps).max() < 2000  # within the ITG-3200's range


@pytest.mark.parametrize(
    ("motion", "message"),
    [
        ("tumble:dwell=5", "tumble is missing move"),
        ("tumble:dwell=5,move=2,poses=5", "poses must be a whole number from 6 to 12"),
        ("tumble:dwell=5,move=2;static:pitch=10", "pitch reaches 100 deg"),
    ],
)
def test_bad_tumbles_are_refused(motion: str, message: str) -> None:
    with pytest.raises(UsageError, match=re.escape(message)):
        parse_motion(motion)
