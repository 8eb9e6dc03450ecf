"""Guided multi-position calibration: which face of the board points up, and when a pose counts (pure).

As QGroundControl's accelerometer page does it: the board is turned so each of its six faces points up in
turn and held still; a pose counts once the board has been still for `dwell_s` in an orientation not yet
done. Still: over the last second the standard deviation of every gyro axis below `still_dps` and of every
accelerometer axis below `still_g` (standard deviations, not peaks: a low-cost accelerometer's own noise,
0.02 g on the ADXL345, must not read as motion, while turning the board moves both far more); the face up is
the axis whose mean acceleration is nearest +-1 g, if it is within `face_tolerance_g` of it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FACES = ("+z", "-z", "+x", "-x", "+y", "-y")
FACE_NAMES = {
    "+z": "flat, top up",
    "-z": "upside down",
    "+x": "x axis up (standing on its -x edge)",
    "-x": "x axis down",
    "+y": "y axis up",
    "-y": "y axis down",
}
F64 = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PoseState:
    """What the guide shows: the faces done, the one the board shows now (None: not still on a face),
    how long it has been still there (s), and the next face to turn to (None: all done)."""

    done: tuple[str, ...]
    current: str | None
    still_s: float
    next_face: str | None
    moving: bool


@dataclass
class PoseGuide:
    dwell_s: float = 5.0
    still_dps: float = 1.0
    still_g: float = 0.05
    face_tolerance_g: float = 0.15
    done: list[str] = field(default_factory=list)
    _face: str | None = None
    _since_s: float | None = None

    def face_of(self, gyro_dps: F64, accel_g: F64) -> str | None:
        """The face up in this stretch of samples ((N, 3) deg/s and g), or None when moving or between faces."""
        if accel_g.shape[0] < 10:
            return None
        if gyro_dps.std(axis=0).max() > self.still_dps or accel_g.std(axis=0).max() > self.still_g:
            return None
        mean = accel_g.mean(axis=0)
        axis = int(np.argmax(np.abs(mean)))
        if abs(abs(mean[axis]) - 1.0) > self.face_tolerance_g:
            return None
        return ("+" if mean[axis] > 0 else "-") + "xyz"[axis]

    def update(self, now_s: float, gyro_dps: F64, accel_g: F64) -> PoseState:
        """Feed the last second of samples at device time now_s; returns the state to show."""
        face = self.face_of(gyro_dps, accel_g)
        if face != self._face:
            self._face, self._since_s = face, now_s
        still_s = 0.0 if face is None or self._since_s is None else now_s - self._since_s
        if face is not None and face not in self.done and still_s >= self.dwell_s:
            self.done.append(face)
        remaining = [f for f in FACES if f not in self.done]
        return PoseState(tuple(self.done), face, still_s, remaining[0] if remaining else None, face is None)

    @property
    def complete(self) -> bool:
        return all(f in self.done for f in FACES)
