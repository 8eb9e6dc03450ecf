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

    .venv/bin/python tools/bias_readings_oracle.py [--seeds 1 2 3] [--records 200]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import numpy.typing as npt

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hilstation.calib.allan import FLICKER_AVAR, AllanCurve
from hilstation.calib.gyro import GyroAxis
from hilstation.calib.noise_posterior import mixture_half_width
from hilstation.calib.readings import points_per_octave
from tests.calib.populations import DRAW, DURATION_S, figures, population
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


def log_likelihood(curve: AllanCurve, q2: float, n2: float) -> F64:
    """The posterior's tempered Allan likelihood (calib/noise_posterior.py) over the grid, Q and N at the fit."""
    tau, avar = curve.tau_s, curve.adev**2
    b2, k2 = np.meshgrid(B_GRID**2, K_GRID**2, indexing="ij")
    model = (3 * q2 / tau**2 + n2 / tau)[None, None, :] + FLICKER_AVAR * b2[..., None] + k2[..., None] * (tau / 3)
    model = np.maximum(model, 1e-300)
    shape = curve.edf / (2 * points_per_octave(tau))
    return np.asarray(np.sum(shape * (-np.log(model) - avar / model), axis=-1), dtype=np.float64)


def half_width(log_l: F64, weights: F64, q2: float, n2: float) -> float:
    b2, k2 = np.meshgrid(B_GRID**2, K_GRID**2, indexing="ij")
    log_post = np.where(weights > 0, log_l + np.log(np.maximum(weights, 1e-300)), -np.inf)
    post = np.exp(log_post - log_post.max())
    return mixture_half_width((b2, k2, post / post.sum()), q2, n2, DURATION_S, 0.95)


def oracle_axes(axes: list[tuple[GyroAxis, GyroTruth]], kind: str, mixture: bool) -> list[tuple[GyroAxis, GyroTruth]]:
    """The axes with bias_ci95_dps replaced by the oracle's half-width (own prior, or the equal mixture)."""
    out = []
    for g, t in axes:
        q2, n2 = g.fit.coefficients["Q"] ** 2, g.fit.coefficients["N"] ** 2
        w = np.mean([prior(k, n2) for k in DRAW], axis=0) if mixture else prior(kind, n2)
        h = half_width(log_likelihood(g.curve, q2, n2), w, q2, n2)
        out.append((replace(g, bias_ci95_dps=h), t))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--records", type=int, default=200)
    args = parser.parse_args()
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
