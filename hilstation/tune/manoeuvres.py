"""The known manoeuvres the tracking error is measured on (pure): tilt steps and ramps, the named set of the
tracking objective (steps, ramps, sines), and the counts an ideal board following them gives. Angles in
degrees, times in seconds, counts as floats."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]


def manoeuvre(n: int, ts_s: float) -> tuple[F64, F64]:
    """True pitch and roll (deg) for n samples: 10 deg tilt steps with 0.2 s rises, then 5 deg/s ramps."""
    t = np.asarray(np.arange(n) * ts_s, dtype=np.float64)
    half = t[-1] / 2 if n else 0.0

    def steps(tt: F64) -> F64:
        return _steps(tt, dwell_s=4.0)

    def ramps(tt: F64) -> F64:
        return _ramps(np.asarray(np.mod(tt, RAMP_PERIOD_S), dtype=np.float64))

    shifted = np.asarray(t - half, dtype=np.float64)
    pitch = np.where(t < half, steps(t), ramps(shifted))
    roll = np.where(t < half, ramps(t), steps(shifted))
    return pitch, roll


@dataclass(frozen=True, slots=True)
class Segment:
    """One manoeuvre inside the set: which angle moves ("pitch" or "roll") over samples [start, stop)."""

    name: str
    axis: str
    start: int
    stop: int


@dataclass(frozen=True)
class ManoeuvreSet:
    """The tracking objective's motions, pitch then roll, at rest between them; truth in deg per sample."""

    pitch_deg: F64
    roll_deg: F64
    segments: tuple[Segment, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(seg.name for seg in self.segments))


def _steps(t: F64, dwell_s: float = 3.0) -> F64:
    """10 deg tilt steps with 0.2 s raised-cosine rises, dwell_s apart: 0, +10, 0, -10."""
    levels = np.array([0.0, 10.0, 0.0, -10.0])
    k = np.floor(t / dwell_s).astype(int)
    frac = np.clip((t - dwell_s * k) / 0.2, 0, 1)
    rise = 0.5 - 0.5 * np.cos(np.pi * frac)
    prev, cur = levels[(k - 1) % 4], levels[k % 4]
    return np.asarray(np.where(k == 0, 0.0, prev + (cur - prev) * rise), dtype=np.float64)


RAMP_PERIOD_S = 10.0  # up and down at 5 deg/s between +-10 deg, 1 s holds at each end


def _ramps(t: F64) -> F64:
    """5 deg/s ramps between +-10 deg with 1 s holds (one RAMP_PERIOD_S period, t in [0, RAMP_PERIOD_S])."""
    return np.asarray(np.interp(t, [0, 2, 3, 7, 8, 10], [0, 10, 10, -10, -10, 0]), dtype=np.float64)


def _sine(f_hz: float, amplitude_deg: float) -> Callable[[F64], F64]:
    def shape(t: F64) -> F64:
        return np.asarray(amplitude_deg * np.sin(2 * np.pi * f_hz * t), dtype=np.float64)

    return shape


# (name, duration s, shape): steps and ramps, and sines below, at and above the crossover (0.24 Hz at b 0.985).
# The sines' amplitudes keep the rate under 60 deg/s; each lasts whole periods, so each ends where it began.
MANOEUVRES: tuple[tuple[str, float, Callable[[F64], F64]], ...] = (
    ("steps", 12.0, _steps),
    ("ramps", 10.0, _ramps),
    ("sine 0.05 Hz", 20.0, _sine(0.05, 10.0)),
    ("sine 0.25 Hz", 8.0, _sine(0.25, 10.0)),
    ("sine 1 Hz", 4.0, _sine(1.0, 5.0)),
    ("sine 3 Hz", 2.0, _sine(3.0, 2.0)),
)
REST_S = 1.5  # still between two manoeuvres, and before the first


def manoeuvre_set(ts_s: float) -> ManoeuvreSet:
    """Every manoeuvre on pitch (roll still), then every one on roll (pitch still), REST_S apart."""
    rest = round(REST_S / ts_s)
    pitch: list[F64] = []
    roll: list[F64] = []
    segments: list[Segment] = []
    at = 0
    for axis in ("pitch", "roll"):
        for name, duration_s, shape in MANOEUVRES:
            n = round(duration_s / ts_s)
            moving = shape(np.asarray(np.arange(n) * ts_s, dtype=np.float64))
            still = np.zeros(rest + n)
            motion = np.concatenate([np.zeros(rest), moving])
            pitch.append(motion if axis == "pitch" else still)
            roll.append(motion if axis == "roll" else still)
            segments.append(Segment(name, axis, at + rest, at + rest + n))
            at += rest + n
    return ManoeuvreSet(np.concatenate(pitch), np.concatenate(roll), tuple(segments))


def ideal_counts(
    pitch_deg: F64, roll_deg: F64, ts_s: float, gyro_lsb_per_dps: float, accel_lsb_per_g: float
) -> tuple[F64, F64]:
    """Gyro and accelerometer counts (float) of an ideal board following these angles (no noise, no bias)."""
    th, ph = np.radians(pitch_deg), np.radians(roll_deg)
    accel = np.column_stack([-np.sin(th), np.cos(th) * np.sin(ph), np.cos(th) * np.cos(ph)]) * accel_lsb_per_g
    rate = np.zeros((pitch_deg.size, 3))
    rate[1:, 1] = np.diff(pitch_deg) / ts_s  # the mean rate over each interval: integrates to the angle exactly
    rate[1:, 0] = np.diff(roll_deg) / ts_s
    return rate * gyro_lsb_per_dps, accel
