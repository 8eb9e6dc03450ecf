"""The second fusion stage (fusion 1: the complementary filter with a gyro-bias integrator) in the tuner:
its paths, its grid, and its comparison with the paper's filter on the same objective."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hilstation.errors import UsageError
from hilstation.tune.choice import non_dominated, pareto
from hilstation.tune.fusion import Fusion
from hilstation.tune.grid import parse_grid
from hilstation.tune.response import paths
from hilstation.tune.search import candidates, evaluate, prefilter_manoeuvres, settings_of
from tests.conftest import SUMMARY, hilstation, sim_capture_once
from tests.tune.test_tune import white_record

GRID = {
    "b": [0.98, 0.985, 0.99],
    "gyro_median_len": [1, 5],
    "gyro_avg_len": [1, 5],
    "accel_median_len": [1, 5],
    "accel_avg_len": [1, 5, 9],
}


@pytest.mark.parametrize("ki", [0.01, 0.3, 3.0])
def test_the_paths_are_complementary_and_reject_a_constant_bias(ki: float) -> None:
    f = np.logspace(-3, np.log10(49.9), 200)
    g, a = paths(0.985, (1, 1, 1, 1), 0.01, f, ki)
    assert np.abs(g + a - 1).max() < 1e-9  # the true angle passes unchanged
    path = Fusion(0.985, ki).paths(0.01)
    assert sum(path.num_gyro) == 0.0  # no gain at 0 Hz from the rate: a constant bias leaves the angle alone
    assert Fusion(0.985, 0.0).paths(0.01).den == (1.0, -float(np.float32(0.985)))  # ki 0 is the paper's filter


def test_the_grid_takes_ki_in_the_schemas_range_with_the_papers_zero() -> None:
    assert parse_grid(GRID, "g").ki == (0.0,)  # a grid without ki: the paper's filter only
    assert parse_grid({**GRID, "ki": [0.1, 0, 0.01]}, "g").ki == (0.0, 0.01, 0.1)
    assert parse_grid({**GRID, "ki": [0.1, 0, 0.01]}, "g").size == 3 * 2 * 2 * 2 * 3 * 3
    with pytest.raises(UsageError, match=r"must include the paper's value 0\.0"):
        parse_grid({**GRID, "ki": [0.1]}, "g")
    with pytest.raises(UsageError, match=r"ki = 11 is outside \[0, 10\] 1/s\^2"):
        parse_grid({**GRID, "ki": [0, 11]}, "g")


@given(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6), st.integers(0, 3)), min_size=1, max_size=80))
@settings(max_examples=200, deadline=None)
def test_the_pareto_sweep_is_the_definition(rows: list[tuple[int, int, int]]) -> None:
    pts = np.array(rows, dtype=float)
    brute = [i for i, p in enumerate(pts) if not np.any(np.all(pts <= p, axis=1) & np.any(pts < p, axis=1))]
    assert non_dominated(pts) == brute


@pytest.fixture(scope="module")
def warming_board(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """20 minutes of the datasheet ITG-3200 + ADXL345 board from power-up: its die warms 4 degC with a 300 s
    time constant and its gyro bias moves with it (0.03, -0.02, 0.045 deg/s per degC)."""
    return sim_capture_once(tmp_path_factory, "itg-20min.mcap", "itg3200-adxl345", "20m")


def _fusion_grid(tmp_path: Path) -> Path:
    grid = tmp_path / "grid.toml"
    grid.write_text(
        "b = [0.97, 0.98, 0.985, 0.99, 0.995]\ngyro_median_len = [1, 3, 5]\ngyro_avg_len = [1, 5]\n"
        "accel_median_len = [1, 5]\naccel_avg_len = [1, 5, 9]\nki = [0.0, 0.03, 0.3]\n"
    )
    return grid


@pytest.mark.slow
@pytest.mark.parametrize("capture", ["paper_hour", "warming_board"])
def test_both_fusion_stages_on_the_same_objective(capture: str, request: pytest.FixtureRequest, tmp_path: Path) -> None:
    """The tuner compares the two stages on the same objective, budgets and record; the winner is the better
    of the two, its record holds its fusion stage and gain, and each stage's best meets the budgets."""
    path = request.getfixturevalue(capture)
    record = tmp_path / "record.json"
    proc = hilstation("tune", str(path), "--grid", str(_fusion_grid(tmp_path)), "--record", str(record), "--json")
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    w, p, budgets = r["winner"], r["paper"], r["budgets"]
    by = r["by_fusion"]
    assert set(by) == {"complementary", "bias_integrator"}
    assert by["complementary"] is not None and by["complementary"]["fusion"] == 0
    for best in (b for b in by.values() if b is not None):
        assert best["sigma_pitch_deg"] <= budgets["max_sigma_pitch_deg"] + 1e-12
        assert best["sigma_roll_deg"] <= budgets["max_sigma_roll_deg"] + 1e-12
        assert best["gyro_delay_s"] <= budgets["max_gyro_delay_s"] + 1e-12
        assert w["tracking_deg"] <= best["tracking_deg"] + 1e-12 or w == best
    assert w in [b for b in by.values() if b is not None]
    params = json.loads(record.read_text())["parameters"]
    assert (params["fusion"], params["cf_ki"]) == (w["fusion"], w["cf_ki"])
    alt = by["bias_integrator"]
    alt_text = (
        "none within the budgets"
        if alt is None
        else f"b {alt['cf_b']} ki {alt['cf_ki']} tracking {alt['tracking_deg']:.3f} sigma {alt['sigma_pitch_deg']:.4f}"
    )
    SUMMARY.append(
        f"tune, both fusion stages, {path.name}: paper tracking {p['tracking_deg']:.3f} sigma "
        f"{p['sigma_pitch_deg']:.4f}/{p['sigma_roll_deg']:.4f}; best fusion 0 b {by['complementary']['cf_b']} tracking "
        f"{by['complementary']['tracking_deg']:.3f} sigma {by['complementary']['sigma_pitch_deg']:.4f}; best fusion 1 "
        f"{alt_text}; winner fusion {w['fusion']}"
    )


def test_bias_integrator_and_a_grid_are_one_choice(tmp_path: Path) -> None:
    proc = hilstation("tune", "x.mcap", "--bias-integrator", "--grid", "g.toml", cwd=tmp_path)
    assert proc.returncode == 2 and "not allowed with argument" in proc.stderr


def test_the_tracking_objectives_front_is_what_a_higher_b_buys_against_what_it_costs() -> None:
    """The tracking objective's front: no candidate is at least as good in tracking error, stationary pitch
    sigma and drift recovery and better in one, and every other candidate is beaten by a member."""
    from tests.tune.test_tune import GRID

    v = prefilter_manoeuvres(white_record(20_000), GRID)
    cands = candidates(evaluate(v, settings_of(GRID)), v)
    front = pareto(cands, "tracking")

    def key(c):  # type: ignore[no-untyped-def]
        return np.array([c.tracking_deg, c.sigma_pitch_deg, c.settling_s])

    def beats(a, b) -> bool:  # type: ignore[no-untyped-def]
        return bool(np.all(key(a) <= key(b)) and np.any(key(a) < key(b)))

    assert [c.tracking_deg for c in front] == sorted(c.tracking_deg for c in front)
    assert not any(beats(o, f) for f in front for o in cands)
    assert all(any(beats(f, o) for f in front) for o in cands if o not in front)
