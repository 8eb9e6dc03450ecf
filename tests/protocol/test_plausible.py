"""What a board may claim and stream (protocol/plausible.py), over the whole class of claims and streams."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hilstation.capture.loss import SequenceTracker
from hilstation.protocol import PARAM_SPECS, SCHEMA_HASH
from hilstation.protocol.messages import Capability, DeviceInfo
from hilstation.protocol.plausible import (
    PERIOD_EVIDENCE,
    PERIOD_MAX_US,
    PERIOD_MIN_US,
    PERIOD_TOLERANCE,
    Implausible,
    StreamPlausibility,
    check_device_info,
)

HONEST = DeviceInfo(
    proto_major=1,
    proto_minor=1,
    sample_period_us=10_000,
    schema_hash=SCHEMA_HASH,
    capabilities=int(Capability.TEMPERATURE),
    param_count=len(PARAM_SPECS),
    gyro_lsb_per_dps=14.375,
    accel_lsb_per_g=256.0,
    temp_lsb_per_degc=280.0,
    temp_offset_degc=35.0 + 13200.0 / 280.0,
    boot_id=7,
)
F32 = st.floats(width=32)


def test_the_reference_boards_claims_pass() -> None:
    assert check_device_info(HONEST) is None
    mpu6050 = replace(HONEST, gyro_lsb_per_dps=131.0, accel_lsb_per_g=16384.0, temp_lsb_per_degc=340.0)
    assert check_device_info(replace(mpu6050, temp_offset_degc=36.53)) is None


@given(st.integers(0, 2**32 - 1))
def test_a_period_is_refused_unless_the_schema_can_make_it(period_us: int) -> None:
    found = check_device_info(replace(HONEST, sample_period_us=period_us))
    legal = PERIOD_MIN_US <= period_us <= PERIOD_MAX_US and period_us % 1000 == 0  # 1000 Hz / divider 1..100
    assert (found is None) == legal
    if found is not None:
        assert found.field == "sample_period_us" and f"sample_period_us = {period_us}:" in found.message


@given(st.integers(0, 2**16 - 1))
def test_a_param_count_other_than_the_schemas_is_refused(count: int) -> None:
    found = check_device_info(replace(HONEST, param_count=count))
    assert (found is None) == (count == len(PARAM_SPECS))
    if found is not None:
        assert found.field == "param_count" and f"param_count = {count}:" in found.message


@given(st.sampled_from(["gyro_lsb_per_dps", "accel_lsb_per_g", "temp_lsb_per_degc"]), F32)
def test_a_scale_is_refused_unless_finite_positive_and_in_range(field: str, value: float) -> None:
    found = check_device_info(replace(HONEST, **{field: value}))
    if not math.isfinite(value) or value <= 0:
        assert found is not None and found.field == field  # nan, inf, 0, negative: never a scale
    if found is not None:
        assert found.field in (field, "temp_offset_degc")
        assert f"{field} = " in found.message or "temp_offset_degc" in found.message


@given(F32)
def test_a_temperature_offset_must_put_room_temperature_inside_the_counts(offset: float) -> None:
    found = check_device_info(replace(HONEST, temp_offset_degc=offset))
    fits = math.isfinite(offset) and abs(25.0 - offset) * 280.0 < 32768
    assert (found is None) == fits


def test_without_the_temperature_capability_the_temperature_scale_is_not_read() -> None:
    info = replace(HONEST, capabilities=0, temp_lsb_per_degc=0.0, temp_offset_degc=math.nan)
    assert check_device_info(info) is None
    assert check_device_info(replace(info, capabilities=int(Capability.TEMPERATURE))) is not None


def _feed(check: StreamPlausibility, seqs: list[int], times: list[int], gen: int = 1) -> tuple[int, Implausible] | None:
    for i, (seq, t) in enumerate(zip(seqs, times, strict=True)):
        found = check.add(seq, t, gen)
        if found is not None:
            return i, found
    return None


honest_streams = st.tuples(
    st.integers(1, 100).map(lambda d: d * 1000),  # a legal period
    st.lists(st.integers(1, 400), min_size=2, max_size=120),  # steps between received samples: any loss
    st.integers(0, 2**32 - 1),  # the first sample_seq (wraps included)
)


@settings(max_examples=150)
@given(honest_streams)
def test_an_honest_stream_with_any_loss_is_plausible_and_its_loss_is_counted(
    stream: tuple[int, list[int], int],
) -> None:
    period, steps, first = stream
    seqs, times = [first], [300_000 + first % 1000 * period]
    for step in steps:
        seqs.append((seqs[-1] + step) % 2**32)
        times.append(times[-1] + step * period)
    check = StreamPlausibility()
    check.claimed(replace(HONEST, sample_period_us=period))
    assert _feed(check, seqs, times) is None
    tracker = SequenceTracker()
    for seq in seqs:
        tracker.add(seq)
    assert tracker.lost == sum(steps) - len(steps)


@settings(max_examples=150)
@given(
    st.integers(1, 100).map(lambda d: d * 1000),
    st.integers(PERIOD_EVIDENCE + 1, 60),
    st.integers(1, 2**31),
)
def test_a_sample_seq_that_runs_ahead_of_the_device_time_is_a_fault_at_that_sample(
    period: int, at: int, jump: int
) -> None:
    seqs = list(range(100, 100 + at)) + [100 + at + jump + i for i in range(5)]
    times = [300_000 + i * period for i in range(len(seqs))]
    check = StreamPlausibility()
    check.claimed(replace(HONEST, sample_period_us=period))
    found = _feed(check, seqs, times)
    assert found is not None and found[0] == at
    assert found[1].field == "sample_seq" and f"{jump:,} samples missing" in found[1].message


@settings(max_examples=100)
@given(st.integers(1, 100).map(lambda d: d * 1000), st.integers(1, 100).map(lambda d: d * 1000))
@example(100_000, 99_000)  # 1% apart: the tolerance's edge, allowed
@example(100_000, 98_000)  # 2% apart: caught
def test_a_claimed_period_the_stream_contradicts_is_caught_once_enough_samples_came(claim: int, real: int) -> None:
    seqs = list(range(50))
    times = [300_000 + i * real for i in range(50)]
    check = StreamPlausibility()
    check.claimed(replace(HONEST, sample_period_us=claim))
    found = _feed(check, seqs, times)
    if claim == real:
        assert found is None and check.period_us == claim
    elif abs(real - claim) <= PERIOD_TOLERANCE * claim:  # a timer this close to its claim is jitter, not a lie
        assert found is None, (claim, real)
    else:
        assert found is not None and found[0] == PERIOD_EVIDENCE and found[1].field == "sample_period_us"
        assert f"sample_period_us = {claim} but its samples are {real} us apart" in found[1].message


def test_a_new_generation_may_bring_a_new_period_and_a_new_boot_a_new_count() -> None:
    check = StreamPlausibility()
    check.claimed(HONEST)
    seqs = list(range(30))
    times = [300_000 + i * 10_000 for i in range(30)]
    assert _feed(check, seqs, times, gen=1) is None
    # a push of sample_rate_divider 5: a new generation at 200 Hz, learnt from the stream
    assert _feed(check, list(range(30, 60)), [times[-1] + 5000 * (i + 1) for i in range(30)], gen=2) is None
    assert check.period_us == 5000
    # a reset: the counter and the clock start again, and nothing is a loss
    assert _feed(check, [0, 1, 2], [300_000, 310_000, 320_000], gen=2) is None
    # device time going back while the counter goes on is no boot
    found = _feed(check, [3, 4], [330_000, 100], gen=2)
    assert found is not None and found[1].field == "device_time_us"


@settings(max_examples=100)
@given(
    st.lists(st.integers(1, 3), min_size=30, max_size=200),
    st.integers(0, 199),
    st.integers(0, 2**31),
    st.integers(1, 50),
)
def test_a_block_at_once_decides_as_its_samples_one_by_one(steps: list[int], at: int, jump: int, split: int) -> None:
    seqs = np.cumsum([1000, *steps]).astype(np.int64)
    times = 300_000 + (seqs - 1000) * 10_000
    seqs[min(at, len(seqs) - 1) :] += jump
    gens = np.ones(len(seqs), dtype=np.int64)
    one, block = StreamPlausibility(), StreamPlausibility()
    one.claimed(HONEST)
    block.claimed(HONEST)
    single = _feed(one, seqs.tolist(), times.tolist())
    got = None
    for start in range(0, len(seqs), split):
        cut = block.add_rows(seqs[start : start + split], times[start : start + split], gens[start : start + split])
        if cut is not None:
            got = (start + cut[0], cut[1])
            break
    assert got == single


def test_a_reconnect_to_the_same_boot_goes_on_checking_and_another_boot_starts_again() -> None:
    check = StreamPlausibility()
    check.claimed(HONEST)
    times = [300_000 + i * 10_000 for i in range(30)]
    assert _feed(check, list(range(30)), times) is None
    check.claimed(HONEST)  # the same boot, after an outage of 1 s: 100 samples fit, 101 do not
    assert check.add(29 + 100, times[-1] + 100 * 10_000, 1) is None
    found = check.add(129 + 102, times[-1] + 200 * 10_000, 1)
    assert found is not None and found.field == "sample_seq"
    check.claimed(replace(HONEST, boot_id=8))  # another boot: nothing before it is compared
    assert check.add(5000, 100, 1) is None
