"""The tracking objective (tune/choice.py choose_tracking): what it keeps, how it breaks ties, and that its
winner follows true motion it never saw better than the paper's configuration."""

from __future__ import annotations

import numpy as np
import pytest

from hilstation.bench.tune import load_grid
from hilstation.filters import FilterParams, run_chain
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorSimulator
from hilstation.tune.choice import candidate_at, choose_tracking, tied_with
from hilstation.tune.counts_source import CountsInMemory
from hilstation.tune.search import Candidate, TuneInputs, candidates, prefilter_manoeuvres
from tests.conftest import SUMMARY
from tests.helpers import evaluate_b

TS = 0.01
MOTION = "sine:axis=pitch,amp=10,freq=0.5;steps:axis=roll,amp=10,dwell=4,rise=0.2;sine:axis=roll,amp=3,freq=2"


def _candidate(by_noise: tuple[float, ...], gyro_delay_s: float = 0.02) -> Candidate:
    track = float(np.sqrt(np.mean(np.square(by_noise))))
    return Candidate(0.985, 1, 5, 1, 9, 0.1, 0.1, 0.3, 2.0, gyro_delay_s, 0.04, track, by_noise, ())


def test_ties_are_judged_on_paired_differences() -> None:
    best = _candidate((0.30, 0.50, 0.20, 0.40))
    # worse by 0.002 deg on every noise realisation: the realisations differ a lot, the difference never does
    assert not tied_with(best, _candidate((0.302, 0.502, 0.202, 0.402)))
    # worse on average by 0.002 deg, but the difference itself scatters by 0.01 deg: within the uncertainty
    assert tied_with(best, _candidate((0.312, 0.492, 0.212, 0.392)))
    assert tied_with(best, best)


def _inputs(seed: int, n: int) -> tuple[TuneInputs, tuple[float, float, float], tuple[float, float, float]]:
    """A stationary paper board: counts, and the bias and offsets a calibration of them gives."""
    block = SensorSimulator(load_profile("paper"), seed=seed).next_block(n)
    gyro, accel = block.gyro_raw_lsb.astype(np.int64), block.accel_raw_lsb.astype(np.int64)
    bias = tuple(float(v) for v in gyro.mean(axis=0) / 14.375)
    offset = tuple(float(v) for v in accel.mean(axis=0) / 256.0 - np.array([0.0, 0.0, 1.0]))
    return TuneInputs(CountsInMemory(gyro, accel), TS, 14.375, 256.0, bias, offset), bias, offset  # type: ignore[arg-type]


@pytest.mark.slow
def test_the_tracking_winner_follows_true_motion_better_than_the_paper_within_its_sigma() -> None:
    inp, bias, offset = _inputs(seed=11, n=60_000)  # ten stationary minutes to tune on
    grid = load_grid(None)
    variants = prefilter_manoeuvres(inp, grid)
    cands = candidates([evaluate_b(variants, b) for b in grid.b], variants)
    paper = candidate_at(cands, 0.985, 5, 5, 5, 5)
    choice = choose_tracking(cands, paper)
    w = choice.winner
    assert w.sigma_pitch_deg <= paper.sigma_pitch_deg and w.sigma_roll_deg <= paper.sigma_roll_deg
    assert w.gyro_delay_s <= paper.gyro_delay_s + 1e-12 and w.accel_delay_s <= paper.accel_delay_s + 1e-12
    best = min((c for c in cands if c.sigma_pitch_deg <= paper.sigma_pitch_deg), key=lambda c: c.tracking_deg)
    assert (w.tracking_deg <= paper.tracking_deg and tied_with(best, w)) or w == best

    # motion it never saw: another board of the profile (seed 12), the simulator's own truth
    block = SensorSimulator(load_profile("paper"), seed=12, motion=MOTION).next_block(12_000)
    skip = int(5 / TS)

    def true_error(c: Candidate) -> float:
        params = FilterParams(c.b, *c.windows, gyro_bias_dps=bias, accel_offset_g=offset, ts_s=TS)
        out = run_chain(params, block.gyro_raw_lsb, block.accel_raw_lsb)
        e = np.concatenate(
            [out.pitch_deg[skip:] - block.true_pitch_deg[skip:], out.roll_deg[skip:] - block.true_roll_deg[skip:]]
        )
        return float(np.sqrt(np.mean(np.square(e))))

    paper_error, winner_error = true_error(paper), true_error(w)
    assert winner_error < 0.8 * paper_error
    SUMMARY.append(
        f"tune --objective tracking, paper board (10 min, seed 11): winner b {w.b:g} "
        f"{'/'.join(map(str, w.windows))}, sigma {w.sigma_pitch_deg:.4f} <= {paper.sigma_pitch_deg:.4f} deg, "
        f"manoeuvre-set error {w.tracking_deg:.3f} vs paper {paper.tracking_deg:.3f} deg; on motion it never saw "
        f"({MOTION}): true-angle RMS {winner_error:.3f} vs paper {paper_error:.3f} deg"
    )


@pytest.mark.parametrize("budget_ms", [0.0, 20.0])
def test_per_path_delay_budgets_bind(budget_ms: float) -> None:
    inp, _, _ = _inputs(seed=3, n=20_000)
    grid = load_grid(None)
    variants = prefilter_manoeuvres(inp, grid)
    cands = candidates([evaluate_b(variants, b) for b in grid.b[::3]], variants)
    paper = candidate_at(cands, 0.985, 5, 5, 5, 5) if any(c.b == 0.985 for c in cands) else cands[0]
    choice = choose_tracking(cands, paper, max_gyro_delay_s=budget_ms / 1000, max_sigma_deg=10.0)
    assert choice.winner.gyro_delay_s <= budget_ms / 1000 + 1e-12
    assert choice.winner.accel_delay_s <= paper.accel_delay_s + 1e-12
    assert dict(choice.budgets)["max_gyro_delay_s"] == budget_ms / 1000
