#!/usr/bin/env python3
"""The tuner's grid search: time and peak memory, against the implementation it replaced and a plain loop.

Same data (the simulated paper board's sensors), same grid, in the same run:
- hilstation's streamed search (tune/stationary.py), 2 worker processes, one per axis;
- the search as it was at commit 9166412 (benchmarks/baseline/search_v0.py: every variant of the whole
  record in memory), 2 worker processes, one per b;
- a straightforward loop that runs the filter chain for each combination, timed on a random sample of the
  combinations and scaled to the whole grid (running all of them would take many minutes).

Each search runs in a fresh process, which reports its median wall time and its peak resident memory (its
own and its workers'). With --day the streamed search also runs on 24 hours of samples, for its memory.

    .venv/bin/python benchmarks/bench_tune.py [--quick] [--day]
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing
import random
import resource
import statistics
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.baseline import search_v0
from hilstation.bench.progress import Cancel, ignore_progress
from hilstation.bench.tune_pool import measure_grid
from hilstation.filters import FilterParams, run_chain
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorSimulator
from hilstation.tune.counts_source import CountsInMemory
from hilstation.tune.grid import Grid
from hilstation.tune.search import TuneInputs, candidates, settings_of

B = (0.95, 0.955, 0.96, 0.965, 0.97, 0.975, 0.978, 0.98, 0.982, 0.984, 0.985, 0.986, 0.988, 0.99, 0.993, 0.995)
WINDOWS = (1, 3, 5, 7, 9)
GRID = Grid(B, WINDOWS, WINDOWS, WINDOWS, WINDOWS)  # 16 x 25 x 25 = 10,000 combinations
QUICK_GRID = Grid(B[::2], (1, 5, 9), (1, 5, 9), (1, 5, 9), (1, 5, 9))  # 8 x 9 x 9 = 648


def record(hours: float) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]:
    sim = SensorSimulator(load_profile("paper"), seed=1)
    n = round(hours * 360_000)
    gyro = np.empty((n, 3), dtype=np.int16)
    accel = np.empty((n, 3), dtype=np.int16)
    for start in range(0, n, 360_000):  # an hour at a time: the generator's own arrays stay small
        block = sim.next_block(min(360_000, n - start))
        gyro[start : start + block.gyro_raw_lsb.shape[0]] = block.gyro_raw_lsb
        accel[start : start + block.gyro_raw_lsb.shape[0]] = block.accel_raw_lsb
    return gyro, accel


def _streamed(gyro: Any, accel: Any, grid: Grid) -> int:
    inp = TuneInputs(CountsInMemory(gyro, accel), 0.01, 14.375, 256.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    results, variants = measure_grid(settings_of(grid), inp, grid, 2, ignore_progress, Cancel())
    return len(candidates(results, variants))


_BASELINE: dict[str, Any] = {}


def _baseline_work(b: float) -> Any:
    v = _BASELINE["variants"]
    return search_v0.evaluate_b(v, b, v.accel_keys)


def _baseline(gyro: Any, accel: Any, grid: Grid) -> int:
    inp = search_v0.TuneInputs(
        gyro.astype(np.int64), accel.astype(np.int64), 0.01, 14.375, 256.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    )
    _BASELINE["variants"] = variants = search_v0.prepare(inp, grid)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as pool:
        results = list(pool.map(_baseline_work, grid.b))
    return len(search_v0.candidates(results, variants))


def measure_here(which: str, hours: float, quick: bool, repeats: int) -> dict[str, float]:
    """In this (fresh) process: the median wall time of `repeats` searches and the peak memory."""
    grid = QUICK_GRID if quick else GRID
    gyro, accel = record(hours)
    fn = _streamed if which == "streamed" else _baseline
    times = []
    combos = 0
    for _ in range(repeats):
        start = time.perf_counter()
        combos = fn(gyro, accel, grid)
        times.append(time.perf_counter() - start)
    peak_kib = max(
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    )
    data_mb = (gyro.nbytes + accel.nbytes) / 2**20
    return {"seconds": statistics.median(times), "peak_mb": peak_kib / 1024, "combos": combos, "data_mb": data_mb}


def measure(which: str, hours: float, quick: bool, repeats: int) -> dict[str, float]:
    args = [sys.executable, __file__, "--measure", which, "--hours", str(hours), "--repeats", str(repeats)]
    out = subprocess.run(args + (["--quick"] if quick else []), capture_output=True, text=True, check=True)
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def plain_loop(hours: float, grid: Grid, sample: int) -> float:
    gyro, accel = record(hours)
    g, a = gyro.astype(np.int64), accel.astype(np.int64)
    combos = list(
        itertools.product(grid.b, grid.gyro_median_len, grid.gyro_avg_len, grid.accel_median_len, grid.accel_avg_len)
    )
    per = []
    for b, gm, ga, am, aa in random.Random(1).sample(combos, sample):
        t0 = time.perf_counter()
        out = run_chain(
            FilterParams(b=b, gyro_median_len=gm, gyro_avg_len=ga, accel_median_len=am, accel_avg_len=aa), g, a
        )
        float(np.std(out.pitch_deg))
        per.append(time.perf_counter() - t0)
    return statistics.median(per) * len(combos)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="six minutes of samples and a 648-combination grid")
    parser.add_argument("--day", action="store_true", help="also the streamed search on 24 h of samples")
    parser.add_argument("--measure", choices=("streamed", "baseline"), help=argparse.SUPPRESS)
    parser.add_argument("--hours", type=float, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--repeats", type=int, default=3, help="runs per search; the median is reported")
    args = parser.parse_args()
    hours = args.hours if args.hours is not None else (0.1 if args.quick else 1.0)
    if args.measure:
        print(json.dumps(measure_here(args.measure, hours, args.quick, args.repeats)))
        return 0
    grid = QUICK_GRID if args.quick else GRID
    ours = measure("streamed", hours, args.quick, args.repeats)
    base = measure("baseline", hours, args.quick, args.repeats)
    loop = plain_loop(hours, grid, 6 if args.quick else 12)
    print(f"grid: {grid.size} combinations over {hours:g} h of 100 Hz samples ({ours['data_mb']:.1f} MB of counts)")
    print(
        f"hilstation tune search, streamed (2 processes) {ours['seconds']:7.2f} s   peak {ours['peak_mb']:6.0f} MB"
        f"   (median of {args.repeats})"
    )
    print(
        f"the search at 9166412 (2 processes)            {base['seconds']:7.2f} s   peak {base['peak_mb']:6.0f} MB"
        f"   time ratio {base['seconds'] / ours['seconds']:5.1f}x"
        f"   peak ratio {base['peak_mb'] / ours['peak_mb']:5.1f}x"
    )
    print(
        f"straightforward loop, one chain per combo      {loop:7.1f} s (scaled from a sample)"
        f"   ratio {loop / ours['seconds']:6.1f}x"
    )
    if args.day:
        day = measure("streamed", 24.0, args.quick, 1)
        print(
            f"hilstation tune search, streamed, 24 h         {day['seconds']:7.2f} s   peak {day['peak_mb']:6.0f} MB"
            f" ({day['data_mb']:.0f} MB of it the counts)   peak ratio to 1 h {day['peak_mb'] / ours['peak_mb']:4.1f}x"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
