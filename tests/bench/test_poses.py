"""The guided tumble's pose detection on known-truth data: a board's own noise is not motion, turning is."""

from __future__ import annotations

import numpy as np
import pytest

from hilstation.bench.poses import FACES, PoseGuide

RATE_HZ = 100


def still(face: str, seconds: float, rng: np.random.Generator, accel_sigma_g: float = 0.021) -> tuple:
    """A still board with `face` up: the ADXL345's and ITG-3200's own noise (sigma 0.021 g, 0.05 deg/s)."""
    n = int(seconds * RATE_HZ)
    axis = "xyz".index(face[1])
    accel = rng.normal(0.0, accel_sigma_g, (n, 3))
    accel[:, axis] += 1.0 if face[0] == "+" else -1.0
    gyro = rng.normal(0.0, 0.05, (n, 3)) + np.array([0.4, -0.3, 0.2])  # an uncalibrated bias is not motion
    return gyro, accel


def turning(seconds: float, rng: np.random.Generator) -> tuple:
    """A board turned 90 degrees about y in `seconds`: gravity moves from z to x."""
    n = int(seconds * RATE_HZ)
    angle = np.radians(np.linspace(0, 90, n))
    accel = np.column_stack([np.sin(angle), np.zeros(n), np.cos(angle)]) + rng.normal(0, 0.021, (n, 3))
    rate = np.gradient(np.degrees(angle)) * RATE_HZ
    gyro = np.column_stack([np.zeros(n), rate * np.sin(np.pi * np.arange(n) / n), np.zeros(n)])
    return gyro, accel


def feed(guide: PoseGuide, gyro: np.ndarray, accel: np.ndarray, start_s: float) -> float:
    """Every tenth of a second, the last second, as the TUI does; returns the time after the stretch."""
    n = gyro.shape[0]
    for end in range(10, n + 1, 10):
        lo = max(0, end - RATE_HZ)
        guide.update(start_s + end / RATE_HZ, gyro[lo:end], accel[lo:end])
    return start_s + n / RATE_HZ


@pytest.mark.parametrize("seed", range(5))
def test_each_face_held_still_counts_once_and_noise_never_resets_it(seed: int) -> None:
    rng = np.random.default_rng(seed)
    guide = PoseGuide(dwell_s=5.0)
    t = 0.0
    for face in FACES:
        gyro, accel = still(face, 6.0, rng)
        t = feed(guide, gyro, accel, t)
        assert guide.done[-1] == face
        gyro, accel = turning(2.0, rng)
        t = feed(guide, gyro, accel, t)
    assert guide.complete and guide.done == list(FACES)


def test_a_turning_board_is_moving_and_a_short_hold_does_not_count() -> None:
    rng = np.random.default_rng(7)
    guide = PoseGuide(dwell_s=5.0)
    gyro, accel = turning(2.0, rng)
    assert guide.face_of(gyro[-100:], accel[-100:]) is None
    gyro, accel = still("+z", 4.0, rng)
    feed(guide, gyro, accel, 0.0)
    assert guide.done == []  # 4 s is short of the 5 s dwell
    state = guide.update(4.0, gyro[-100:], accel[-100:])
    assert state.current == "+z" and state.next_face == "+z" and 2.5 < state.still_s <= 4.0


def test_a_board_between_faces_shows_no_face() -> None:
    rng = np.random.default_rng(3)
    gyro = rng.normal(0, 0.05, (100, 3))
    accel = np.tile([0.7, 0.0, 0.7], (100, 1)) + rng.normal(0, 0.02, (100, 3))  # 45 degrees between +x and +z
    assert PoseGuide().face_of(gyro, accel) is None
