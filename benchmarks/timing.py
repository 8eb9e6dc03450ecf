"""The one timing rule of the benchmarks: the median of several runs (this machine is shared and noisy)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of fn() over repeats runs, in seconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)
