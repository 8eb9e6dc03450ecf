"""Motion scripts: the true tilt of the simulated board over time (pure: numpy only, no I/O).

A script is a string of one or more terms separated by ";". Each term drives one angle (degrees,
seconds, deg/s); terms on the same angle add. Keys are case-insensitive, spaces are ignored.

    static:pitch=P,roll=R                          constant tilt (either key may be left out)
    steps:axis=A,amp=D,dwell=S[,rise=S][,start=S]  0 -> +D -> 0 -> -D -> 0 ..., each level held `dwell` s
    ramp:axis=A,rate=R,amp=D[,hold=S][,start=S]    from 0, ramps at R deg/s between +D and -D, holding
                                                   `hold` s at each end
    sine:axis=A,amp=D,freq=F[,start=S]             D * sin(2 pi F (t - start))
    tumble:dwell=S,move=S[,poses=N][,start=S]      a multi-position calibration by hand: holds each of the
                                                   first N (6..12, default 12) poses of TUMBLE_POSES for
                                                   `dwell` s, turning to the next in `move` s (smoothly, no
                                                   jerk at either end), then starts over; drives both angles

A is `pitch` or `roll`. Before `start` (default 0) a term contributes 0 (a tumble holds its first pose).
`rise` (default 0) is how long a step takes: 0 is an ideal step, which the simulator samples on its 1 kHz
internal grid, so the angle moves within one internal sample and the gyro sees a one-sample rate pulse
whose integral is the step. Pitch may reach 90 deg in total (past it the Z-Y-X angles wrap), roll 180.

Angles follow hilstation/filters/tilt.py: pitch is a right-hand rotation about +Y, roll about +X, applied
as R = R_y(pitch) R_x(roll) (Z-Y-X Euler angles with zero yaw), so an ideal accelerometer gives back
exactly these angles through roll = atan2(a_y, a_z), pitch = atan2(-a_x, sqrt(a_y^2 + a_z^2)).

Examples: "steps:axis=pitch,amp=10,dwell=5", "ramp:axis=roll,rate=5,amp=20,hold=4",
"static:pitch=3;sine:axis=roll,amp=2,freq=0.5", "tumble:dwell=12,move=4".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.errors import UsageError

F64Array = npt.NDArray[np.float64]

AXES = ("pitch", "roll")
KINDS = ("static", "steps", "ramp", "sine", "tumble")
# (pitch, roll) in degrees: the six faces up (+z, +y, -z, -y, -x, +x), then six tilted poses that put
# gravity between the axes, so a fit sees cross-axis terms as well as offsets and scales.
TUMBLE_POSES: tuple[tuple[float, float], ...] = (
    (0.0, 0.0),
    (0.0, 90.0),
    (0.0, 180.0),
    (0.0, -90.0),
    (90.0, 0.0),
    (-90.0, 0.0),
    (45.0, 45.0),
    (-45.0, 135.0),
    (30.0, -60.0),
    (-35.0, -150.0),
    (60.0, 120.0),
    (-20.0, -30.0),
)
PITCH_LIMIT_DEG = 90.0  # Z-Y-X pitch lives in [-90, 90]; past it the angles wrap
_EPS = 1e-9  # keeps k * dwell on the grid from landing one sample late through float rounding


@dataclass(frozen=True, slots=True)
class Static:
    """A constant angle."""

    axis: str
    angle_deg: float

    def angle_at(self, t_s: F64Array) -> F64Array:
        return np.full(t_s.shape, self.angle_deg)

    @property
    def max_abs_deg(self) -> float:
        return abs(self.angle_deg)


@dataclass(frozen=True, slots=True)
class Steps:
    """0 -> +amp -> 0 -> -amp -> 0 ..., each level held dwell_s; each change takes rise_s (0: ideal)."""

    axis: str
    amp_deg: float
    dwell_s: float
    rise_s: float = 0.0
    start_s: float = 0.0

    def angle_at(self, t_s: F64Array) -> F64Array:
        tau = t_s - self.start_s
        seg = np.floor(tau / self.dwell_s + _EPS)
        levels = np.array([0.0, self.amp_deg, 0.0, -self.amp_deg])
        cur = levels[np.mod(seg, 4).astype(np.int64)]
        prev = levels[np.mod(seg - 1, 4).astype(np.int64)]
        if self.rise_s > 0.0:
            frac = np.clip((tau - seg * self.dwell_s) / self.rise_s, 0.0, 1.0)
            cur = prev + (cur - prev) * frac
        return np.where(seg >= 1.0, cur, 0.0)

    @property
    def max_abs_deg(self) -> float:
        return self.amp_deg


@dataclass(frozen=True, slots=True)
class Ramp:
    """Starts at 0 going up; ramps at rate_dps between +-amp_deg, holding hold_s at each end."""

    axis: str
    rate_dps: float
    amp_deg: float
    hold_s: float = 0.0
    start_s: float = 0.0

    def angle_at(self, t_s: F64Array) -> F64Array:
        tau = t_s - self.start_s
        a = self.amp_deg
        t_ramp = 2.0 * a / self.rate_dps
        period = 2.0 * (t_ramp + self.hold_s)
        # s = 0 is the bottom of an up-ramp; tau = 0 is its middle (angle 0)
        s = np.mod(tau + t_ramp / 2.0, period)
        up = -a + self.rate_dps * s
        down = a - self.rate_dps * (s - t_ramp - self.hold_s)
        angle = np.where(
            s < t_ramp, up, np.where(s < t_ramp + self.hold_s, a, np.where(s < 2 * t_ramp + self.hold_s, down, -a))
        )
        return np.where(tau >= 0.0, angle, 0.0)

    @property
    def max_abs_deg(self) -> float:
        return self.amp_deg


@dataclass(frozen=True, slots=True)
class Sine:
    """amp_deg * sin(2 pi freq_hz (t - start_s)) after start_s."""

    axis: str
    amp_deg: float
    freq_hz: float
    start_s: float = 0.0

    def angle_at(self, t_s: F64Array) -> F64Array:
        tau = t_s - self.start_s
        return np.where(tau >= 0.0, self.amp_deg * np.sin(2.0 * np.pi * self.freq_hz * tau), 0.0)

    @property
    def max_abs_deg(self) -> float:
        return self.amp_deg


@dataclass(frozen=True, slots=True)
class TumbleAxis:
    """One angle of a tumble: hold each pose dwell_s, turn to the next in move_s (cosine ease), repeat."""

    axis: str
    poses_deg: tuple[float, ...]  # this axis's angle in each pose
    dwell_s: float
    move_s: float
    start_s: float = 0.0

    def angle_at(self, t_s: F64Array) -> F64Array:
        poses = np.asarray(self.poses_deg)
        step = self.dwell_s + self.move_s
        tau = np.maximum(t_s - self.start_s, 0.0)
        k = np.floor(tau / step + _EPS)
        into = tau - k * step
        here = poses[np.mod(k, poses.size).astype(np.int64)]
        there = poses[np.mod(k + 1, poses.size).astype(np.int64)]
        frac = np.clip((into - self.dwell_s) / self.move_s, 0.0, 1.0)
        ease = 0.5 - 0.5 * np.cos(np.pi * frac)  # zero rate at both ends of a turn
        return np.asarray(here + (there - here) * ease, dtype=np.float64)

    @property
    def max_abs_deg(self) -> float:
        return float(max(abs(a) for a in self.poses_deg))


Term = Static | Steps | Ramp | Sine | TumbleAxis


@dataclass(frozen=True, slots=True)
class MotionScript:
    """A parsed script; `terms` empty means stationary."""

    text: str
    terms: tuple[Term, ...]

    @property
    def stationary(self) -> bool:
        return not self.terms

    def attitude_deg(self, t_s: npt.ArrayLike) -> tuple[F64Array, F64Array]:
        """(pitch, roll) in degrees at times t_s (seconds since the start), each the shape of t_s."""
        t = np.asarray(t_s, dtype=np.float64)
        pitch = np.zeros(t.shape)
        roll = np.zeros(t.shape)
        for term in self.terms:
            if term.axis == "pitch":
                pitch += term.angle_at(t)
            else:
                roll += term.angle_at(t)
        return pitch, roll


_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # kind: (required keys, optional keys)
    "static": ((), ("pitch", "roll")),
    "steps": (("axis", "amp", "dwell"), ("rise", "start")),
    "ramp": (("axis", "rate", "amp"), ("hold", "start")),
    "sine": (("axis", "amp", "freq"), ("start",)),
    "tumble": (("dwell", "move"), ("poses", "start")),
}


def parse_motion(text: str | None) -> MotionScript:
    """Parse a motion script (grammar in the module docstring). None, "" and "none" are stationary.

    Raises UsageError with a one-line message naming the bad term and the valid choices.
    """
    if text is None or text.strip().lower() in ("", "none"):
        return MotionScript("", ())
    terms: list[Term] = []
    for raw in text.split(";"):
        part = raw.strip().replace(" ", "")
        if not part:
            continue
        terms.extend(_parse_term(text, part))
    if not terms:
        raise UsageError(f"motion script {text!r} has no terms (e.g. 'steps:axis=pitch,amp=10,dwell=5')")
    for axis, limit in (("pitch", PITCH_LIMIT_DEG), ("roll", 180.0)):
        total = sum(t.max_abs_deg for t in terms if t.axis == axis)
        if total > limit:
            raise UsageError(f"motion script {text!r}: {axis} reaches {total:g} deg; the limit is {limit:g} deg")
    return MotionScript(text, tuple(terms))


def _parse_term(text: str, part: str) -> list[Term]:
    kind, sep, body = part.partition(":")
    kind = kind.lower()
    if kind not in _KEYS:
        raise UsageError(f"motion script {text!r}: unknown kind {kind!r} (valid: {', '.join(KINDS)})")
    required, optional = _KEYS[kind]
    usage = f"{kind} needs {', '.join(required) or 'pitch and/or roll'}" + (
        f"; optional {', '.join(optional)}" if required else ""
    )
    values: dict[str, str] = {}
    for item in body.split(",") if sep and body else []:
        key, eq, value = item.partition("=")
        key = key.lower()
        if not eq or not value:
            raise UsageError(f"motion script {text!r}: {item!r} is not key=value ({usage})")
        if key not in required + optional:
            raise UsageError(f"motion script {text!r}: unknown key {key!r} for {kind} ({usage})")
        if key in values:
            raise UsageError(f"motion script {text!r}: {key!r} given twice in {kind}")
        values[key] = value
    missing = [k for k in required if k not in values]
    if missing or (kind == "static" and not values):
        raise UsageError(f"motion script {text!r}: {kind} is missing {', '.join(missing) or 'pitch/roll'} ({usage})")

    def num(key: str, default: float, *, positive: bool = False, non_negative: bool = False) -> float:
        if key not in values:
            return default
        try:
            v = float(values[key])
        except ValueError:
            raise UsageError(f"motion script {text!r}: {key}={values[key]!r} is not a number") from None
        if not math.isfinite(v) or (positive and v <= 0.0) or (non_negative and v < 0.0):
            need = "> 0" if positive else ">= 0" if non_negative else "finite"
            raise UsageError(f"motion script {text!r}: {key} must be {need}, got {values[key]}")
        return v

    if kind == "static":
        return [Static(axis, num(axis, 0.0)) for axis in AXES if axis in values]
    if kind == "tumble":
        return _tumble(text, values, num)
    axis = values["axis"].lower()
    if axis not in AXES:
        raise UsageError(f"motion script {text!r}: axis must be one of {', '.join(AXES)}, got {values['axis']!r}")
    start = num("start", 0.0, non_negative=True)
    if kind == "steps":
        dwell = num("dwell", 0.0, positive=True)
        rise = num("rise", 0.0, non_negative=True)
        if rise >= dwell:
            raise UsageError(f"motion script {text!r}: rise ({rise:g} s) must be shorter than dwell ({dwell:g} s)")
        return [Steps(axis, num("amp", 0.0, positive=True), dwell, rise, start)]
    if kind == "ramp":
        rate = num("rate", 0.0, positive=True)
        return [Ramp(axis, rate, num("amp", 0.0, positive=True), num("hold", 0.0, non_negative=True), start)]
    return [Sine(axis, num("amp", 0.0, positive=True), num("freq", 0.0, positive=True), start)]


def _tumble(text: str, values: dict[str, str], num: Callable[..., float]) -> list[Term]:
    count = num("poses", float(len(TUMBLE_POSES)), positive=True)
    if count != int(count) or not 6 <= count <= len(TUMBLE_POSES):
        raise UsageError(f"motion script {text!r}: poses must be a whole number from 6 to {len(TUMBLE_POSES)}")
    poses = TUMBLE_POSES[: int(count)]
    dwell, move = num("dwell", 0.0, positive=True), num("move", 0.0, positive=True)
    start = num("start", 0.0, non_negative=True)
    return [TumbleAxis(axis, tuple(p[i] for p in poses), dwell, move, start) for i, axis in enumerate(AXES)]
