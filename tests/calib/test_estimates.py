"""Bias, offsets, poses and refusals on constructed records."""

from __future__ import annotations

import numpy as np
import pytest

from hilstation.calib.accel import CalibrationRefused, multi_position, single_position
from hilstation.calib.calibrate import Inputs, stationary, tumble
from hilstation.calib.gyro import gyro_axes
from hilstation.calib.stationary import Interval

TS = 0.01


def stationary_inputs(
    n: int,
    *,
    bias=(0.5, -0.2, 0.01),
    rrw: float = 0.0,
    seed: int = 1,  # type: ignore[no-untyped-def]
    offset=(0.02, -0.01, 0.03),
) -> Inputs:
    rng = np.random.default_rng(seed)
    gyro = np.asarray(bias) + rng.normal(0, 0.05, (n, 3)) + np.cumsum(rng.normal(0, rrw * np.sqrt(TS), (n, 3)), 0)
    accel = np.add(np.asarray(offset), [0, 0, 1.0]) + rng.normal(0, 0.01, (n, 3))
    return Inputs.in_units(gyro, accel, None, TS, gyro_lsb_per_dps=14.375, accel_lsb_per_g=256.0)


def test_bias_within_its_stated_interval_and_honest_with_drift() -> None:
    hits_ours = hits_naive = 0
    for seed in range(20):
        rng_bias = (0.5, -0.2, 0.01)
        axes = gyro_axes(stationary_inputs(60_000, rrw=2e-4, seed=seed).gyro_dps, TS, 14.375)
        for g, truth in zip(axes, rng_bias, strict=True):
            hits_ours += abs(g.bias_dps - truth) <= g.bias_ci95_dps
            hits_naive += abs(g.bias_dps - truth) <= g.bias_ci95_naive_dps
    assert hits_ours >= 0.85 * 60  # the Allan-based interval covers the truth
    assert hits_naive < hits_ours  # sigma/sqrt(N) is too narrow for a drifting sensor


def test_white_noise_sigma_and_bias_lsb() -> None:
    st = stationary(stationary_inputs(360_000))
    g = st.gyro[0]
    assert abs(g.sigma_dps / 0.05 - 1) < 0.01
    assert g.bias_lsb == pytest.approx(g.bias_dps * 14.375)
    assert abs(g.drift_deg - 0.5 * 3600) < 5 and abs(g.drift_after_bias_deg) < 1e-6
    arw = g.arw_deg_per_sqrt_h
    assert arw is not None and abs(arw / (0.05 * np.sqrt(TS) * 60) - 1) < 0.05


def test_single_position_offsets() -> None:
    st = stationary(stationary_inputs(10_000))
    np.testing.assert_allclose(st.accel_offsets.offset_g, (0.02, -0.01, 0.03), atol=5e-4)
    assert "level" in st.accel_offsets.note
    upside = single_position(np.tile([0.01, 0.0, -0.98], (100, 1)), "-z")
    np.testing.assert_allclose(upside.offset_g, (0.01, 0.0, 0.02), atol=1e-12)


def tumble_record(poses: list[tuple[float, float, float]], *, seed: int = 2) -> Inputs:
    rng = np.random.default_rng(seed)
    offset_counts = np.array([12.0, -7.0, 20.0])
    scale = np.array([1.02, 0.98, 1.01]) * 256  # counts per g
    misalign = np.array([[1, 0.004, -0.003], [0, 1, 0.002], [0, 0, 1]])
    gyro, accel = [], []
    for pose in poses:
        g_true = np.asarray(pose) / np.linalg.norm(pose)
        raw = np.linalg.solve(misalign, g_true) * scale + offset_counts  # so that T K (raw - b) = g_true
        accel.append(raw + rng.normal(0, 0.5, (500, 3)))
        gyro.append(rng.normal(0, 0.05, (500, 3)))
        move = np.linspace(0, 1, 200)[:, None]
        accel.append(raw + 80 * np.sin(20 * move) + rng.normal(0, 3, (200, 3)))
        gyro.append(50 * np.cos(20 * move) + rng.normal(0, 0.05, (200, 3)))
    a = np.concatenate(accel)
    return Inputs.in_units(np.concatenate(gyro), a / 256, None, TS, gyro_lsb_per_dps=14.375, accel_lsb_per_g=256.0)


SIX = [(0, 0, 1), (0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)]


def test_multi_position_recovers_offsets_scales_misalignment() -> None:
    poses = [*SIX, (1, 1, 1), (-1, 1, -1), (1, -1, 1), (0.5, 1, -1), (-1, -0.5, 1), (1, 0, -1)]
    mp = tumble(tumble_record(poses))
    assert mp.poses == len(poses)
    np.testing.assert_allclose(mp.offset_g, np.array([12.0, -7.0, 20.0]) / 256, atol=2e-4)
    np.testing.assert_allclose(mp.scale_error, (0.02, -0.02, 0.01), atol=2e-3)
    assert mp.residual_rms_mg < 0.5 < mp.residual_before_rms_mg


EDGES = [(a, b, 0) for a in (1, -1) for b in (1, -1)] + [(a, 0, b) for a in (1, -1) for b in (1, -1)]
EDGES += [(0, a, b) for a in (1, -1) for b in (1, -1)]
CORNERS = [(1, 1, 1), (-1, -1, 1), (1, -1, -1), (-1, 1, -1), (1, 1, -1), (-1, -1, -1)]
TRUE_ANGLES_DEG = np.degrees([-0.004, -0.003, -0.002])  # tumble_record's T, in the fit's convention


def test_seven_axis_aligned_poses_withhold_the_misalignment_and_say_which_poses_would_tell() -> None:
    mp = tumble(tumble_record([*SIX, (0, 0, 1)]))
    assert mp.misalignment_deg is None and mp.misalignment_se_deg is None
    assert len(mp.notes) == 1 and "second order" in mp.notes[0] and "24 poses" in mp.notes[0]
    # offsets and scales are still determined, with standard errors that cover the truth
    off_err = np.abs(np.array(mp.offset_g) - np.array([12.0, -7.0, 20.0]) / 256)
    assert np.all(off_err <= 4 * np.array(mp.offset_se_g) + 1e-4)
    assert np.all(np.isfinite(mp.offset_se_g)) and np.all(np.isfinite(mp.scale_se))


def test_twenty_four_poses_recover_offsets_scales_and_misalignment() -> None:
    poses = [*SIX, *EDGES, *CORNERS]
    assert len(poses) == 24
    mp = tumble(tumble_record(poses))
    assert mp.poses == 24 and not mp.notes
    assert mp.misalignment_deg is not None and mp.misalignment_se_deg is not None
    np.testing.assert_allclose(mp.offset_g, np.array([12.0, -7.0, 20.0]) / 256, atol=3e-4)
    np.testing.assert_allclose(mp.scale_error, (0.02, -0.02, 0.01), atol=1e-3)
    np.testing.assert_allclose(mp.misalignment_deg, TRUE_ANGLES_DEG, atol=0.02)
    err = np.abs(np.array(mp.misalignment_deg) - TRUE_ANGLES_DEG)
    assert np.all(err <= 4 * np.array(mp.misalignment_se_deg))  # the standard errors are honest
    assert mp.condition < 1e3


def test_multi_position_refuses_poor_coverage() -> None:
    with pytest.raises(CalibrationRefused, match=r"found 5 static poses, need at least 6"):
        tumble(tumble_record(SIX[:5]))
    no_minus_y = [p for p in SIX if p != (0, -1, 0)] + [(1, 1, 0), (0, 1, 1)]
    with pytest.raises(CalibrationRefused, match=r"no pose with -y up .* of y cannot be told apart"):
        tumble(tumble_record(no_minus_y))
    with pytest.raises(CalibrationRefused):
        multi_position(np.zeros((10, 3)), [], 256.0)


def _roll(inp: Inputs, start: int, n: int, end_pose_deg: float) -> Inputs:
    """The board rolled about x for n samples from start: 360 + end_pose_deg degrees, then still again."""
    gyro, accel = inp.gyro_dps.copy(), inp.accel_g.copy()
    angle = np.linspace(0.0, np.radians(360.0 + end_pose_deg), n)
    gyro[start : start + n, 0] += np.gradient(np.degrees(angle), TS)
    after = np.radians(end_pose_deg)
    rot = np.array([[1, 0, 0], [0, np.cos(after), -np.sin(after)], [0, np.sin(after), np.cos(after)]])
    g_moving = np.column_stack([np.zeros(n), -np.sin(angle), np.cos(angle)])
    accel[start : start + n] = g_moving + inp.accel_g[start : start + n] - [0, 0, 1.0]
    accel[start + n :] = (accel[start + n :] - [0, 0, 1.0]) + rot @ [0, 0, 1.0]
    return Inputs.in_units(gyro, accel, None, TS, gyro_lsb_per_dps=14.375, accel_lsb_per_g=256.0)


def test_a_roll_in_a_still_run_costs_only_the_roll_and_its_settling() -> None:
    inp = stationary_inputs(180_000)  # 30 min
    st = stationary(_roll(inp, 90_000, 3_000, 0.0))  # 30 s roll in the middle, back to the same pose
    assert len(st.used) == 2 and st.used[0].start == 0 and st.used[-1].stop == 180_000
    assert st.used[0].stop <= 90_000 and st.used[1].start >= 93_000
    left_out = sum(e.interval.length for e in st.excluded) * TS
    assert 30 <= left_out <= 30 + 2 * (2 + 1)  # the roll, 2 s of settling each side, a window's rounding
    assert {e.reason.split(" ")[0] for e in st.excluded} == {"moving", "settling:"}
    assert st.duration_s > 1760  # the still data on both sides (was: 900 s, one side)
    g = st.gyro[0]
    assert abs(g.bias_dps - 0.5) <= g.bias_ci95_dps and abs(g.sigma_dps / 0.05 - 1) < 0.01
    # the pooled Allan curve holds no cluster across the cut: white noise stays on its -1/2 line
    short = g.curve.tau_s <= 10
    assert np.allclose(g.curve.adev[short] * np.sqrt(g.curve.tau_s[short]), 0.05 * np.sqrt(TS), rtol=0.1)


def test_a_roll_into_another_pose_keeps_only_the_main_pose() -> None:
    inp = stationary_inputs(180_000)
    st = stationary(_roll(inp, 120_000, 3_000, 90.0))  # rolled onto its side for the last 10 min
    assert len(st.used) == 1 and st.used[0] == Interval(0, st.used[0].stop) and st.used[0].stop <= 120_000
    assert any("another pose" in e.reason for e in st.excluded)
    np.testing.assert_allclose(st.accel_offsets.offset_g, (0.02, -0.01, 0.03), atol=1e-3)


def test_motion_is_excluded_or_refused() -> None:
    inp = stationary_inputs(120_000)
    gyro = inp.gyro_dps.copy()
    gyro[100_000:103_000] += 30.0 * np.sin(np.linspace(0, 40, 3000))[:, None]  # 30 s of waving near the end
    st = stationary(Inputs.in_units(gyro, inp.accel_g, None, TS, gyro_lsb_per_dps=14.375, accel_lsb_per_g=256.0))
    assert st.excluded and st.used[0].stop <= 100_000 and st.used[-1].start >= 103_000
    assert abs(st.gyro[0].bias_dps - 0.5) < 0.01
    gyro[:] += 30.0 * np.sin(np.linspace(0, 4000, 120_000))[:, None]
    with pytest.raises(CalibrationRefused, match=r"moved throughout|only \d+ s of"):
        stationary(Inputs.in_units(gyro, inp.accel_g, None, TS, gyro_lsb_per_dps=14.375, accel_lsb_per_g=256.0))


def test_too_short_is_refused() -> None:
    with pytest.raises(CalibrationRefused, match=r"the record is 10\.0 s long"):
        stationary(stationary_inputs(1000))
