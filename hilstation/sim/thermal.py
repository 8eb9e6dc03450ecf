"""The simulated board's thermal truth (pure numpy): chamber programs, the MEMS lag, the hysteresis, bias(T).

    die temperature       T(t) = program(t) + wander(t)              (the warm-up of [temperature] without a program)
    structure temperature T_s: a first-order lag of T, time constant lag_s (the MEMS structure lags the die sensor)
    branch                s = clip(s + dT_s / hysteresis_width_c, -1, 1) per 100 Hz step, from s = -1
    bias                  b(T_s, s) = c0 + c1 d + c2 d^2 + c3 d^3 + h s,   d = T_s - reference_c, per axis

c0 and c1 are the profile's gyro.bias_dps / gyro.tempco_dps_per_c (accel.offset_g /
accel.offset_tempco_g_per_c); c2, c3, h, the lag and the width come from the profile's optional [thermal]
table. Without the table the bias is linear in the die temperature itself (no lag, no hysteresis): the
simulator's behaviour before the table existed, to the bit. The ADXL345 has no temperature sensor: the
ITG-3200's die temperature stands for the board's, and the accelerometer's offset follows the same lagged
temperature and branch as the gyro's bias (the two chips share a small board).

Everything here is the truth a test or a user compares an estimate with; hilstation/sim/sensors.py uses these
same functions to make the counts (one implementation). docs/sim-sensor-models.md, "Thermal scenario".
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np
import numpy.typing as npt

from hilstation.durations import parse_duration_s
from hilstation.errors import UsageError
from hilstation.sim.profile import SensorProfile

F64Array = npt.NDArray[np.float64]

MIN_C, MAX_C = -40.0, 85.0  # the ITG-3200's and the ADXL345's operating range: a chamber program stays inside
SLOW_DT_S = 0.01  # the simulator's slow grid (sensors.SLOW_RATE_HZ = 100): where temperature and bias live
WARMUP_TAU_S = 480.0  # the `warmup` preset's time constant: 5 -> 44.1 degC in 30 minutes


class ProgramKind(Enum):
    """How a thermal program gives the die temperature over time."""

    PIECEWISE = "piecewise"  # straight lines between (time, temperature) points, the last value held
    EXPONENTIAL = "exponential"  # start + (final - start) (1 - exp(-t / tau)): a still box warming up


@dataclass(frozen=True, slots=True)
class ThermalProgram:
    """A die-temperature trajectory over the board's time (seconds since the sensors started), in degC.

    PIECEWISE: points (times_s[i], temps_c[i]), times from 0 and increasing, linear between them, temps_c[0]
    before 0 and temps_c[-1] after the last. EXPONENTIAL: temps_c = (start, final), time constant tau_s.
    """

    text: str  # the preset name or the program as given
    kind: ProgramKind
    times_s: tuple[float, ...]
    temps_c: tuple[float, ...]
    tau_s: float = 0.0

    @property
    def duration_s(self) -> float:
        """How long the program runs, s: the last point's time; an exponential's five time constants (99.3 %)."""
        return 5.0 * self.tau_s if self.kind is ProgramKind.EXPONENTIAL else self.times_s[-1]

    def temperature_c(self, t_s: npt.ArrayLike) -> F64Array:
        """The program's die temperature (degC) at times t_s (s, any shape): an array of t_s's shape."""
        t = np.asarray(t_s, dtype=np.float64)
        if self.kind is ProgramKind.EXPONENTIAL:
            start, final = self.temps_c
            return np.asarray(start + (final - start) * -np.expm1(-np.maximum(t, 0.0) / self.tau_s))
        return np.asarray(np.interp(t, self.times_s, self.temps_c))


def _piecewise(text: str) -> ThermalProgram:
    times: list[float] = []
    temps: list[float] = []
    for term in text.split(","):
        temp_text, at, time_text = term.partition("@")
        if not at or not temp_text.strip() or not time_text.strip():
            raise UsageError(f"thermal program {text!r}: {term.strip()!r} is not TEMP_C@TIME (e.g. 45@30m)")
        try:
            temp_c = float(temp_text)
        except ValueError:
            raise UsageError(f"thermal program {text!r}: {temp_text.strip()!r} is not a temperature in degC") from None
        if not MIN_C <= temp_c <= MAX_C:  # also refuses nan
            raise UsageError(f"thermal program {text!r}: {temp_c:g} degC is outside {MIN_C:g}..{MAX_C:g} degC")
        time_s = _time_s(text, time_text)
        if times and not time_s > times[-1]:
            raise UsageError(f"thermal program {text!r}: times must increase ({term.strip()!r} does not)")
        if not times and time_s != 0.0:
            raise UsageError(f"thermal program {text!r}: the first point must be at time 0, got {term.strip()!r}")
        times.append(time_s)
        temps.append(temp_c)
    return ThermalProgram(text, ProgramKind.PIECEWISE, tuple(times), tuple(temps))


_ZERO = re.compile(r"0+(\.0*)?\s*(ms|min|s|m|h|d)?")


def _time_s(program: str, text: str) -> float:
    """A point's time: 0, or a duration as `hilstation capture --duration` takes it (90s, 30m, 2h, 1h30m, 1800)."""
    t = text.strip().lower()
    if _ZERO.fullmatch(t):
        return 0.0
    try:
        seconds = parse_duration_s(t)
    except UsageError:
        raise UsageError(f"thermal program {program!r}: {text.strip()!r} is not a time (0, 1800s, 30m, 2h)") from None
    if not math.isfinite(seconds):
        raise UsageError(f"thermal program {program!r}: {text.strip()!r} is not a finite time")
    return seconds


def _preset(name: str, program: str) -> ThermalProgram:
    return replace(_piecewise(program), text=name)


PRESETS: dict[str, ThermalProgram] = {
    # a cold soak at 5 degC, then a still box warming towards 45 degC: 5 + 40 (1 - exp(-t / 480 s))
    "warmup": ThermalProgram("warmup", ProgramKind.EXPONENTIAL, (0.0,), (5.0, 45.0), WARMUP_TAU_S),
    # a chamber's ramp up, a 5-minute hold, the ramp down: heating and cooling branches over the same range
    "heat-cool": _preset("heat-cool", "5@0,45@25m,45@30m,5@55m"),
    "cool": _preset("cool", "45@0,5@30m"),
    "ramp": _preset("ramp", "5@0,45@30m"),
}


def parse_program(text: str) -> ThermalProgram:
    """A thermal program: a preset name (PRESETS: warmup, heat-cool, cool, ramp) or a piecewise-linear chamber
    program `T0@t0,T1@t1,...` (degC @ times: 0, 1800s, 30m, 2h; from 0, increasing; the last value held).

    Raises UsageError (one line) for an unknown name, an unparsable term, a temperature outside -40..85 degC,
    a first time other than 0, or times that do not increase.
    """
    t = text.strip()
    if t.lower() in PRESETS:
        return PRESETS[t.lower()]
    if "@" not in t:
        raise UsageError(
            f"unknown thermal program {text!r}: a preset ({', '.join(PRESETS)}) or TEMP_C@TIME,... (e.g. 5@0,45@30m)"
        )
    return _piecewise(t)


# -- the MEMS structure: lag and hysteresis ----------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class StructureState:
    """Where the lag filter and the hysteresis branch stand after a sample: what a next chunk starts from."""

    structure_c: float  # the lagged (MEMS structure) temperature, degC
    branch: float  # s in [-1, 1]: -1 on the cooling branch, +1 on the heating one


@dataclass(frozen=True, slots=True)
class StructureResponse:
    """The MEMS structure over a stretch of the slow grid: arrays of the die temperature's shape (N,)."""

    structure_c: F64Array  # the lagged temperature, degC
    branch: F64Array  # the hysteresis state s, dimensionless in [-1, 1]
    state: StructureState  # after the last sample


def structure_response(
    profile: SensorProfile, temp_c: F64Array, *, dt_s: float = SLOW_DT_S, state: StructureState | None = None
) -> StructureResponse:
    """The structure temperature and the hysteresis branch for a die-temperature trajectory (degC, (N,)) on a
    grid of dt_s seconds, going on from `state` (None: from rest at temp_c[0] on the cooling branch, s = -1).

    T_s[k] = T_s[k-1] + a (T[k] - T_s[k-1]), a = 1 - exp(-dt_s / lag_s) (T_s = T when lag_s = 0);
    s[k] = clip(s[k-1] + (T_s[k] - T_s[k-1]) / hysteresis_width_c, -1, 1). Sample by sample in this order, so
    splitting a trajectory into pieces (each piece from the state the one before left) gives the same bits.
    Without a [thermal] table: T_s = T and s = 0 (no lag, no hysteresis).
    """
    temps = np.asarray(temp_c, dtype=np.float64)
    model = profile.thermal
    if model is None or temps.size == 0:
        last = float(temps[-1]) if temps.size else state.structure_c if state else math.nan
        branch = 0.0 if model is None else state.branch if state else -1.0
        return StructureResponse(temps, np.full(temps.shape, branch), StructureState(last, branch))
    values = temps.tolist()
    lagged = state.structure_c if state is not None else values[0]
    s = state.branch if state is not None else -1.0
    width = model.hysteresis_width_c
    # The lag is exact for a die temperature held over each step (zero-order hold). Without it T_s is T itself:
    # lagged + 1.0 * (temp - lagged) can differ from temp in the last bit.
    alpha = -math.expm1(-dt_s / model.lag_s) if model.lag_s > 0.0 else None
    out_t = [0.0] * len(values)
    out_s = [0.0] * len(values)
    # A Python loop over floats: the play operator is a clipped running sum that numpy cannot vectorise; a pass
    # costs about 0.3 us a sample (0.1 s an hour at 100 Hz).
    for k, temp in enumerate(values):
        new = temp if alpha is None else lagged + alpha * (temp - lagged)
        s += (new - lagged) / width
        s = 1.0 if s > 1.0 else -1.0 if s < -1.0 else s
        lagged = new
        out_t[k] = new
        out_s[k] = s
    return StructureResponse(np.array(out_t), np.array(out_s), StructureState(lagged, s))


class StructureTracker:
    """structure_response() over consecutive chunks of one trajectory: it keeps the state between calls."""

    def __init__(self, profile: SensorProfile, *, dt_s: float = SLOW_DT_S) -> None:
        self._profile = profile
        self._dt_s = dt_s
        self._state: StructureState | None = None

    def step(self, temp_c: F64Array) -> StructureResponse:
        """The next chunk's response (see structure_response); shapes (N,)."""
        out = structure_response(self._profile, temp_c, dt_s=self._dt_s, state=self._state)
        self._state = out.state
        return out


# -- bias(T, s) ------------------------------------------------------------------------------------------


class Sensor(Enum):
    """Whose thermal curve: the gyro's zero-rate bias (deg/s) or the accelerometer's 0 g offset (g)."""

    GYRO = "gyro"
    ACCEL = "accel"


def _terms(profile: SensorProfile, sensor: Sensor) -> tuple[F64Array, F64Array, F64Array, F64Array, F64Array]:
    """(c0, c1, c2, c3, h), each (3,): the sensor's polynomial about reference_c and its hysteresis."""
    th = profile.thermal
    if sensor is Sensor.GYRO:
        c0, c1 = profile.gyro.bias_dps, profile.gyro.tempco_dps_per_c
        rest = (th.gyro_c2_dps_per_c2, th.gyro_c3_dps_per_c3, th.gyro_hysteresis_dps) if th else None
    else:
        c0, c1 = profile.accel.offset_g, profile.accel.offset_tempco_g_per_c
        rest = (th.accel_c2_g_per_c2, th.accel_c3_g_per_c3, th.accel_hysteresis_g) if th else None
    zero = (0.0, 0.0, 0.0)
    c2, c3, h = rest if rest is not None else (zero, zero, zero)
    return np.asarray(c0), np.asarray(c1), np.asarray(c2), np.asarray(c3), np.asarray(h)


def midline_coefficients(profile: SensorProfile, sensor: Sensor) -> F64Array:
    """The midline curve (s = 0), shape (4, 3): row k is c_k per axis (x, y, z), the coefficient of
    (T - reference_c)^k in deg/s / degC^k (gyro) or g / degC^k (accel). bias = sum_k c_k d^k + h s."""
    c0, c1, c2, c3, _ = _terms(profile, sensor)
    return np.stack([c0, c1, c2, c3])


def hysteresis(profile: SensorProfile, sensor: Sensor) -> F64Array:
    """h per axis, (3,): half the gap between the heating (s = +1) and cooling (s = -1) branches (deg/s or g)."""
    return _terms(profile, sensor)[4]


def midline(profile: SensorProfile, sensor: Sensor, temp_c: npt.ArrayLike) -> F64Array:
    """The midline curve at structure temperatures temp_c (degC, (N,)): (N, 3) in deg/s (gyro) or g (accel)."""
    coeffs = midline_coefficients(profile, sensor)
    d = (np.asarray(temp_c, dtype=np.float64) - profile.temperature.reference_c)[:, None]
    return np.asarray(coeffs[0] + d * (coeffs[1] + d * (coeffs[2] + d * coeffs[3])))


def _add_nonlinear(out: F64Array, profile: SensorProfile, sensor: Sensor, d: F64Array, branch: F64Array) -> None:
    if profile.thermal is not None:
        _, _, c2, c3, h = _terms(profile, sensor)
        d2 = d * d
        out += d2 * c2 + d2 * d * c3 + branch[:, None] * h


def add_thermal_terms(
    out: F64Array, profile: SensorProfile, sensor: Sensor, structure_c: F64Array, branch: F64Array
) -> None:
    """out (N, 3) += c1 d + c2 d^2 + c3 d^3 + h s, d = structure_c - reference_c (structure_c, branch: (N,)).

    In place, so that the simulator adds it to a gyro bias that already holds c0 and the random terms, in the
    order it always did: the profiles without a [thermal] table give the same bits as before the table existed.
    """
    d = (structure_c - profile.temperature.reference_c)[:, None]
    out += d * _terms(profile, sensor)[1]
    _add_nonlinear(out, profile, sensor, d, branch)


def bias_at(profile: SensorProfile, sensor: Sensor, structure_c: F64Array, branch: F64Array) -> F64Array:
    """The true bias (gyro, deg/s) or 0 g offset (accel, g), (N, 3), at structure temperatures (degC, (N,))
    and branches s ((N,), in [-1, 1]): c0 + c1 d + c2 d^2 + c3 d^3 + h s, d = structure_c - reference_c."""
    c0, c1 = _terms(profile, sensor)[:2]
    d = (structure_c - profile.temperature.reference_c)[:, None]
    out = np.asarray(c0 + d * c1)  # c0 + c1 d first: the simulator's accelerometer always summed it so
    _add_nonlinear(out, profile, sensor, d, branch)
    return out


def true_gyro_bias_dps(
    profile: SensorProfile, temp_c: npt.ArrayLike, *, dt_s: float = SLOW_DT_S, state: StructureState | None = None
) -> F64Array:
    """The gyro's true thermal bias, deg/s (N, 3), for a die-temperature trajectory temp_c (degC, (N,)) sampled
    every dt_s seconds from rest (or from `state`). The simulator adds to it the random bias instability and
    rate random walk of [gyro], which do not depend on temperature."""
    r = structure_response(profile, np.asarray(temp_c, dtype=np.float64), dt_s=dt_s, state=state)
    return bias_at(profile, Sensor.GYRO, r.structure_c, r.branch)


def true_accel_offset_g(
    profile: SensorProfile, temp_c: npt.ArrayLike, *, dt_s: float = SLOW_DT_S, state: StructureState | None = None
) -> F64Array:
    """The accelerometer's true 0 g offset, g (N, 3), for a die-temperature trajectory temp_c (degC, (N,)) every
    dt_s seconds from rest (or from `state`); the simulator adds the slow wander of [accel]."""
    r = structure_response(profile, np.asarray(temp_c, dtype=np.float64), dt_s=dt_s, state=state)
    return bias_at(profile, Sensor.ACCEL, r.structure_c, r.branch)
