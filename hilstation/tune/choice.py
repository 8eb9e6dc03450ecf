"""Choosing among the candidates of a search (pure): the objective's winner within its budgets, the ties
within the statistical uncertainty, the Pareto front, and the candidate of a given configuration.

- choose_stationary: the lowest stationary pitch sigma within settling and delay budgets;
- choose_tracking: the lowest tracking error on the manoeuvre set within stationary sigma and per-path
  delay budgets (settling only when budgeted);
- pareto: the candidates no other beats on every one of the objective's PARETO_AXES.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.tune.search import Candidate

F64 = npt.NDArray[np.float64]


PARETO_AXES = {
    "stationary": ("sigma_pitch_deg", "settling_s", "delay_s"),
    "tracking": ("tracking_deg", "sigma_pitch_deg", "settling_s"),  # the delays are budgeted, not traded
}


def pareto(cands: list[Candidate], objective: str = "stationary") -> list[Candidate]:
    """The non-dominated candidates, lower being better in each of the objective's three PARETO_AXES: the
    stationary objective's (stationary pitch sigma, settling time, delay), sorted by sigma; the tracking
    objective's (tracking error, stationary pitch sigma, drift recovery), sorted by tracking error: what a
    higher b buys (tracking, sigma) against what it costs (drift recovery)."""
    axes = PARETO_AXES[objective]
    pts = np.array([[getattr(c, name) for name in axes] for c in cands])
    keep = non_dominated(pts)
    return sorted((cands[i] for i in keep), key=lambda c: getattr(c, axes[0]))


def non_dominated(pts: F64) -> list[int]:
    """Indices of the rows of pts (N, 3) that no other row dominates (<= in every column, < in one).

    A sweep in lexicographic order: every row that could dominate a row comes before it, so a row is
    dominated when an earlier distinct row has a second value <= its and a third value <= its; the third
    column is ranked and the least second value per rank kept (O(N x ranks); the delays have few values)."""
    if pts.shape[0] == 0:
        return []
    unique, inverse = np.unique(pts, axis=0, return_inverse=True)
    _, rank = np.unique(unique[:, 2], return_inverse=True)
    best = np.full(int(rank.max()) + 1, np.inf)  # least second value seen per third-column rank
    dominated = np.zeros(unique.shape[0], dtype=bool)
    for i in range(unique.shape[0]):  # np.unique sorts the rows lexicographically
        r = rank[i]
        if best[: r + 1].min() <= unique[i, 1]:
            dominated[i] = True
        best[r] = min(best[r], unique[i, 1])
    inverse = np.asarray(inverse).reshape(-1)
    return [k for k in range(pts.shape[0]) if not dominated[inverse[k]]]


@dataclass(frozen=True)
class Choice:
    winner: Candidate
    paper: Candidate
    max_settling_s: float
    max_delay_s: float
    eligible: int
    why: str
    objective: str = "stationary"
    budgets: tuple[tuple[str, float | None], ...] = ()  # name (units in it) -> budget, None = not budgeted
    ties: int = 1  # candidates within the statistical uncertainty of the best tracking error


TIE_SIGMAS = 2.0  # a tracking error within this many standard errors of the best one's is a tie


def tied_with(best: Candidate, other: Candidate) -> bool:
    """other's tracking error is within TIE_SIGMAS standard errors of best's: paired over the noise
    realisations (both saw the same noise), so the noise they share does not count against the difference."""
    d = np.asarray(other.tracking_by_noise_deg) - np.asarray(best.tracking_by_noise_deg)
    if d.size < 2:
        return bool(np.all(np.abs(d) <= 1e-12))
    return float(d.mean()) <= TIE_SIGMAS * float(d.std(ddof=1)) / math.sqrt(d.size) + 1e-15


def choose_tracking(
    cands: list[Candidate],
    paper: Candidate,
    *,
    max_sigma_deg: float | None = None,
    max_gyro_delay_s: float | None = None,
    max_accel_delay_s: float | None = None,
    max_settling_s: float | None = None,
) -> Choice:
    """The lowest tracking error on the manoeuvre set among the combinations whose stationary pitch and roll
    sigma are within max_sigma_deg (default: the paper configuration's, each axis) and whose gyro and
    accelerometer delays are within their budgets (default: the paper's, per path); settling only when
    budgeted. Tracking errors within their statistical uncertainty of the best are ties, broken by the
    lower gyro delay, then the shorter windows."""
    sigma_p = paper.sigma_pitch_deg if max_sigma_deg is None else max_sigma_deg
    sigma_r = paper.sigma_roll_deg if max_sigma_deg is None else max_sigma_deg
    gyro_budget = paper.gyro_delay_s if max_gyro_delay_s is None else max_gyro_delay_s
    accel_budget = paper.accel_delay_s if max_accel_delay_s is None else max_accel_delay_s
    eps = 1e-12
    eligible = [
        c
        for c in cands
        if c.sigma_pitch_deg <= sigma_p + eps
        and c.sigma_roll_deg <= sigma_r + eps
        and c.gyro_delay_s <= gyro_budget + eps
        and c.accel_delay_s <= accel_budget + eps
        and (max_settling_s is None or c.settling_s <= max_settling_s + eps)
    ]
    if not eligible:
        raise ValueError("no combination meets the budgets")
    best = min(eligible, key=lambda c: c.tracking_deg)
    ties = [c for c in eligible if tied_with(best, c)]
    # ties: the lower gyro delay, the shorter windows, then no integrator (the paper's simpler filter)
    winner = min(ties, key=lambda c: (round(c.gyro_delay_s, 9), sum(c.windows), c.ki, c.tracking_deg))
    why = (
        f"lowest tracking error of {len(eligible)} combinations within stationary sigma <= {sigma_p:.4f} deg "
        f"(pitch) / {sigma_r:.4f} deg (roll) and delay <= {1000 * gyro_budget:.0f} ms (gyro) / "
        f"{1000 * accel_budget:.0f} ms (accelerometer)"
    )
    if max_settling_s is not None:
        why += f" and settling <= {max_settling_s:.2f} s"
    if len(ties) > 1:
        why += (
            f"; {len(ties)} are within {TIE_SIGMAS:g} standard errors of the best ({best.tracking_deg:.4f} deg): "
            "the lowest gyro delay, then the shortest windows, of those"
        )
    budgets: tuple[tuple[str, float | None], ...] = (
        ("max_sigma_pitch_deg", sigma_p),
        ("max_sigma_roll_deg", sigma_r),
        ("max_gyro_delay_s", gyro_budget),
        ("max_accel_delay_s", accel_budget),
        ("max_settling_s", max_settling_s),
    )
    return Choice(
        winner,
        paper,
        math.inf if max_settling_s is None else max_settling_s,
        max(gyro_budget, accel_budget),
        len(eligible),
        why,
        "tracking",
        budgets,
        len(ties),
    )


def choose_stationary(
    cands: list[Candidate], paper: Candidate, *, max_settling_s: float | None = None, max_delay_s: float | None = None
) -> Choice:
    """The lowest stationary pitch sigma within the budgets (default: no worse than the paper's config)."""
    settle_budget = paper.settling_s if max_settling_s is None else max_settling_s
    delay_budget = paper.delay_s if max_delay_s is None else max_delay_s
    eligible = [c for c in cands if c.settling_s <= settle_budget + 1e-12 and c.delay_s <= delay_budget + 1e-12]
    if not eligible:
        raise ValueError("no combination meets the budgets")
    winner = min(eligible, key=lambda c: (c.sigma_pitch_deg, c.track_rms_deg))
    runner = sorted(eligible, key=lambda c: c.sigma_pitch_deg)[1:2]
    binding = []
    lower = [c for c in cands if c.sigma_pitch_deg < winner.sigma_pitch_deg]
    if any(c.settling_s > settle_budget for c in lower):
        binding.append(f"settling time {settle_budget:.2f} s")
    if any(c.delay_s > delay_budget for c in lower):
        binding.append(f"delay {1000 * delay_budget:.0f} ms")
    why = (
        f"lowest stationary pitch sigma of {len(eligible)} combinations within settling <= {settle_budget:.2f} s "
        f"and delay <= {1000 * delay_budget:.0f} ms"
    )
    if binding:
        why += f"; lower sigmas exist only beyond the {' and '.join(binding)} budget"
    if runner:
        r = runner[0]
        why += (
            f"; runner-up b {r.b:g}, windows {r.gyro_median_len}/{r.gyro_avg_len}/{r.accel_median_len}/"
            f"{r.accel_avg_len}: {r.sigma_pitch_deg:.4f} deg"
        )
    budgets: tuple[tuple[str, float | None], ...] = (("max_settling_s", settle_budget), ("max_delay_s", delay_budget))
    return Choice(winner, paper, settle_budget, delay_budget, len(eligible), why, "stationary", budgets)


def candidate_at(  # noqa: PLR0917
    cands: list[Candidate], b: float, gm: int, ga: int, am: int, aa: int, ki: float = 0.0
) -> Candidate:
    """The candidate of this b, these windows (gyro median/average, accelerometer median/average) and ki;
    KeyError when the grid has none."""
    for c in cands:
        if (
            math.isclose(c.b, b)
            and math.isclose(c.ki, ki)
            and (c.gyro_median_len, c.gyro_avg_len, c.accel_median_len, c.accel_avg_len) == (gm, ga, am, aa)
        ):
            return c
    raise KeyError("combination not in the grid")
