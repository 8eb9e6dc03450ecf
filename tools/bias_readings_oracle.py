"""What one bias interval could do on issue 33's three populations if it knew how they were drawn.

The product's interval (hilstation/calib/noise_posterior.py, readings from calib/readings.py) must hold on a
flicker-dominated, a random-walk-dominated and a mixed population of one-hour records (tests/calib/
populations.py) with one rule: a board does not say which population it came from. This script runs, per
axis, the same tempered Allan likelihood over a grid of B and K under two priors no tool has:

- "own prior": the population's own draw (log-uniform B and K over its ranges, its conditions on the terms
  of the mean's variance, B = 0 for the walk population). A different rule per population: the record's own
  limit for that population.
- "one prior": an equal mixture of the three draws, the Bayes rule of a tool that must serve all three
  with one interval. Its coverage averages 95% over the three; what it gives each population is what any
  single rule built on this likelihood trades between them.

Each prints coverage, median half-width / correct and the share below half the correct width, per
population and seed, beside the product's.

With --theo1: whether the longest taus tell a walk from flicker where the product's readings cannot, with Theo1
(Howe and Tasset; NIST SP 1065), which reaches 0.75 T where the Allan variance stops at T / 4. For the flicker and walk
populations' axes of each reading, how well four statistics tell the walk population's axes from the
flicker one's (the AUC: 0.5 not at all, 1 always): the Allan variance at T/4 over the white level there, its
rise from T/16, Theo1 at 0.75 T over the white level, its rise from 0.25 T (1 s bin means).

    .venv/bin/python tools/bias_readings_oracle.py [--seeds 1 2 3] [--records 200] [--theo1]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import numpy.typing as npt

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hilstation.calib.allan import FLICKER_AVAR, AllanCurve, overlapping_avar
from hilstation.calib.gyro import GyroAxis, gyro_axes
from hilstation.calib.noise_posterior import mixture_half_width, posterior_weights
from tests.calib.populations import DRAW, DURATION_S, LSB_PER_DPS, TS_S, figures, population, records
from tests.calib.truth import GyroTruth

F64 = npt.NDArray[np.float64]
STEP = 0.05  # decades between grid points
B_LOG10 = (-3.5, -2.3)  # the flicker and mixed populations' B (tests/calib/populations.py)
K_LOG10 = {"flicker": (-6.0, -4.0), "walk": (-5.5, -3.7), "mixed": (-5.5, -3.7)}
B_GRID = np.concatenate([[0.0], 10 ** np.arange(B_LOG10[0], B_LOG10[1] + 1e-9, STEP)])
K_GRID = 10 ** np.arange(-6.0, -3.7 + 1e-9, STEP)


def _inside(values: F64, span: tuple[float, float]) -> F64:
    logs = np.log10(np.maximum(values, 1e-300))
    return np.asarray((values > 0) & (logs >= span[0] - 1e-9) & (logs <= span[1] + 1e-9), dtype=np.float64)


def prior(kind: str, n2: float) -> F64:
    """The population's draw over the (B, K) grid given the fitted N^2 (its conditions involve N), sums to 1."""
    b2, k2 = np.meshgrid(B_GRID**2, K_GRID**2, indexing="ij")
    white, flick, walk = n2 / DURATION_S, FLICKER_AVAR * b2, k2 * DURATION_S / 3
    k_in = _inside(np.sqrt(k2), K_LOG10[kind])
    if kind == "walk":
        p = (b2 == 0) * k_in * (walk >= 3 * white)
    elif kind == "flicker":
        p = _inside(np.sqrt(b2), B_LOG10) * k_in
    else:
        largest = np.maximum(np.maximum(white, flick), walk)
        p = _inside(np.sqrt(b2), B_LOG10) * k_in * (np.minimum(flick, walk) >= largest / 3)
    total = float(p.sum())
    return np.asarray(p / total if total > 0 else p, dtype=np.float64)


def half_width(curve: AllanCurve, prior_weights: F64, q2: float, n2: float) -> float:
    """The interval's half-width under the product's own tempered Allan likelihood over the grid (posterior_weights
    of calib/noise_posterior.py, Q and N at the fit) times prior_weights (the grid's shape)."""
    b2, k2, likelihood = posterior_weights(curve, q2, n2, B_GRID, K_GRID)
    # floored: a prior whose whole support the curve rules out still gives a (wide) interval, not 0 / 0
    post = np.maximum(likelihood, 1e-300) * prior_weights
    return mixture_half_width((b2, k2, post / post.sum()), q2, n2, DURATION_S, 0.95)


def oracle_axes(axes: list[tuple[GyroAxis, GyroTruth]], kind: str, mixture: bool) -> list[tuple[GyroAxis, GyroTruth]]:
    """The axes with bias_ci95_dps replaced by the oracle's half-width (own prior, or the equal mixture)."""
    out = []
    for g, t in axes:
        q2, n2 = g.fit.coefficients["Q"] ** 2, g.fit.coefficients["N"] ** 2
        w = np.mean([prior(k, n2) for k in DRAW], axis=0) if mixture else prior(kind, n2)
        h = half_width(g.curve, w, q2, n2)
        out.append((replace(g, bias_ci95_dps=h), t))
    return out


def theo1(phase_s: F64, m: int) -> float:
    """Theo1 (squared rate units) of phase_s (rate x s, one point a second) at tau = 0.75 m s, m even."""
    n, half = phase_s.size, m // 2
    i = np.arange(0, n - m)
    total = 0.0
    for d in range(half):
        a = (phase_s[i] - phase_s[i - d + half]) + (phase_s[i + m] - phase_s[i + d + half])
        total += float(np.dot(a, a)) / (half - d)
    return total / (0.75 * (n - m) * m * m)


def long_tau_statistics(rates_dps: F64, n2: F64) -> list[tuple[float, float, float, float]]:
    """Per axis of rates_dps (N, 3) at TS_S, with its fitted N^2: the Allan variance at T/4 over the white
    level, its rise from T/16, Theo1 at 0.75 T over the white level, its rise from 0.25 T."""
    per_s = round(1 / TS_S)
    bins = rates_dps[: rates_dps.shape[0] // per_s * per_s].reshape(-1, per_s, 3).mean(axis=1)
    t_s = bins.shape[0]
    out = []
    allan = overlapping_avar(bins, 1.0, np.array([t_s // 4, t_s // 16]))  # (2, 3)
    for j in range(3):
        phase = np.concatenate([[0.0], np.cumsum(bins[:, j] - bins[:, j].mean())])
        a_long, a_short = float(allan[0, j]), float(allan[1, j])
        th_long, th_short = theo1(phase, t_s), theo1(phase, t_s // 3 // 2 * 2)
        out.append(
            (a_long / (n2[j] / (t_s // 4)), a_long / a_short, th_long / (n2[j] / (0.75 * t_s)), th_long / th_short)
        )
    return out


def auc(low: F64, high: F64) -> float:
    """The chance that a draw of `high` exceeds one of `low` (ties half)."""
    return float(np.mean(low[:, None] < high[None, :]) + 0.5 * np.mean(low[:, None] == high[None, :]))


def theo1_table(seed: int, count: int) -> None:
    stats: dict[tuple[str, str], list[tuple[float, float, float, float]]] = {}
    for kind in ("flicker", "walk"):
        for rates, _ in records(kind, seed, count):
            axes = gyro_axes(rates, TS_S, LSB_PER_DPS)
            n2 = np.array([g.fit.coefficients["N"] ** 2 for g in axes])
            for g, row in zip(axes, long_tau_statistics(rates, n2), strict=True):
                stats.setdefault((kind, g.bias_reading.value), []).append(row)
    names = ("Allan T/4 over white", "Allan T/16 -> T/4", "Theo1 0.75 T over white", "Theo1 0.25 T -> 0.75 T")
    for reading in sorted({r for _, r in stats}):
        flick, walk = (np.array(stats.get((k, reading), [])) for k in ("flicker", "walk"))
        if not len(flick) or not len(walk):
            continue
        cells = [f"{name} {auc(flick[:, i], walk[:, i]):.2f}" for i, name in enumerate(names)]
        print(f"seed {seed}, read '{reading}' ({len(flick)} flicker, {len(walk)} walk axes), AUC: " + "; ".join(cells))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--records", type=int, default=200)
    parser.add_argument("--theo1", action="store_true", help="the long-tau statistics' table instead")
    args = parser.parse_args()
    if args.theo1:
        for seed in args.seeds:
            theo1_table(seed, args.records)
        return 0
    print("coverage / median half-width over correct / below 0.5; table: flicker 93-97% / 0.8-1.3 / <= 2%, walk")
    print("and mixed 92-97% / 0.8-1.5 / <= 2%")
    for kind in DRAW:
        for seed in args.seeds:
            axes = population(kind, seed, args.records)
            cells = []
            for name, rows in (
                ("product", axes),
                ("own prior", oracle_axes(axes, kind, mixture=False)),
                ("one prior", oracle_axes(axes, kind, mixture=True)),
            ):
                coverage, median, below = figures(rows)
                cells.append(f"{name} {coverage:.1%} / {median:.2f} / {below:.1%}")
            print(f"{kind:8s} seed {seed} ({len(axes)} axes): " + "; ".join(cells), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
