"""The chain's frequency response (hilstation/tune/response.py) against the chain itself, measured."""

from __future__ import annotations

import numpy as np
import pytest

from hilstation.filters import FilterParams, run_chain
from hilstation.tune.response import bare_crossover_hz, crossover_hz, frequencies_hz, paths, response
from hilstation.tune.search import ideal_counts

TS = 0.01
GYRO_LSB, ACCEL_LSB = 14.375, 256.0


def _measured(path: str, f_hz: float, windows: tuple[int, int, int, int], b: float) -> complex:
    """The real chain's gain from the true angle through one path at f_hz: a 20 deg sine in, lock-in out."""
    periods = 16  # whole periods, after three time constants have settled
    settle = int(3 * b / (1 - b)) + 200
    n_period = round(1 / (f_hz * TS))
    n = settle + periods * n_period
    t = np.arange(n) * TS
    theta = 20.0 * np.sin(2 * np.pi * f_hz * t)
    gyro, accel = ideal_counts(theta, np.zeros(n), TS, GYRO_LSB, ACCEL_LSB)
    if path == "gyro":
        accel = np.tile([0.0, 0.0, ACCEL_LSB], (n, 1))  # level: the accelerometer path sees no motion
    else:
        gyro = np.zeros((n, 3))
    gm, ga, am, aa = windows
    params = FilterParams(b, gm, ga, am, aa, ts_s=TS, gyro_lsb_per_dps=GYRO_LSB, accel_lsb_per_g=ACCEL_LSB)
    out = run_chain(params, np.round(gyro).astype(np.int64), np.round(accel).astype(np.int64))
    tail = slice(settle, n)
    ref = np.exp(-2j * np.pi * f_hz * t[tail])
    y = np.asarray(out.pitch_deg, dtype=np.float64)[tail]
    y = y - y.mean()
    return complex(np.sum(y * ref) / np.sum(theta[tail] * ref))


@pytest.mark.parametrize("windows", [(5, 5, 5, 5), (1, 7, 3, 9), (7, 1, 1, 1)])
@pytest.mark.parametrize("f_hz", [0.05, 0.25, 1.0])
@pytest.mark.parametrize("path", ["gyro", "accel"])
def test_the_model_is_the_chain_measured(path: str, f_hz: float, windows: tuple[int, int, int, int]) -> None:
    b = 0.985
    got = _measured(path, f_hz, windows, b)
    g, a = paths(b, windows, TS, np.array([f_hz]))
    want = complex((g if path == "gyro" else a)[0])
    assert abs(got) == pytest.approx(abs(want), rel=0.03, abs=2e-3)
    if abs(want) > 0.05:  # the phase of a path this weak is lost in the counts' rounding
        assert np.degrees(np.angle(got / want)) == pytest.approx(0.0, abs=3.0)


def test_the_bare_filter_is_complementary_and_crosses_over_where_the_paper_says() -> None:
    f = frequencies_hz(TS)
    g, a = paths(0.985, (1, 1, 1, 1), TS, f)
    assert np.allclose(g + a, 1.0, atol=1e-12)  # no pre-filter: the true angle passes unchanged
    assert bare_crossover_hz(0.985, TS) == pytest.approx(0.2425, abs=5e-4)  # the "about 0.24 Hz"
    at = crossover_hz(0.985, (1, 1, 1, 1), TS)
    g, a = paths(0.985, (1, 1, 1, 1), TS, np.array([at]))
    assert abs(g[0]) == pytest.approx(abs(a[0]), rel=1e-9)


def test_pre_filters_delay_and_a_larger_b_moves_the_crossover_down() -> None:
    paper = response(0.985, (5, 5, 5, 5), TS)
    bare = response(0.985, (1, 1, 1, 1), TS)
    assert paper.crossover_hz == pytest.approx(bare.crossover_hz, rel=0.02)  # the pre-filters barely move it
    i = int(np.argmin(np.abs(paper.freqs_hz - 1.0)))
    # at 1 Hz the 4 + 4 samples of pre-filter delay (40 ms each path) lag the output by about 14 deg
    assert paper.total_phase_deg[i] == pytest.approx(-360 * paper.freqs_hz[i] * 0.04, abs=1.5)
    assert abs(bare.total_phase_deg[i]) < 1e-9 and abs(bare.total_db[i]) < 1e-9
    assert (
        response(0.99, (5, 5, 5, 5), TS).crossover_hz
        < paper.crossover_hz
        < response(0.98, (5, 5, 5, 5), TS).crossover_hz
    )
    assert paper.freqs_hz[0] == pytest.approx(0.01) and paper.freqs_hz[-1] < 50.0
