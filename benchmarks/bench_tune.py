#!/usr/bin/env python3
"""The grid search against a straightforward loop that runs the filter chain for each combination.

Same data (an hour of the simulated paper board's sensors), same grid. The straightforward loop is timed
on a random sample of the combinations and scaled to the whole grid (running all of them would take many
minutes); both are measured in this run.

    .venv/bin/python benchmarks/bench_tune.py [--quick]
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing
import random
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hilstation.bench import tune as tune_cmd
from hilstation.bench.tune import load_grid
from hilstation.filters import FilterParams, run_chain
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorSimulator
from hilstation.tune.search import TuneInputs, candidates, prepare


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="six minutes of samples instead of an hour")
    args = parser.parse_args()
    n = 36_000 if args.quick else 360_000
    block = SensorSimulator(load_profile("paper"), seed=1).next_block(n)
    gyro = block.gyro_raw_lsb.astype(np.int64)
    accel = block.accel_raw_lsb.astype(np.int64)
    inp = TuneInputs(gyro, accel, 0.01, 14.375, 256.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    grid = load_grid(None)

    runs = []
    for _ in range(3):
        start = time.perf_counter()
        variants = prepare(inp, grid)
        tune_cmd._SHARED["variants"] = variants
        with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as pool:
            results = list(pool.map(tune_cmd.work, grid.b))
        cands = candidates(results, variants)
        runs.append(time.perf_counter() - start)
    ours = statistics.median(runs)

    combos = list(
        itertools.product(grid.b, grid.gyro_median_len, grid.gyro_avg_len, grid.accel_median_len, grid.accel_avg_len)
    )
    sample = random.Random(1).sample(combos, 8 if args.quick else 12)
    per = []
    for b, gm, ga, am, aa in sample:
        t0 = time.perf_counter()
        out = run_chain(
            FilterParams(b=b, gyro_median_len=gm, gyro_avg_len=ga, accel_median_len=am, accel_avg_len=aa), gyro, accel
        )
        float(np.std(out.pitch_deg))
        per.append(time.perf_counter() - t0)
    loop = statistics.median(per) * len(combos)
    print(f"grid: {len(cands)} combinations over {n / 360_000:.2f} h of 100 Hz samples")
    print(f"hilstation tune search (2 processes)      {ours:8.2f} s (median of {len(runs)})")
    print(
        f"straightforward loop, one chain per combo {loop:8.1f} s (median of {len(sample)} timed, x {len(combos)})"
        f"   ratio {loop / ours:6.1f}x"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
