"""The thermal watch on synthetic runs (tests/bench/thermal_run.py): T and dT/dt, still or moving, the coverage,
the verdict with what is missing, ArduPilot's end rule, overlapping windows, a clock that restarts, bounded memory;
and its verdict beside the fit's on the same samples."""

from __future__ import annotations

import numpy as np
import pytest

from hilstation.bench.thermal_watch import (
    END_WINDOW_S,
    SHADES,
    ThermalWatch,
    WatchState,
    coverage_row,
    shade,
    shade_legend,
)
from hilstation.calib.calibrate import SETTLE_S
from hilstation.calib.thermal import MAX_RAMP_DEGC_PER_MIN, MIN_STILL_S, fit_thermal
from tests.bench.thermal_run import Run, chamber

RAMP = [(0.0, 5.0), (900.0, 25.0)]  # 1.33 degC/min for 15 minutes
HEAT_COOL = [(0.0, 5.0), (1500.0, 45.0), (1800.0, 45.0), (3300.0, 5.0)]  # the simulator's heat-cool preset


def live(run: Run, window_s: float = 10.0, step_s: float = 2.5, watch: ThermalWatch | None = None) -> ThermalWatch:
    """The run fed as a live view feeds it: the last window_s, every step_s (each window overlaps the last)."""
    watch = watch or ThermalWatch()
    end = float(run.time_s[-1])
    at = float(run.time_s[0])
    while at <= end + step_s:
        w = run.window(at - window_s, at)
        watch.add(w.time_s, w.temp_degc, w.gyro_dps, w.accel_g)
        at += step_s
    return watch


def whole(run: Run) -> WatchState:
    watch = ThermalWatch()
    watch.add(run.time_s, run.temp_degc, run.gyro_dps, run.accel_g)
    return watch.state()


def test_a_still_ramp_gives_t_the_ramp_the_range_and_enough() -> None:
    run = chamber(RAMP)
    s = live(run).state()
    assert s.temp_degc == pytest.approx(25.0, abs=0.1)
    assert s.ramp_degc_per_min == pytest.approx(20.0 / 15.0, abs=0.05)
    assert s.still is True and s.still_for_s == pytest.approx(900.0, abs=2.0)
    assert s.watched_s == pytest.approx(900.0, abs=2.0)
    assert s.t_min_degc == pytest.approx(5.0, abs=0.2) and s.t_max_degc == pytest.approx(25.0, abs=0.2)
    assert s.holes == () and s.ramp_max_degc_per_min == pytest.approx(1.33, abs=0.1)
    assert s.still_s == pytest.approx(900.0, abs=2.0)
    assert s.missing == () and s.enough and not s.ended
    # each degree of the ramp holds 45 s of still seconds: the fourth shade
    row, per_char = coverage_row(s.coverage, 80)
    assert per_char == 1.0 and len(row) == len(s.coverage.still_s) == 20
    assert set(row) == {SHADES[3]} and s.coverage.still_s[10] == pytest.approx(45.0, abs=3.0)
    assert s.coverage.lo_degc == 5.0 and s.coverage.hi_degc == 25.0


def test_overlapping_windows_count_each_sample_once() -> None:
    run = chamber(RAMP)
    a, b = live(run).state(), whole(run)
    assert a.coverage == b.coverage and a.still_s == b.still_s and a.range_degc == pytest.approx(b.range_degc)
    watch = ThermalWatch()
    windows = (run.window(0, 500.0), run.window(490.0, 900.0), run.window(800.0, 900.0), run)
    taken = sum(watch.add(w.time_s, w.temp_degc, w.gyro_dps, w.accel_g) for w in windows)
    assert taken == run.time_s.size


def test_the_board_moved_in_the_middle_leaves_a_hole_and_says_so() -> None:
    moved = [(400.0, 560.0)]  # 160 s of motion at 1.33 degC/min: 3.6 degC without a still second
    run = chamber(RAMP, moved=moved)
    during = live(run.window(0, 500.0)).state()
    assert during.still is False and 90.0 <= during.still_for_s <= 102.0  # moving since 400 s
    s = live(run).state()
    assert s.still is True
    assert len(s.holes) == 1
    lo, hi = s.holes[0]
    assert lo == pytest.approx(5 + 400 / 45, abs=0.5) and hi == pytest.approx(5 + 560 / 45, abs=0.5)
    assert any(m.startswith("a hole") for m in s.missing) and not s.enough
    row, _ = coverage_row(s.coverage, 80)
    first_empty = int(np.ceil(lo)) - int(s.coverage.lo_degc)
    assert row[first_empty] == SHADES[0] and row[first_empty + 1] == SHADES[0]
    # the settling margin beside the motion is not still either: fewer still seconds than the motion took out
    assert s.still_s <= 900.0 - 160.0 - 2 * SETTLE_S + 1.0
    # the fit on the still samples (motion and its margin left out, as calibrate does) says the same
    fit = fit_thermal(*_still(run, moved))
    assert not fit.enough and any("no still samples between" in n for n in fit.notes)


def test_a_ramp_too_fast_and_too_short_are_what_is_missing() -> None:
    fast = live(chamber([(0.0, 5.0), (360.0, 23.0)])).state()  # 3 degC/min for 6 minutes
    assert fast.ramp_degc_per_min == pytest.approx(3.0, abs=0.1)
    assert fast.ramp_max_degc_per_min is not None and fast.ramp_max_degc_per_min > MAX_RAMP_DEGC_PER_MIN
    assert [m.split()[0] for m in fast.missing] == ["ramped", "still"]
    assert fast.still_s < MIN_STILL_S
    small = live(chamber([(0.0, 20.0), (900.0, 26.0)])).state()
    assert small.missing == ("range 6.0 of 10 degC",)


def test_ardupilots_end_rule_after_a_warm_up_not_for_a_run_that_never_rose() -> None:
    warm = [(0.0, 5.0), (900.0, 25.0), (900.0 + END_WINDOW_S + 60.0, 25.2)]
    watch = live(chamber(warm).window(0, 900.0 + END_WINDOW_S - 60.0))
    assert not watch.state().ended and watch.state().hint is None
    s = live(chamber(warm), watch=watch).state()
    assert s.ended and s.hint is not None and "the warm-up has ended" in s.hint
    cooling = live(chamber([(0.0, 25.0), (1500.0, 24.0)])).state()
    assert not cooling.ended


def test_a_clock_that_starts_again_is_carried_on_and_memory_is_bounded() -> None:
    run = chamber(RAMP)
    first, second = run.window(0, 300.0), run.window(300.0, 900.0)
    watch = live(first)
    # the board reset: its clock starts at 0 again while the temperature goes on
    live(Run(second.time_s - 300.0, second.temp_degc, second.gyro_dps, second.accel_g), watch=watch)
    s = watch.state()
    assert s.watched_s == pytest.approx(900.0, abs=3.0) and s.range_degc == pytest.approx(20.0, abs=0.3)
    small = live(run, watch=ThermalWatch(max_cells=120))
    assert small.cells <= 120
    assert small.state().watched_s <= 120.0 and small.state().temp_degc == pytest.approx(25.0, abs=0.1)


def test_samples_before_after_s_and_without_a_temperature_are_left_out() -> None:
    run = chamber(RAMP)
    watch = ThermalWatch(after_s=600.0)
    temp = run.temp_degc.copy()
    temp[-100:] = np.nan
    taken = watch.add(run.time_s, temp, run.gyro_dps, run.accel_g)
    assert taken == int(np.sum(run.time_s > 600.0)) - 100
    with pytest.raises(ValueError, match="gyro_dps and accel_g"):
        watch.add(run.time_s, run.temp_degc, run.gyro_dps[:10], run.accel_g)


def test_an_empty_watch_says_it_has_no_samples() -> None:
    s = ThermalWatch().state()
    assert s.temp_degc is None and s.still is None and not s.enough and s.missing == ("no samples yet",)
    assert coverage_row(s.coverage, 40) == ("", 1.0)


def test_the_watch_agrees_with_the_fit_on_a_heat_cool_run() -> None:
    run = chamber(HEAT_COOL)
    s = live(run, step_s=5.0).state()
    fit = fit_thermal(run.temp_degc, run.time_s, run.gyro_dps, run.accel_g)
    assert s.enough and fit.enough
    assert s.range_degc == pytest.approx(fit.range_degc, abs=0.5)
    assert s.ramp_max_degc_per_min == pytest.approx(fit.ramp_max_degc_per_min, abs=0.1)
    assert s.ended  # 10 minutes after the top of the ramp
    assert set(coverage_row(s.coverage, 80)[0][1:-1]) == {SHADES[4]}  # heating and cooling: 90 s a degree


def test_shades_and_a_row_merged_to_fit_its_width() -> None:
    assert [shade(s) for s in (0.0, 1.0, 8.0, 30.0, 60.0, 1e4)] == [0, 1, 2, 3, 4, 4]
    s = live(chamber(HEAT_COOL), step_s=5.0).state()
    row, per_char = coverage_row(s.coverage, 20)
    assert len(row) <= 20 and per_char == 3.0  # 42 bins of a degree in 20 characters
    assert all(ch in shade_legend() for ch in SHADES)


def _still(run: Run, moved: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    kept = run.without([(a - SETTLE_S, b + SETTLE_S) for a, b in moved])
    return kept.temp_degc, kept.time_s, kept.gyro_dps, kept.accel_g
