"""Pitch and roll from the accelerometer alone (the body is assumed not to accelerate)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

F32Array = npt.NDArray[np.float32]

RAD_TO_DEG = np.float32(180.0 / np.pi)


def accel_pitch_roll_deg(accel_g: npt.ArrayLike) -> tuple[F32Array, F32Array]:
    """Pitch and roll in degrees from specific force in g, shape (B, 3) -> two arrays of shape (B,).

    roll = atan2(a_y, a_z); pitch = atan2(-a_x, sqrt(a_y^2 + a_z^2)). Level with Z up gives (0, 0);
    a positive rotation about +Y (right hand) gives a positive pitch, about +X a positive roll, so the
    gyro's Y rate is pitch rate and its X rate roll rate for small angles. Computed in float32.
    """
    return accel_angle_deg(accel_g, "pitch"), accel_angle_deg(accel_g, "roll")


def accel_angle_deg(accel_g: npt.ArrayLike, angle: str) -> F32Array:
    """One of the two ("pitch" or "roll"), as accel_pitch_roll_deg gives it, without computing the other."""
    a = np.asarray(accel_g, dtype=np.float32)
    ax, ay, az = a[:, 0], a[:, 1], a[:, 2]
    if angle == "roll":
        out = np.arctan2(ay, az) * RAD_TO_DEG
    elif angle == "pitch":
        out = np.arctan2(-ax, np.sqrt(ay * ay + az * az)) * RAD_TO_DEG
    else:
        raise ValueError(f"angle must be pitch or roll, got {angle!r}")
    return out.astype(np.float32)
