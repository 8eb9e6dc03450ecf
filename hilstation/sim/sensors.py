"""The simulated ITG-3200 gyro and ADXL345 accelerometer of the mbed board (pure: numpy, no I/O).

    gyro, 1 kHz internal:  true body rate (motion) -> scale/cross-axis -> + bias(t) + white noise
                           -> DLPF (Butterworth, per DLPF_CFG) -> every `divider`-th sample read
                           -> counts (14.375 LSB per deg/s, round half to even) -> saturate at +-32767
    accel, per read:       gravity rotated into the body -> scale/cross-axis -> + offset(T) + wander(t)
                           + white noise -> counts (256 LSB/g, round half to even) -> clamp to 13 bits
    temperature, per read: die temperature (warm-up or a thermal program, + wander) + reading noise -> counts
    spikes, per read:      with a small probability one axis of a read is thrown off by an outlier (I2C glitch)

The bias, temperature and accelerometer wander are slow processes evaluated on a fixed 100 Hz grid
(held for the 10 internal samples of each grid step); how the bias and the offset follow the temperature
(linearly, or with a profile's [thermal] table a cubic with lag and hysteresis) is hilstation/sim/thermal.py.
Everything is generated in fixed chunks of CHUNK_S seconds of internal time, and every per-read random
number comes from fixed-size blocks, so the output does not depend on how next_block() calls are split.
Every noise source has its own PCG64 stream spawned from one SeedSequence: switching one source on or off
leaves the others alone.
The models and their equations: docs/sim-sensor-models.md; every number comes from the SensorProfile.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.errors import UsageError
from hilstation.filters.iir import butter_lowpass, lfilter, lfilter_zi
from hilstation.sim.motion import parse_motion
from hilstation.sim.profile import SensorProfile
from hilstation.sim.thermal import (
    Sensor,
    StructureTracker,
    ThermalProgram,
    add_thermal_terms,
    bias_at,
    parse_program,
)

F64Array = npt.NDArray[np.float64]
I16Array = npt.NDArray[np.int16]
I64Array = npt.NDArray[np.int64]

ORIENTATIONS = ("+z", "-z", "+x", "-x", "+y", "-y")  # which body axis points up

SLOW_RATE_HZ = 100  # grid of the slow processes (bias, temperature, wander)
CHUNK_S = 4  # internal generation chunk (s): bounds memory for any run length; larger only saves call overhead
READ_BLOCK = 1024  # per-read random numbers are drawn in blocks of this many reads

# Columns are the body axes in platform coordinates; the third row is the body's "up" reading.
_ORIENTATION_MATRIX: dict[str, F64Array] = {
    "+z": np.eye(3),
    "-z": np.diag([1.0, -1.0, -1.0]),  # 180 deg about X
    "+x": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),  # -90 deg about Y
    "-x": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),  # +90 deg about Y
    "+y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),  # +90 deg about X
    "-y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),  # -90 deg about X
}

# One spawned stream per noise source, in this fixed order (append new ones at the end).
_STREAMS = (
    "gyro_white",
    "gyro_bias_instability",
    "gyro_rrw",
    "temperature_wander",
    "temperature_noise",
    "accel_white",
    "accel_wander",
    "gyro_spikes",
    "accel_spikes",
)


@dataclass(frozen=True)
class SensorBlock:
    """The next n reads. Counts are what the firmware gets over I2C; the true_* arrays are for tests."""

    gyro_raw_lsb: I16Array  # (n, 3) ITG-3200 counts, 14.375 LSB per deg/s
    accel_raw_lsb: I16Array  # (n, 3) ADXL345 full-resolution counts, 256 LSB/g
    temp_raw_lsb: I16Array  # (n,) ITG-3200 temperature, T_degC = 35 + (raw + 13200) / 280
    true_rate_dps: F64Array  # (n, 3) true body rate in sensor axes (what an ideal gyro reads before its DLPF)
    true_pitch_deg: F64Array  # (n,) true tilt of the sensor axes, in the convention of filters/tilt.py
    true_roll_deg: F64Array  # (n,)
    true_temp_c: F64Array  # (n,) die temperature without the reading noise, degC
    true_gyro_bias_dps: F64Array  # (n, 3) the zero-rate bias at the DLPF input: thermal + instability + random walk
    true_accel_offset_g: F64Array  # (n, 3) the 0 g offset: thermal + wander
    spikes: int  # spike reads injected in this block (gyro and accelerometer events counted separately)


def _rot_x(deg: float) -> F64Array:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(deg: float) -> F64Array:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _platform_gravity(pitch_deg: F64Array, roll_deg: F64Array) -> F64Array:
    """Specific force (g) at rest in the platform frame, shape (n, 3): R_x(roll)^T R_y(pitch)^T (0, 0, 1)."""
    th, ph = np.radians(pitch_deg), np.radians(roll_deg)
    return np.stack([-np.sin(th), np.sin(ph) * np.cos(th), np.cos(ph) * np.cos(th)], axis=1)


def _tilt_deg(f: F64Array) -> tuple[F64Array, F64Array]:
    """(pitch, roll) in degrees from specific force (n, 3), the formulas of hilstation/filters/tilt.py."""
    pitch = np.degrees(np.arctan2(-f[:, 0], np.hypot(f[:, 1], f[:, 2])))
    roll = np.degrees(np.arctan2(f[:, 1], f[:, 2]))
    return pitch + 0.0, roll + 0.0  # + 0.0 turns -0.0 into 0.0


class _ReadDraws:
    """Random numbers per read, drawn in fixed blocks from one generator and served in order."""

    def __init__(self, gen: np.random.Generator, width: int, *, uniform: bool) -> None:
        self._gen = gen
        self._width = width
        self._uniform = uniform
        self._buf = np.zeros((0, width))
        self._pos = 0

    def take(self, n: int) -> F64Array:
        """The next n rows, shape (n, width)."""
        parts: list[F64Array] = [np.zeros((0, self._width))]
        while n > 0:
            if self._pos == self._buf.shape[0]:
                shape = (READ_BLOCK, self._width)
                self._buf = self._gen.random(shape) if self._uniform else self._gen.standard_normal(shape)
                self._pos = 0
            m = min(n, self._buf.shape[0] - self._pos)
            parts.append(self._buf[self._pos : self._pos + m])
            self._pos += m
            n -= m
        return parts[1] if len(parts) == 2 else np.concatenate(parts)


class _AR1:
    """x(k) = phi x(k-1) + q w(k) per column, w ~ N(0, 1); phi = 1 is a random walk. Chunk-exact (lfilter zi)."""

    def __init__(self, gen: np.random.Generator, q: F64Array, phi: float, x0: F64Array) -> None:
        self._gen = gen
        self._q = q
        self._phi = phi
        self._x = x0
        self._active = bool(np.any(q != 0.0) or np.any(x0 != 0.0))

    @classmethod
    def gauss_markov(cls, gen: np.random.Generator, sigma: F64Array, tau_s: float, dt_s: float) -> _AR1:
        """First-order Gauss-Markov, stationary from the start: std sigma, correlation time tau_s."""
        phi = float(np.exp(-dt_s / tau_s))
        x0 = sigma * gen.standard_normal(sigma.shape) if np.any(sigma != 0.0) else np.zeros(sigma.shape)
        return cls(gen, sigma * np.sqrt(1.0 - phi * phi), phi, x0)

    @classmethod
    def random_walk(cls, gen: np.random.Generator, k_per_rts: F64Array, dt_s: float) -> _AR1:
        """Random walk starting at 0 with increments of std K sqrt(dt)."""
        return cls(gen, k_per_rts * np.sqrt(dt_s), 1.0, np.zeros(k_per_rts.shape))

    def step(self, n: int) -> F64Array:
        """The next n values, shape (n, columns)."""
        if not self._active:
            return np.zeros((n, self._q.shape[0]))
        drive = self._q * self._gen.standard_normal((n, self._q.shape[0]))
        out, _ = lfilter([1.0], [1.0, -self._phi], drive, (self._phi * self._x)[None, :])
        self._x = out[-1]
        return np.asarray(out)


@dataclass(frozen=True, slots=True)
class _Chunk:
    """CHUNK_S seconds of the internal stream, from internal sample c0."""

    c0: int
    end: int
    gyro_in: F64Array  # (C, 3) deg/s at the DLPF input
    temp_c: F64Array  # (S,) true die temperature on the slow grid
    gyro_bias_dps: F64Array  # (S, 3) the gyro's zero-rate bias on the slow grid
    accel_add_g: F64Array  # (S, 3) offset + offset tempco + wander on the slow grid
    pitch_deg: F64Array | None  # (C,) platform angles, None when stationary
    roll_deg: F64Array | None
    platform_rate_dps: F64Array | None  # (C, 3) true body rate in platform axes


class SensorSimulator:
    """The board's two sensors and temperature, read `divider`-th internal sample at a time.

    Args:
        profile: every model number (hilstation.sim.profile.load_profile).
        seed: non-negative integer; the same seed and options give identical output.
        orientation: which body axis points up, one of ORIENTATIONS.
        motion: a motion script (hilstation.sim.motion), None for stationary.
        base_rate_hz: the ITG-3200's internal sampling rate (the firmware's base rate, 1000).
        divider: the firmware reads every divider-th internal sample (10 -> 100 Hz).
        gyro_dlpf_cfg: ITG-3200 DLPF_CFG, 0..6.
        thermal: a thermal program (hilstation.sim.thermal.parse_program: a preset such as "heat-cool" or
            "5@0,45@30m") that replaces the profile's warm-up as the die temperature; None: the warm-up.
    """

    def __init__(
        self,
        profile: SensorProfile,
        *,
        seed: int,
        orientation: str = "+z",
        motion: str | None = None,
        base_rate_hz: int = 1000,
        divider: int = 10,
        gyro_dlpf_cfg: int = 3,
        thermal: str | ThermalProgram | None = None,
    ) -> None:
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise UsageError(f"seed must be a non-negative integer, got {seed!r}")
        if orientation not in ORIENTATIONS:
            raise UsageError(f"unknown orientation {orientation!r} (valid: {', '.join(ORIENTATIONS)})")
        if (
            isinstance(base_rate_hz, bool)
            or not isinstance(base_rate_hz, int | np.integer)
            or not 1000 <= base_rate_hz <= 8000
            or base_rate_hz % SLOW_RATE_HZ
            or 1_000_000 % base_rate_hz
        ):
            raise UsageError(f"base_rate_hz must be 1000, 2000, 4000, 5000 or 8000, got {base_rate_hz!r}")
        self.profile = profile
        self.orientation = orientation
        self.motion = parse_motion(motion)
        self.thermal = parse_program(thermal) if isinstance(thermal, str) else thermal
        self.base_rate_hz = int(base_rate_hz)
        self.seed = int(seed)
        self._divider = _check_divider(divider)
        self._decim = self.base_rate_hz // SLOW_RATE_HZ
        self._chunk_len = CHUNK_S * self.base_rate_hz
        self._dlpf_cache: dict[int, tuple[F64Array, F64Array, F64Array]] = {}
        self._dlpf = self._design_dlpf(_check_dlpf(gyro_dlpf_cfg))
        self._dlpf_cfg = int(gyro_dlpf_cfg)

        g, a, t = profile.gyro, profile.accel, profile.temperature
        gens = [np.random.Generator(np.random.PCG64(s)) for s in np.random.SeedSequence(self.seed).spawn(len(_STREAMS))]
        rng = dict(zip(_STREAMS, gens, strict=True))
        dt_slow = 1.0 / SLOW_RATE_HZ
        self._gyro_white_gen = rng["gyro_white"]
        self._gyro_white_sigma = np.asarray(g.arw_dps_rthz) * np.sqrt(self.base_rate_hz)
        self._gyro_bi = _AR1.gauss_markov(
            rng["gyro_bias_instability"], np.asarray(g.bias_instability_dps), g.bias_instability_tau_s, dt_slow
        )
        self._gyro_rrw = _AR1.random_walk(rng["gyro_rrw"], np.asarray(g.rrw_dps_rts), dt_slow)
        self._temp_wander = _AR1.gauss_markov(
            rng["temperature_wander"], np.array([t.wander_c]), t.wander_tau_s, dt_slow
        )
        self._accel_wander = _AR1.gauss_markov(rng["accel_wander"], np.asarray(a.wander_g), a.wander_tau_s, dt_slow)
        self._temp_noise = _ReadDraws(rng["temperature_noise"], 1, uniform=False)
        self._accel_white = _ReadDraws(rng["accel_white"], 3, uniform=False)
        self._gyro_spikes = _ReadDraws(rng["gyro_spikes"], 4, uniform=True)
        self._accel_spikes = _ReadDraws(rng["accel_spikes"], 4, uniform=True)

        # sensor axes from platform axes: f_body = R_fixed @ f_platform
        mount = _rot_y(profile.mounting.pitch_deg) @ _rot_x(profile.mounting.roll_deg)
        self._r_fixed = (_ORIENTATION_MATRIX[orientation] @ mount).T
        self._gyro_m = np.eye(3) + np.diag(g.scale_error) + np.array(g.cross_axis)
        self._accel_m = np.eye(3) + np.diag(a.scale_error) + np.array(a.cross_axis)
        self._gyro_from_platform = self._gyro_m @ self._r_fixed  # true platform rate -> gyro reading
        f_rest = self._r_fixed @ np.array([0.0, 0.0, 1.0])
        p0, r0 = _tilt_deg(f_rest[None, :])
        self._rest_pitch_deg, self._rest_roll_deg = float(p0[0]), float(r0[0])
        self._accel_rest_g = self._accel_m @ f_rest
        # per-chunk constants as arrays, so generation does no conversions
        self._bias_dps = np.asarray(g.bias_dps)
        self._accel_white_sigma = np.asarray(a.vrw_g_rthz)  # times sqrt(read rate) at each read
        self._accel_white_on = bool(np.any(self._accel_white_sigma != 0.0))
        self._gyro_white_on = bool(np.any(self._gyro_white_sigma != 0.0))
        # the MEMS structure's lag and hysteresis state, carried from chunk to chunk
        self._structure = StructureTracker(profile, dt_s=dt_slow)

        self._chunk: _Chunk | None = None
        self._i_last: int | None = None  # internal index of the last read
        self._filt_pos = 0  # next internal index the DLPF has not consumed
        self._zi: F64Array | None = None
        self._y_last: F64Array | None = None

    # -- configuration ---------------------------------------------------------------------------------

    @property
    def sample_period_us(self) -> int:
        """Time between reads in microseconds: 1e6 * divider / base_rate_hz."""
        return 1_000_000 * self._divider // self.base_rate_hz

    @property
    def divider(self) -> int:
        return self._divider

    @property
    def dlpf_cfg(self) -> int:
        return self._dlpf_cfg

    @property
    def next_sample_time_us(self) -> int:
        """Simulated time of the next read, microseconds since the sensors started (the first read is at 0)."""
        i_next = 0 if self._i_last is None else self._i_last + self._divider
        return i_next * 1_000_000 // self.base_rate_hz

    def set_divider(self, divider: int) -> None:
        """Read every divider-th internal sample (1..100) from the next read on."""
        self._divider = _check_divider(divider)

    def set_dlpf(self, cfg: int) -> None:
        """Switch the ITG-3200 DLPF_CFG (0..6) from the next read on.

        The new filter starts at rest at the last filtered value, so the switch itself makes no step.
        """
        cfg = _check_dlpf(cfg)
        if cfg == self._dlpf_cfg:
            return
        self._dlpf = self._design_dlpf(cfg)
        self._dlpf_cfg = cfg
        if self._y_last is not None:
            self._zi = self._dlpf[2][:, None] * self._y_last[None, :]

    def _design_dlpf(self, cfg: int) -> tuple[F64Array, F64Array, F64Array]:
        if cfg not in self._dlpf_cache:
            bw = self.profile.gyro.dlpf_bandwidth_hz[cfg]
            if bw >= self.base_rate_hz / 2:
                raise UsageError(f"DLPF_CFG {cfg}: bandwidth {bw:g} Hz is not below half of {self.base_rate_hz} Hz")
            b, a = butter_lowpass(self.profile.gyro.dlpf_order, bw, self.base_rate_hz)
            self._dlpf_cache[cfg] = (np.asarray(b), np.asarray(a), np.asarray(lfilter_zi(b, a)))
        return self._dlpf_cache[cfg]

    # -- reading ---------------------------------------------------------------------------------------

    def next_block(self, n: int) -> SensorBlock:
        """The next n reads (see SensorBlock for units and shapes)."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise UsageError(f"block length must be a non-negative integer, got {n!r}")
        n = int(n)
        gyro = np.empty((n, 3), dtype=np.int16)
        accel = np.empty((n, 3), dtype=np.int16)
        temp = np.empty(n, dtype=np.int16)
        rate = np.empty((n, 3))
        pitch = np.empty(n)
        roll = np.empty(n)
        temp_c = np.empty(n)
        bias = np.empty((n, 3))
        offset = np.empty((n, 3))
        spikes = 0
        k = 0
        d = self._divider
        while k < n:
            i_next = 0 if self._i_last is None else self._i_last + d
            while self._chunk is None or i_next >= self._chunk.end:
                self._next_chunk()
            chunk = self._chunk
            m = min(n - k, (chunk.end - 1 - i_next) // d + 1)
            idx = i_next + d * np.arange(m)
            reads = self._read(chunk, idx)
            out = slice(k, k + m)
            gyro[out], accel[out], temp[out] = reads.gyro, reads.accel, reads.temp
            rate[out], pitch[out], roll[out] = reads.rate_dps, reads.pitch_deg, reads.roll_deg
            slow = (idx - chunk.c0) // self._decim
            temp_c[out], bias[out], offset[out] = chunk.temp_c[slow], chunk.gyro_bias_dps[slow], chunk.accel_add_g[slow]
            spikes += reads.spikes
            self._i_last = int(idx[-1])
            k += m
        return SensorBlock(gyro, accel, temp, rate, pitch, roll, temp_c, bias, offset, spikes)

    def _next_chunk(self) -> None:
        if self._chunk is not None:
            self._filter_to(self._chunk, self._chunk.end)  # keep the DLPF state continuous
        c0 = 0 if self._chunk is None else self._chunk.end
        self._chunk = self._generate(c0)

    def _generate(self, c0: int) -> _Chunk:
        t = self.profile.temperature
        n_int = self._chunk_len
        n_slow = n_int // self._decim
        t_slow = (c0 + self._decim * np.arange(n_slow)) / self.base_rate_hz
        if self.thermal is None:
            warmup_c = t.start_c + t.warmup_rise_c * -np.expm1(-t_slow / t.warmup_tau_s)
            temp_c = warmup_c + self._temp_wander.step(n_slow)[:, 0]
        else:
            temp_c = self.thermal.temperature_c(t_slow) + self._temp_wander.step(n_slow)[:, 0]
        structure = self._structure.step(temp_c)
        bias = self._bias_dps + self._gyro_bi.step(n_slow) + self._gyro_rrw.step(n_slow)
        add_thermal_terms(bias, self.profile, Sensor.GYRO, structure.structure_c, structure.branch)
        gyro_in = np.repeat(bias, self._decim, axis=0)
        if self._gyro_white_on:
            gyro_in += self._gyro_white_sigma * self._gyro_white_gen.standard_normal((n_int, 3))
        offset = bias_at(self.profile, Sensor.ACCEL, structure.structure_c, structure.branch)
        accel_add = offset + self._accel_wander.step(n_slow)

        pitch = roll = platform = None
        if not self.motion.stationary:
            # angles at internal samples c0-1 .. end-1; the rate over each internal step is their difference
            t_int = (c0 - 1 + np.arange(n_int + 1)) / self.base_rate_hz
            p_all, r_all = self.motion.attitude_deg(t_int)
            pitch_rate, roll_rate = np.diff(p_all) * self.base_rate_hz, np.diff(r_all) * self.base_rate_hz
            pitch, roll = p_all[1:], r_all[1:]
            # Z-Y-X Euler rates (zero yaw) to platform body rates: p = roll', q = pitch' cos(roll),
            # r = -pitch' sin(roll); the trigonometry only where both angles move
            platform = np.zeros((n_int, 3))
            platform[:, 0] = roll_rate
            if np.any(roll != 0.0) and np.any(pitch_rate != 0.0):
                phi = np.radians(roll)
                platform[:, 1] = pitch_rate * np.cos(phi)
                platform[:, 2] = -pitch_rate * np.sin(phi)
            else:
                platform[:, 1] = pitch_rate
            gyro_in += platform @ self._gyro_from_platform.T
        return _Chunk(c0, c0 + n_int, gyro_in, temp_c, bias, accel_add, pitch, roll, platform)

    def _filter_to(self, chunk: _Chunk, end: int) -> F64Array:
        """Run the DLPF over internal samples [filt_pos, end) of the chunk; returns them, shape (m, 3)."""
        seg = chunk.gyro_in[self._filt_pos - chunk.c0 : end - chunk.c0]
        if seg.shape[0] == 0:
            return seg
        b, a, zi_unit = self._dlpf
        if self._zi is None:
            self._zi = zi_unit[:, None] * seg[0][None, :]  # start at rest: no power-up transient
        y, self._zi = lfilter(b, a, seg, self._zi)
        self._y_last = y[-1]
        self._filt_pos = end
        return np.asarray(y)

    def _read(self, chunk: _Chunk, idx: I64Array) -> _Reads:
        """The reads at internal indices idx (all inside chunk), in counts and truth."""
        g, a, t = self.profile.gyro, self.profile.accel, self.profile.temperature
        m = idx.shape[0]
        first = self._filt_pos
        y = self._filter_to(chunk, int(idx[-1]) + 1)
        gyro = np.rint(y[idx - first] * g.sensitivity_lsb_per_dps)
        np.clip(gyro, -g.range_lsb, g.range_lsb, out=gyro)
        rel = idx - chunk.c0
        slow = rel // self._decim

        temp_c = chunk.temp_c[slow]
        if t.noise_c:
            temp_c = temp_c + t.noise_c * self._temp_noise.take(m)[:, 0]
        temp = np.clip(np.rint(t.offset_lsb + (temp_c - t.offset_at_c) * t.lsb_per_c), -32768, 32767)

        if chunk.pitch_deg is None or chunk.roll_deg is None or chunk.platform_rate_dps is None:
            accel_g = self._accel_rest_g + chunk.accel_add_g[slow]
            rate = np.zeros((m, 3))
            pitch = np.full(m, self._rest_pitch_deg)
            roll = np.full(m, self._rest_roll_deg)
        else:
            f_body = _platform_gravity(chunk.pitch_deg[rel], chunk.roll_deg[rel]) @ self._r_fixed.T
            accel_g = f_body @ self._accel_m.T + chunk.accel_add_g[slow]
            rate = chunk.platform_rate_dps[rel] @ self._r_fixed.T
            pitch, roll = _tilt_deg(f_body)
        if self._accel_white_on:
            # the ADXL345's output data rate follows the read rate; below vrw_min_rate_hz its noise stops falling
            rate_hz = max(self.base_rate_hz / self._divider, a.vrw_min_rate_hz)
            accel_g = accel_g + (self._accel_white_sigma * np.sqrt(rate_hz)) * self._accel_white.take(m)
        accel = np.rint(accel_g * a.sensitivity_lsb_per_g)
        np.clip(accel, a.range_min_lsb, a.range_max_lsb, out=accel)

        spikes = 0
        if g.spike_probability > 0.0:
            spikes += _inject_spikes(
                gyro,
                self._gyro_spikes.take(m),
                p=g.spike_probability,
                span=(g.spike_min_lsb, g.spike_max_lsb),
                limits=(-g.range_lsb, g.range_lsb),
            )
        if a.spike_probability > 0.0:
            spikes += _inject_spikes(
                accel,
                self._accel_spikes.take(m),
                p=a.spike_probability,
                span=(a.spike_min_lsb, a.spike_max_lsb),
                limits=(a.range_min_lsb, a.range_max_lsb),
            )
        return _Reads(gyro, accel, temp, rate, pitch, roll, spikes)


@dataclass(frozen=True, slots=True)
class _Reads:
    """What _read returns for m reads; counts still float64 (exact integers)."""

    gyro: F64Array
    accel: F64Array
    temp: F64Array
    rate_dps: F64Array
    pitch_deg: F64Array
    roll_deg: F64Array
    spikes: int


def _inject_spikes(counts: F64Array, u: F64Array, *, p: float, span: tuple[int, int], limits: tuple[int, int]) -> int:
    """An I2C glitch: with probability p a read gets one random axis moved by +-U(span) counts, clamped to limits."""
    rows = np.flatnonzero(u[:, 0] < p)
    if rows.size == 0:
        return 0
    axis = np.minimum((u[rows, 1] * 3).astype(np.int64), 2)
    magnitude = span[0] + u[rows, 2] * (span[1] - span[0])
    sign = np.where(u[rows, 3] < 0.5, -1.0, 1.0)
    counts[rows, axis] = np.clip(np.rint(counts[rows, axis] + sign * magnitude), limits[0], limits[1])
    return int(rows.size)


def _check_divider(divider: int) -> int:
    if isinstance(divider, bool) or not isinstance(divider, int | np.integer) or not 1 <= divider <= 100:
        raise UsageError(f"sample rate divider must be an integer in 1..100, got {divider!r}")
    return int(divider)


def _check_dlpf(cfg: int) -> int:
    if isinstance(cfg, bool) or not isinstance(cfg, int | np.integer) or not 0 <= cfg <= 6:
        raise UsageError(f"gyro DLPF_CFG must be an integer in 0..6 (256/188/98/42/20/10/5 Hz), got {cfg!r}")
    return int(cfg)
