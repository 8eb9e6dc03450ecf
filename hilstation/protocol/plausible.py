"""What a board may claim and stream (pure): the one check of DEVICE_INFO and of the SAMPLE stream.

The device session applies it to every handshake and every sample (docs/device-claims.md derives each range),
so every workflow gets it: a board that says `sample_period_us = 0`, a scale of NaN or a table of 40
parameters, or whose `sample_seq` runs ahead of its own clock, is refused in one line naming the field and
its value, before any figure is computed from it.

The stream rule is PROTOCOL.md 6.5: a board samples from boot whether or not it streams, and `sample_seq`
counts every sample produced, so between two received samples of one boot the counter cannot advance by more
samples than their device times hold. Losses within that bound are counted (capture/loss.py); beyond it the
count would be fiction, and it is a stream fault. The claimed period is checked against the stream's own
device times once PERIOD_EVIDENCE pairs of samples have arrived.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass
from typing import TYPE_CHECKING

from hilstation.protocol.messages import Capability, DeviceInfo
from hilstation.protocol.params_table import PARAM_SPECS
from hilstation.protocol.paramspec import from_bits

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

SEQ_MOD = 1 << 32
# A forward jump is a wrap of the u32 counter only from near its top (497 days at 100 Hz): anything else
# that goes back is a new boot. The same rule as capture/loss.py's SequenceTracker.
WRAP_WINDOW = 1 << 20
I16_SPAN = 32768  # raw counts travel as i16
PERIOD_EVIDENCE = 20  # pairs of samples before the claimed period is compared with the stream's
PERIOD_TOLERANCE = 0.01  # the stream's period may differ from the claim by this fraction (timer jitter)


def _spec(name: str) -> tuple[int, int]:
    spec = next(s for s in PARAM_SPECS if s.name == name)
    return int(from_bits(spec.type, spec.min_bits)), int(from_bits(spec.type, spec.max_bits))


# PROTOCOL.md 6.3: the period is base_rate_hz / sample_rate_divider, both in the schema the handshake matched
_BASE_HZ = _spec("base_rate_hz")
_DIVIDER = _spec("sample_rate_divider")
PERIOD_MIN_US = _DIVIDER[0] * 1_000_000 // _BASE_HZ[1]
PERIOD_MAX_US = _DIVIDER[1] * 1_000_000 // _BASE_HZ[0]
# a fixed base rate makes every period a whole number of its ticks (1,000 us at 1000 Hz)
PERIOD_STEP_US = 1_000_000 // _BASE_HZ[0] if _BASE_HZ[0] == _BASE_HZ[1] and 1_000_000 % _BASE_HZ[0] == 0 else 1

# (low, high) inclusive, and why; docs/device-claims.md says where each bound comes from
GYRO_LSB_PER_DPS = (0.1, float(I16_SPAN))  # resolution finer than 10 deg/s; the i16 holds +-1 deg/s
ACCEL_LSB_PER_G = (1.0, float(I16_SPAN))  # resolution finer than 1 g; the i16 holds gravity, +-1 g
TEMP_LSB_PER_DEGC = (0.01, float(I16_SPAN))  # resolution finer than 100 degC; the i16 holds +-1 degC
ROOM_DEGC = 25.0  # the raw count of room temperature must fit the i16: bounds temp_offset_degc


@dataclass(frozen=True, slots=True)
class Implausible:
    """A claim or a stream the board cannot mean: the field, its value, and one line saying why."""

    field: str
    value: int | float
    message: str


def shown(value: float) -> str:
    """A claimed value as the board sent it: integers whole, f32 to its 7 digits (nan, inf, 0)."""
    if isinstance(value, int):
        return str(value)
    return f"{value:.7g}"


def _claim(field: str, value: int | float, why: str) -> Implausible:
    return Implausible(field, value, f"the board's DEVICE_INFO says {field} = {shown(value)}: {why}")


def period_expected() -> str:
    step = f" in steps of {PERIOD_STEP_US:,} us" if PERIOD_STEP_US > 1 else ""
    return (
        f"expected {PERIOD_MIN_US:,}..{PERIOD_MAX_US:,} us{step}: base_rate_hz {_BASE_HZ[0]}"
        f"{'' if _BASE_HZ[0] == _BASE_HZ[1] else f'..{_BASE_HZ[1]}'} / sample_rate_divider {_DIVIDER[0]}..{_DIVIDER[1]}"
    )


def check_period(period_us: int) -> Implausible | None:
    if period_us == 0:
        return _claim("sample_period_us", period_us, f"not a period ({period_expected()})")
    if not PERIOD_MIN_US <= period_us <= PERIOD_MAX_US or period_us % PERIOD_STEP_US:
        return _claim("sample_period_us", period_us, f"not a period this schema allows ({period_expected()})")
    return None


def _check_scale(field: str, value: float, bounds: tuple[float, float], unit: str) -> Implausible | None:
    low, high = bounds
    if not math.isfinite(value) or not low <= value <= high:
        return _claim(field, value, f"not a scale ({low:g}..{high:g} {unit} expected)")
    return None


def check_device_info(info: DeviceInfo) -> Implausible | None:
    """The first field of DEVICE_INFO that no board of this schema can mean, or None. Call it after the
    protocol version and the schema hash matched (the session does)."""
    found = check_period(info.sample_period_us)
    if found is None and info.param_count != len(PARAM_SPECS):
        found = _claim(
            "param_count",
            info.param_count,
            f"its schema (the one this host has) holds {len(PARAM_SPECS)} parameters",
        )
    found = found or _check_scale("gyro_lsb_per_dps", info.gyro_lsb_per_dps, GYRO_LSB_PER_DPS, "LSB/(deg/s)")
    found = found or _check_scale("accel_lsb_per_g", info.accel_lsb_per_g, ACCEL_LSB_PER_G, "LSB/g")
    if found is None and info.capabilities & Capability.TEMPERATURE:
        # without the TEMPERATURE capability the samples carry no temperature and the host reads none
        found = _check_scale("temp_lsb_per_degc", info.temp_lsb_per_degc, TEMP_LSB_PER_DEGC, "LSB/degC")
        offset = info.temp_offset_degc
        room_lsb = abs(ROOM_DEGC - offset) * info.temp_lsb_per_degc
        if found is None and not (math.isfinite(offset) and room_lsb < I16_SPAN):
            found = _claim(
                "temp_offset_degc",
                offset,
                f"the raw count of {ROOM_DEGC:g} degC would not fit an i16 at {shown(info.temp_lsb_per_degc)} LSB/degC",
            )
    return found


def seq_steps(last: int, seq: int) -> int | None:
    """Samples from `last` to `seq` (0: the same again), or None when the counter went back (a new boot)."""
    if seq < last and not (last > SEQ_MOD - WRAP_WINDOW and seq < WRAP_WINDOW):
        return None
    return (seq - last) % SEQ_MOD


def capacity(dt_us: int, period_us: float) -> int:
    """How many sample periods dt_us of device time holds, allowing PERIOD_TOLERANCE of a faster clock."""
    return math.floor(dt_us / (period_us * (1.0 - PERIOD_TOLERANCE)) + 0.5)


class StreamPlausibility:
    """Feed every received sample (sample_seq, device_time_us, param_generation) in arrival order; the first
    that no honest board can send comes back as Implausible. Not thread-safe: one reader feeds it.

    A regime is a stretch of one boot and one parameter generation: a new generation may be a new divider,
    a new boot loads the divider from flash. Within the handshake's regime the claimed period is checked
    against the stream; in a later one the stream's own period is learnt (and must be a legal one). Until a
    regime's period is known, a gap is bounded by the fastest legal period.
    """

    def __init__(self) -> None:
        self._last: tuple[int, int] | None = None  # (sample_seq, device_time_us) of the last sample
        self._boot_id = 0
        self._claim_us: int | None = None  # what the handshake said, for the regime it began
        self._generation: int | None = None  # the regime's; None: the next sample's starts it
        self._ratios: list[float] = []  # device us per sample step, of the regime's pairs
        self._period_us: float | None = None  # the regime's period, once confirmed or learnt

    @property
    def period_us(self) -> float | None:
        """The period the stream has been seen to keep (None until PERIOD_EVIDENCE pairs arrived)."""
        return self._period_us

    def claimed(self, info: DeviceInfo) -> None:
        """A handshake: its period is the claim for the regime that starts now (after check_device_info)."""
        if info.boot_id and self._boot_id and info.boot_id != self._boot_id:
            self._last = None  # another boot: its counter starts again
        self._boot_id = info.boot_id
        # the same boot again (a reconnect after an outage) claiming the period its stream kept: the regime goes
        # on, so a jump over the outage is held to that period
        same = self._last is not None and self._period_us == info.sample_period_us
        self._claim_us = info.sample_period_us
        if not same:
            self._new_regime(keep_claim=True)

    def _new_regime(self, *, keep_claim: bool) -> None:
        if not keep_claim:
            self._claim_us = None
        self._generation = None
        self._ratios = []
        self._period_us = None

    def add(self, seq: int, t_us: int, generation: int) -> Implausible | None:
        """One sample; Implausible when it cannot follow the one before (it does not become the last sample; the
        session ends there, so what else the check holds no longer matters)."""
        last = self._last
        if self._generation is not None and generation != self._generation:
            self._new_regime(keep_claim=False)
        if self._generation is None:
            self._generation = generation
        if last is None:
            self._last = (seq, t_us)
            return None
        last_seq, last_t = last
        steps = seq_steps(last_seq, seq)
        if steps is None:  # a new boot: its clock and its divider start again
            self._new_regime(keep_claim=False)
            self._generation = generation
            self._last = (seq, t_us)
            return None
        if steps == 0:
            return None  # a duplicate: the tracker counts it
        dt = t_us - last_t
        if dt < 0:
            return Implausible(
                "device_time_us",
                t_us,
                f"the board's device_time_us went back from {last_t} to {t_us} us while its sample_seq went on "
                f"from {last_seq} to {seq}: a stream fault",
            )
        period = self._period_us if self._period_us is not None else float(PERIOD_MIN_US)
        held = capacity(dt, period)
        if steps > 1 and steps > held:
            return Implausible(
                "sample_seq",
                seq,
                f"the board's sample_seq went from {last_seq} to {seq} ({steps - 1:,} samples missing) in {dt:,} us "
                f"of device time, which holds {held:,} sample period{'s' * (held != 1)} of {period:,.0f} us: "
                "a stream fault, not a loss",
            )
        self._last = (seq, t_us)
        return self._evidence(dt / steps)

    def _evidence(self, ratio_us: float) -> Implausible | None:
        if self._period_us is not None:
            return None
        self._ratios.append(ratio_us)
        if len(self._ratios) < PERIOD_EVIDENCE:
            return None
        seen = statistics.median(self._ratios)
        claim = self._claim_us
        if claim is not None and abs(seen - claim) > PERIOD_TOLERANCE * claim:
            return Implausible(
                "sample_period_us",
                claim,
                f"the board's DEVICE_INFO says sample_period_us = {claim} but its samples are {shown(seen)} us apart "
                f"(median over {len(self._ratios)} samples' device times): a period the stream contradicts",
            )
        legal = PERIOD_MIN_US * (1 - PERIOD_TOLERANCE) <= seen <= PERIOD_MAX_US * (1 + PERIOD_TOLERANCE)
        if claim is None and not legal:
            return Implausible(
                "device_time_us",
                round(seen),
                f"the board's samples are {shown(seen)} us apart (median over {len(self._ratios)} samples' device "
                f"times), not a period this schema allows ({period_expected()})",
            )
        self._period_us = float(claim) if claim is not None else seen
        return None

    def add_rows(
        self, seq: npt.NDArray[np.integer], t_us: npt.NDArray[np.integer], generation: npt.NDArray[np.integer]
    ) -> tuple[int, Implausible] | None:
        """A run of samples at once: (index, Implausible) of the first that cannot follow, or None. A run that
        continues the regime with no gap its device time cannot hold is checked in a few numpy passes."""
        n = len(seq)
        if n == 0:
            return None
        if self._fast(seq, t_us, generation):
            self._last = (int(seq[-1]), int(t_us[-1]))
            return None
        for i in range(n):
            found = self.add(int(seq[i]), int(t_us[i]), int(generation[i]))
            if found is not None:
                return i, found
        return None

    def _fast(
        self, seq: npt.NDArray[np.integer], t_us: npt.NDArray[np.integer], generation: npt.NDArray[np.integer]
    ) -> bool:
        """Whether the whole run is plausible with nothing to decide (no restart, wrap, duplicate, new regime,
        evidence still wanted): then it changes nothing but the last sample."""
        if self._last is None or self._period_us is None or self._generation is None:
            return False
        import numpy as np  # noqa: PLC0415  (here: a session that sees no sample block loads no numpy)

        if not bool((generation == self._generation).all()):
            return False
        s = np.concatenate(([self._last[0]], np.asarray(seq, dtype=np.int64)))
        t = np.concatenate(([self._last[1]], np.asarray(t_us, dtype=np.int64)))
        steps, dt = np.diff(s), np.diff(t)
        if not bool((steps >= 1).all()) or not bool((dt >= 0).all()):
            return False
        held = np.floor(dt / (self._period_us * (1.0 - PERIOD_TOLERANCE)) + 0.5)
        return bool(((steps == 1) | (steps <= held)).all())
