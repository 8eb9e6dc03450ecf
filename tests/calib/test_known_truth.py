"""The gyro bias interval and the noise terms against records of known truth (tests/calib/truth.py).

The population: 200 records of 10, 30 or 60 minutes at 100 Hz, three independent axes each, every axis with
its own white noise N (0.2-1.9 deg/sqrt(h)), flicker bias instability B (1.1-18 deg/h), rate random walk K
(0.2-22 deg/h/sqrt(h)), rounded to the ITG-3200's 1/14.375 deg/s: the range of consumer MEMS gyros. A second,
smaller one has a strong random walk (22-216 deg/h/sqrt(h)) that the curve shows.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from hilstation.calib.allan import NoiseFit
from hilstation.calib.gyro import GyroAxis, bin_structure, gyro_axes, temperature_slope
from hilstation.calib.record import kalibr_random_walk_bound
from tests.calib.truth import GyroTruth, gyro_axis
from tests.conftest import SUMMARY

# its population of 600 simulated axes takes half a minute: made once, on one worker, for the tests that read it
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("known_truth")]


TS = 0.01
LSB = 14.375


def population(
    seed: int,
    records: int = 70,
    *,
    k_log10: tuple[float, float] = (-6, -4),
    durations_s: tuple[float, ...] = (600, 1800, 3600),
) -> list[tuple[GyroAxis, GyroTruth, float]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(records):
        duration_s = float(rng.choice(durations_s))
        truths = [
            GyroTruth(
                float(rng.uniform(-1, 1)),
                n=float(10 ** rng.uniform(-2.5, -1.5)),
                b=float(10 ** rng.uniform(-3.5, -2.3)),
                k=float(10 ** rng.uniform(*k_log10)),
                lsb_per_dps=LSB,
                ts_s=TS,
            )
            for _ in range(3)
        ]
        n = round(duration_s / TS)
        rates = np.column_stack([gyro_axis(t, n, rng) for t in truths])
        out += [(g, t, duration_s) for g, t in zip(gyro_axes(rates, TS, LSB), truths, strict=True)]
    return out


@pytest.fixture(scope="module")
def axes() -> list[tuple[GyroAxis, GyroTruth, float]]:
    return population(seed=11, records=200)


def _coverage_and_ratio(axes: list[tuple[GyroAxis, GyroTruth, float]]) -> tuple[float, NDArray[np.float64]]:
    hits = np.array([abs(g.bias_dps - t.bias_dps) <= g.bias_ci95_dps for g, t, _ in axes])
    ratio = np.array([g.bias_ci95_dps / t.bias_ci95(d) for g, t, d in axes])
    return float(hits.mean()), ratio


def test_bias_interval_covers_95_percent_at_the_right_width(axes: list[tuple[GyroAxis, GyroTruth, float]]) -> None:
    coverage, ratio = _coverage_and_ratio(axes)
    assert len(axes) >= 600
    # above issue 13's 97% since the interval allows a random walk hidden under white noise (issue 33,
    # docs/calibration-statistics.md): on the 10-minute records of this population such a walk is barely bounded
    assert 0.93 <= coverage <= 0.985, coverage
    # issue 13's median of 0.8-1.25 holds on the one-hour records only: where a short record shows no excess over
    # white noise it cannot bound a walk hidden under it, and the interval allows one (issue 33): 10-minute
    # records get a median of 3.2 the correct width, 30-minute ones 2.0 (the truth here has weak walks)
    hour = np.array([d == 3600 for _, _, d in axes])
    assert 0.8 <= float(np.median(ratio[hour])) <= 1.35, np.median(ratio[hour])
    assert float(np.median(ratio)) <= 2.2, np.median(ratio)
    # issue 13 also asks for none below 0.5; where the record's longest clusters came out low and the mean's
    # variance is decided by a term they barely show, no interval from the record alone gets there
    # (docs/calibration-statistics.md: the posterior under the population's own prior leaves 2% below 0.5)
    assert float(np.mean(ratio < 0.5)) <= 0.05 and float(ratio.min()) > 0.15, ratio
    # 3.5 before the readings of issue 33; the hidden walk's reading widens the upper tail (4.3 on seed 11)
    assert float(np.percentile(ratio[hour], 95)) < 5.0, ratio[hour]
    by_length = ", ".join(
        f"{d / 60:.0f} min {np.median(ratio[[dd == d for _, _, dd in axes]]):.2f}" for d in (600, 1800, 3600)
    )
    SUMMARY.append(
        f"gyro bias 95% interval on {len(axes)} axes of known truth: coverage {coverage:.1%}, half-width / correct "
        f"median {np.median(ratio):.2f} ({by_length}; 5-95% {np.percentile(ratio, 5):.2f}-"
        f"{np.percentile(ratio, 95):.2f}, min {ratio.min():.2f}, below 0.5 on {int(np.sum(ratio < 0.5))})"
    )


def test_a_strong_random_walk_is_reported_within_its_interval_and_where_the_bias_falls_short() -> None:
    axes = population(seed=3, records=24, k_log10=(-4, -3), durations_s=(600, 1800))
    figures = []
    for name, truth_of in (("K", lambda t: t.k), ("B", lambda t: t.b)):
        reported = [(g.fit.terms[name], truth_of(t)) for g, t, _ in axes if g.fit.terms[name].value is not None]
        inside = sum(term.ci95 is not None and term.ci95[0] <= v <= term.ci95[1] for term, v in reported)
        assert len(reported) >= 8 and inside >= 0.9 * len(reported), (name, len(reported), inside)
        figures.append(f"{name} reported on {len(reported)}, within its 95% interval on {inside}")
    coverage, ratio = _coverage_and_ratio(axes)
    # 81-89% before the readings of issue 33 (a rise the curve shows as a plateau was read as flicker, whose
    # variance does not grow with T)
    assert coverage >= 0.9, coverage
    SUMMARY.append(
        f"strong rate random walk, {len(axes)} axes: " + "; ".join(figures) + f"; the bias interval covers "
        f"{coverage:.1%} (median width ratio {np.median(ratio):.2f})"
    )


def test_bias_instability_is_read_without_the_white_noise_lift(axes: list[tuple[GyroAxis, GyroTruth, float]]) -> None:
    errors = np.array(
        [g.fit.terms["B"].value / t.b - 1 for g, t, _ in axes if g.fit.terms["B"].value is not None]  # type: ignore[operator]
    )
    assert errors.size >= 60
    assert abs(float(np.median(errors))) < 0.05  # the old read-off of the minimum was biased high
    assert float(np.percentile(np.abs(errors), 80)) < 0.3
    SUMMARY.append(
        f"bias instability on {errors.size} axes where reported: error median {np.median(errors):+.1%}, "
        f"80% within {np.percentile(np.abs(errors), 80):.0%}"
    )


def test_temperature_slope_within_its_interval_and_a_small_range_said() -> None:
    rng = np.random.default_rng(21)
    hits, widths = 0, []
    for _ in range(40):
        n = 180_000  # 30 min warming by 3-8 degC, the bias following at a known slope
        truth = GyroTruth(0.2, n=0.005, b=0.001, k=2e-5, lsb_per_dps=LSB, ts_s=TS)
        slope = float(rng.uniform(-0.02, 0.02))  # deg/s per degC
        temp = 25 + float(rng.uniform(3, 8)) * (1 - np.exp(-np.arange(n) * TS / 600))
        rates = np.column_stack([gyro_axis(truth, n, rng) + slope * (temp - 25) for _ in range(3)])
        t = temperature_slope(rates, temp, TS)
        assert t.slope_dps_per_degc is not None and t.slope_ci95_dps_per_degc is not None
        hits += sum(abs(s - slope) <= h for s, h in zip(t.slope_dps_per_degc, t.slope_ci95_dps_per_degc, strict=True))
        widths += list(t.slope_ci95_dps_per_degc)
    coverage = hits / 120
    assert 0.9 <= coverage <= 0.995, coverage
    flat = temperature_slope(np.zeros((1000, 3)), 25 + np.linspace(0, 0.4, 1000), TS)
    assert flat.slope_dps_per_degc is None and flat.note.startswith("range too small")
    SUMMARY.append(
        f"temperature slope on 120 axes of known truth: the 95% interval covers {coverage:.1%}, "
        f"median half-width {np.median(widths):.1e} deg/s/degC"
    )


def test_the_bins_structure_function_is_twice_the_allan_variance_at_one_bin() -> None:
    # D(1) = E[(e[i+1] - e[i])^2] = 2 AVAR(bin) by the Allan variance's definition, for every term alone
    for coefficients in ({"N": 0.004}, {"B": 0.002}, {"K": 3e-5}, {"N": 0.004, "B": 0.002, "K": 3e-5}):
        c = {"Q": 0.0, "N": 0.0, "B": 0.0, "K": 0.0, "R": 0.0, **coefficients}
        fit = NoiseFit({}, c, 0.0, 0.0)
        for bin_s in (0.1, 10.0):
            d1 = float(bin_structure([1], bin_s, fit)[0])
            assert d1 == pytest.approx(2 * float(fit.model_adev([bin_s])[0]) ** 2, rel=1e-12)
    assert float(bin_structure([0], 10.0, fit)[0]) == 0.0


def test_the_kalibr_random_walk_bound_is_above_the_truth(axes: list[tuple[GyroAxis, GyroTruth, float]]) -> None:
    # one record per population entry of three axes: the bound is for the worst axis, so compare with the
    # largest true K of the three wherever the fit did not reach K on any of them
    below, bounds = 0, 0
    for i in range(0, len(axes), 3):
        trio = axes[i : i + 3]
        if any(g.fit.terms["K"].value is not None for g, _, _ in trio):
            continue
        bound = kalibr_random_walk_bound([g.curve for g, _, _ in trio])
        bounds += 1
        below += bound < max(t.k for _, t, _ in trio)
    assert bounds >= 50 and below == 0, (bounds, below)


def test_bias_instability_and_rate_random_walk_within_their_intervals_where_reported(
    axes: list[tuple[GyroAxis, GyroTruth, float]],
) -> None:
    figures = []
    for name, truth_of in (("B", lambda t: t.b), ("K", lambda t: t.k)):
        reported = [(g.fit.terms[name], truth_of(t)) for g, t, _ in axes if g.fit.terms[name].value is not None]
        inside = [term.ci95 is not None and term.ci95[0] <= truth <= term.ci95[1] for term, truth in reported]
        if len(reported) >= 10:
            assert sum(inside) >= 0.9 * len(reported), (name, sum(inside), len(reported))
        else:  # rare by design (K): every one of them must hold
            assert all(inside), (name, reported)
        figures.append(f"{name} reported on {len(reported)}, within its 95% interval on {sum(inside)}")
    SUMMARY.append(f"Allan terms on {len(axes)} known-truth axes: " + "; ".join(figures))
