"""What the best interval from the record alone could do on the known-truth population (issue 13).

The gyro bias interval (hilstation/calib/noise_posterior.py) is the posterior predictive one under a
scale-invariant prior over four decades below what the Allan curve allows. This script runs the same
computation with the population's own prior instead (log-uniform over exactly the B and K ranges the records
were drawn from: knowledge no tool has) and prints coverage and width figures beside the product's. If even
that oracle leaves axes below half the correct width, the limit is the record's, not the method's.

    .venv/bin/python tools/bias_interval_oracle.py [seed] [records]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hilstation.calib.noise_posterior import GRID, mean_half_width
from tests.calib.test_known_truth import population


def figures(name: str, hits: np.ndarray, ratio: np.ndarray) -> str:
    return (
        f"{name}: coverage {hits.mean():.1%}, half-width / correct median {np.median(ratio):.2f} "
        f"(5-95% {np.percentile(ratio, 5):.2f}-{np.percentile(ratio, 95):.2f}, min {ratio.min():.2f}, "
        f"below 0.5 on {int(np.sum(ratio < 0.5))} of {ratio.size})"
    )


def main() -> None:
    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 11
    records = int(sys.argv[2]) if len(sys.argv) > 2 else 100
    axes = population(seed, records)  # B 10^-3.5..10^-2.3 deg/s, K 10^-6..10^-4 deg/s/sqrt(s)
    b = np.logspace(-3.5, -2.3, GRID)
    k = np.logspace(-6.0, -4.0, GRID)
    product, oracle = [], []
    for g, t, d in axes:
        q2, n2 = g.fit.coefficients["Q"] ** 2, g.fit.coefficients["N"] ** 2
        h = mean_half_width(g.curve, q2, n2, d, b=b, k=k)
        correct = t.bias_ci95(d)
        err = abs(g.bias_dps - t.bias_dps)
        product.append((err <= g.bias_ci95_dps, g.bias_ci95_dps / correct))
        oracle.append((err <= h, h / correct))
    for name, rows in (("product", product), ("oracle prior", oracle)):
        arr = np.array(rows, dtype=float)
        print(figures(name, arr[:, 0], arr[:, 1]))


if __name__ == "__main__":
    main()
