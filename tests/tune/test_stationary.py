"""The streamed stationary search: the chain's own sigma for every combination, whatever the blocks, in memory
that does not grow with the record."""

from __future__ import annotations

import dataclasses
import itertools
import tracemalloc
from collections.abc import Iterator

import numpy as np
import pytest

from hilstation.filters import FilterParams, run_chain
from hilstation.filters.params import ThermalParams
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorSimulator
from hilstation.sim.thermal import Sensor, midline_coefficients
from hilstation.tune.counts_source import CountsInMemory
from hilstation.tune.fusion import Fusion
from hilstation.tune.stationary import Scales, stationary_sigmas

BIAS = (0.1, -0.2, 0.05)
OFFSET = (0.01, -0.02, 0.03)
SC = Scales(14.375, 256.0, BIAS, OFFSET, 0.01)
KEYS = [(1, 1), (3, 5), (5, 9), (9, 3), (2, 4), (1, 7)]  # even lengths too: the lower middle, a 4-sample mean


@pytest.fixture(scope="module")
def board() -> tuple[np.ndarray, np.ndarray]:  # type: ignore[type-arg]
    block = SensorSimulator(load_profile("itg3200-adxl345"), seed=3).next_block(60_000)
    return block.gyro_raw_lsb, block.accel_raw_lsb


@pytest.mark.parametrize("block_size", [60_000, 7_001, 1_000])
def test_every_combination_is_the_chains_own_sigma(board, block_size: int) -> None:  # type: ignore[no-untyped-def]
    """Against the filter chain run on the whole record, combination by combination: blocks of any size,
    biases and offsets subtracted, odd and even windows, b from 0.95 to 0.998, the paper's filter and the one
    with the gyro-bias integrator (slow and fast: its start waveform outlasts the record at ki 0.01)."""
    gyro, accel = board
    settings = [Fusion(0.95), Fusion(0.985), Fusion(0.998), Fusion(0.985, 0.01), Fusion(0.99, 0.3), Fusion(0.95, 3.0)]
    st = stationary_sigmas(
        CountsInMemory(gyro, accel).blocks(block_size), [s.paths(0.01) for s in settings], KEYS, KEYS, SC
    )
    assert st.samples == gyro.shape[0]
    worst = 0.0
    for (si, fusion), (gi, (gm, ga)), (ai, (am, aa)) in itertools.product(
        enumerate(settings), enumerate(KEYS), enumerate(KEYS)
    ):
        p = FilterParams(fusion.b, gm, ga, am, aa, BIAS, OFFSET, fusion=1 if fusion.ki else 0, cf_ki=fusion.ki)
        out = run_chain(p, gyro, accel)
        for axis in ("pitch", "roll"):
            truth = float(np.std(getattr(out, f"{axis}_deg").astype(np.float64)))
            worst = max(worst, abs(st.sigma[axis][si][gi, ai] / truth - 1))
    # the chain rounds each output to float32 (6e-8 of the angle, and this board sits tilted); the search
    # does not: 2e-7 of sigma is two orders below the gyro windows' sixth-digit effect on it
    assert worst < 2e-7


def _noise_blocks(n_blocks: int, size: int = 4096) -> Iterator[tuple[np.ndarray, np.ndarray]]:  # type: ignore[type-arg]
    rng = np.random.default_rng(5)
    for _ in range(n_blocks):
        gyro = np.round(rng.normal(0, 2.0, (size, 3))).astype(np.int64)
        accel = np.round(np.add(rng.normal(0, 3.0, (size, 3)), [0, 0, 256])).astype(np.int64)
        yield gyro, accel


def _peak_bytes(n_blocks: int) -> int:
    paths = [Fusion(b).paths(0.01) for b in (0.98, 0.99)]
    tracemalloc.start()
    try:
        stationary_sigmas(_noise_blocks(n_blocks), paths, KEYS, KEYS, SC)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_memory_does_not_grow_with_the_record() -> None:
    short, long = _peak_bytes(8), _peak_bytes(80)  # 33 k and 330 k samples
    assert long < 1.1 * short, (short, long)


def test_with_thermal_compensation_the_sigma_is_the_compensating_chains() -> None:
    """A board warming 5 -> 18 degC in 10 minutes, compensated as the board does it (a cubic per axis): the
    streamed search's sigma is the chain's with the same compensation, and far below the one without (the warming
    drift is most of the uncompensated sigma)."""
    profile = load_profile("itg3200-adxl345")
    block = SensorSimulator(profile, seed=4, thermal="ramp").next_block(60_000)
    gyro, accel, temp = block.gyro_raw_lsb, block.accel_raw_lsb, block.temp_raw_lsb

    def orders(sensor: Sensor) -> tuple[tuple[float, float, float], ...]:
        return tuple(tuple(float(c) for c in row) for row in midline_coefficients(profile, sensor)[1:])

    # the board's own curve (the simulator's midline), about its reference temperature
    thermal = ThermalParams(
        enable=True,
        t_ref_c=profile.temperature.reference_c,
        t_min_c=5.0,
        t_max_c=45.0,
        gyro_c=orders(Sensor.GYRO),  # type: ignore[arg-type]
        accel_c=orders(Sensor.ACCEL),  # type: ignore[arg-type]
    )
    sc = dataclasses.replace(SC, thermal=thermal)
    settings = [Fusion(0.985), Fusion(0.99, 0.05)]
    counts = CountsInMemory(gyro, accel, temp)
    st = stationary_sigmas(
        counts.blocks(7_001),
        [s.paths(0.01) for s in settings],
        KEYS,
        KEYS,
        sc,
        temperatures=counts.temperature_blocks(7_001),
    )
    plain = stationary_sigmas(counts.blocks(7_001), [s.paths(0.01) for s in settings], KEYS, KEYS, SC)
    worst = 0.0
    gain: list[float] = []  # sigma without compensation over sigma with it
    for (si, fusion), (gi, (gm, ga)), (ai, (am, aa)) in itertools.product(
        enumerate(settings), enumerate(KEYS), enumerate(KEYS)
    ):
        p = FilterParams(
            fusion.b, gm, ga, am, aa, BIAS, OFFSET, fusion=1 if fusion.ki else 0, cf_ki=fusion.ki, thermal=thermal
        )
        out = run_chain(p, gyro, accel, temp)
        for axis in ("pitch", "roll"):
            truth = float(np.std(getattr(out, f"{axis}_deg").astype(np.float64)))
            worst = max(worst, abs(st.sigma[axis][si][gi, ai] / truth - 1))
            gain.append(plain.sigma[axis][si][gi, ai] / st.sigma[axis][si][gi, ai])
    # the search subtracts the gyro's compensation before the average, the chain after: a window's temperature
    # change (well under 0.01 degC) is all that differs
    assert worst < 1e-4
    # compensation lowers every combination's sigma; most by half or more (the unfiltered ones keep the
    # I2C glitches, which no compensation removes)
    assert min(gain) > 1.0 and float(np.median(gain)) > 1.5
    with pytest.raises(ValueError, match="needs the die temperature"):
        stationary_sigmas(counts.blocks(7_001), [settings[0].paths(0.01)], KEYS, KEYS, sc)
