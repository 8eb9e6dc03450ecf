"""The Pareto front of the tuner's candidates (pure): the combinations no other beats on every one of the
objective's three axes, lower being better in each."""

from __future__ import annotations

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
