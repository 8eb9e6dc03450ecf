"""The tune verdict names the trade: every measured quality the chosen combination is worse in than the paper's
configuration, and every pre-filter it turns off, next to what it keeps no worse; a budget it breaks is not
called kept. The CLI prints it and the workflow's result carries it (the TUI shows its brief form)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from hilstation.tune.search import Candidate
from hilstation.tune.verdict import verdict
from tests.conftest import hilstation
from tests.sample_logs import PAPER_10MIN

NAMES = ("steps", "sine 1 Hz")
PAPER = Candidate(
    b=0.985,
    gyro_median_len=5,
    gyro_avg_len=5,
    accel_median_len=5,
    accel_avg_len=5,
    sigma_pitch_deg=0.1663,
    sigma_roll_deg=0.1694,
    track_rms_deg=0.6,
    settling_s=2.63,
    gyro_delay_s=0.04,
    accel_delay_s=0.04,
    tracking_deg=0.638,
    tracking_by_manoeuvre_deg=(0.505, 0.885),
    manoeuvre_names=NAMES,
)


def _like(**changes: object) -> Candidate:
    return dataclasses.replace(PAPER, **changes)  # type: ignore[arg-type]


def test_the_tracking_winner_says_what_it_gives_up_next_to_what_it_keeps() -> None:
    winner = _like(
        b=0.995,
        gyro_median_len=1,
        gyro_avg_len=1,
        accel_median_len=1,
        accel_avg_len=1,
        sigma_pitch_deg=0.1392,
        sigma_roll_deg=0.1372,
        settling_s=7.81,
        gyro_delay_s=0.0,
        accel_delay_s=0.0,
        tracking_deg=0.131,
        tracking_by_manoeuvre_deg=(0.142, 0.130),
    )
    v = verdict(winner, PAPER, "tracking")
    assert v.text == (
        "against the paper's configuration on this capture: stationary pitch sigma 16.3% lower, tracking error 79% "
        "lower, sigma and each path's delay no worse; it gives up: drift recovery (settling) 7.81 s against the "
        "paper's 2.63 s; every pre-filter off (windows 1/1/1/1 against the paper's 5/5/5/5 samples: a spike or "
        "vibration reaches the angle unfiltered)"
    )
    assert v.brief.endswith("; gives up: drift recovery 7.81 s (paper's 2.63 s), every pre-filter off")


def test_a_broken_budget_is_not_called_kept_and_is_named_with_both_values() -> None:
    # --max-sigma relaxed: the winner's roll sigma is worse than the paper's
    winner = _like(b=0.99, sigma_pitch_deg=0.15, sigma_roll_deg=0.2, tracking_deg=0.3)
    v = verdict(winner, PAPER, "tracking")
    assert v.kept is None and "no worse" not in v.text
    assert [c.full for c in v.costs] == ["stationary roll sigma 0.2000 deg against the paper's 0.1694 deg"]


def test_the_stationary_objective_names_each_manoeuvre_it_tracks_worse_and_the_prefilters_it_drops() -> None:
    chosen = _like(gyro_median_len=1, accel_median_len=1, accel_avg_len=9, tracking_by_manoeuvre_deg=(0.6, 0.2))
    v = verdict(chosen, PAPER, "stationary")
    assert v.kept == "settling and delay"
    assert [c.full for c in v.costs] == [
        "tracking on steps 0.600 deg against the paper's 0.505 deg",
        "the gyro median and the accelerometer median off (windows 1/5/1/9 against the paper's 5/5/5/5 samples: "
        "a spike is only averaged, no longer rejected)",
    ]


def test_nothing_worse_is_said_as_such() -> None:
    v = verdict(_like(tracking_deg=0.5, tracking_by_manoeuvre_deg=(0.5, 0.8)), PAPER, "tracking")
    assert v.costs == () and v.text.endswith("sigma and each path's delay no worse; nothing measured is worse")


@pytest.mark.slow
def test_the_cli_verdict_on_the_paper_capture_names_the_drift_recovery_and_the_prefilters(tmp_path: Path) -> None:
    proc = hilstation("tune", str(PAPER_10MIN), "--record", str(tmp_path / "r.json"))
    assert proc.returncode == 0, proc.stderr
    (line,) = [ln for ln in proc.stdout.splitlines() if "against the paper's configuration" in ln]
    assert "sigma and each path's delay no worse; it gives up: drift recovery (settling) 7.81 s against the " in line
    assert "paper's 2.63 s; every pre-filter off (windows 1/1/1/1 against the paper's 5/5/5/5 samples" in line
    # the record (the workflow's result, which the TUI shows) carries the same verdict
    tuning = json.loads((tmp_path / "r.json").read_text())["tuning"]
    assert line.strip() == tuning["verdict"] and tuning["verdict_costs"][0].startswith("drift recovery")
    assert "gives up: drift recovery 7.81 s (paper's 2.63 s), every pre-filter off" in tuning["verdict_brief"]
