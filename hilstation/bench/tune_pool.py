"""Measuring every setting of the tuning grid, in this process or in worker processes (the record's passes
split by axis, pitch and roll), for the tune workflow (bench/tune.py).

Here, beside the workflow it serves, and not in hilstation/tune/: that package is the pure core (no I/O, no
threads), and a process pool starts processes, a fork server and the threads that manage them. The core's
functions it runs (tune/search.py) are the same in a worker as in this process.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from threadpoolctl import threadpool_limits

from hilstation.bench.progress import Cancel, ProgressFn, Step, ignore_progress
from hilstation.tune.fusion import Fusion
from hilstation.tune.grid import Grid
from hilstation.tune.search import (
    BResult,
    Motion,
    TuneInputs,
    Variants,
    keys_of,
    motion,
    prefilter_manoeuvres,
    setting_result,
    stationary_of,
)
from hilstation.tune.stationary import AXES, compile_kernels

Sigmas = dict[str, list[npt.NDArray[np.float64]]]  # axis -> one (G, A) array of sigmas (deg) per setting


@dataclass(frozen=True)
class SearchJob:
    """What a worker needs: the record (a capture's is read from its file), the variants' keys, the settings."""

    inputs: TuneInputs
    keys: tuple[list[tuple[int, int]], list[tuple[int, int]]]
    settings: list[Fusion]


_FORKED: dict[str, SearchJob] = {}  # the job a forked worker inherits (a record in memory is not copied to it)


def measure_grid(  # noqa: PLR0917
    settings: list[Fusion], inputs: TuneInputs, grid: Grid, jobs: int, progress: ProgressFn, cancel: Cancel
) -> tuple[list[BResult], Variants]:
    """Every setting's results, and the pre-filtered manoeuvres they were measured on. With jobs > 1 two
    workers stream the record (pitch, roll) while the manoeuvres are pre-filtered and every setting measured
    on them (see _in_workers)."""
    gyro_keys, accel_keys = keys_of(grid)
    n = inputs.samples
    if jobs <= 1:

        def on_block(done: int) -> None:
            cancel.check("nothing was written")
            progress(Step("search", f"{done} of {n} samples", 0.1 + 0.7 * done / max(n, 1), {"done": done, "of": n}))

        sigma = stationary_of(inputs, gyro_keys, accel_keys, settings, AXES, on_block).sigma
        variants, moves = measure_manoeuvres(inputs, grid, settings, progress, cancel)
    else:
        job = SearchJob(inputs, (gyro_keys, accel_keys), settings)
        sigma, (variants, moves) = _in_workers(job, grid, progress, cancel)
    results = [setting_result(s, sigma["pitch"][i], sigma["roll"][i], moves[i]) for i, s in enumerate(settings)]
    return results, variants


def measure_manoeuvres(
    inputs: TuneInputs, grid: Grid, settings: list[Fusion], progress: ProgressFn, cancel: Cancel
) -> tuple[Variants, list[Motion]]:
    """Every window of the grid pre-filtered on the manoeuvres, and each setting's errors on them."""
    progress(Step("prepare", "pre-filtering every window of the grid on the manoeuvres", 0.8))
    variants = prefilter_manoeuvres(inputs, grid)
    moves = []
    for i, s in enumerate(settings):
        cancel.check("nothing was written")
        moves.append(motion(variants, s))
        progress(Step("manoeuvres", f"{s.label}", 0.8 + 0.15 * (i + 1) / len(settings)))
    return variants, moves


def _init_worker() -> None:
    """A terminal's Ctrl-C reaches the whole process group: the parent answers it, the workers ignore it
    (else each would print a KeyboardInterrupt traceback of its own). Each worker's BLAS runs one thread:
    there is one worker per core, and OpenBLAS threads that outnumber the cores spin against each other."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threadpool_limits(1)
    compile_kernels()  # a forked worker has them already; one from the fork server loads them


def stationary_work(axes: tuple[str, ...], job: SearchJob | None = None) -> Sigmas:
    """A worker's share: the stationary sigmas on these axes for every setting (each pass over the record
    costs its pre-filters, so the work is split by axis). job None: the one this forked worker inherited."""
    j = job or _FORKED["job"]
    return stationary_of(j.inputs, *j.keys, j.settings, axes).sigma


def manoeuvres_work(job: SearchJob, grid: Grid) -> tuple[Variants, list[Motion]]:
    """The manoeuvres, in a worker of their own when the caller has threads (see _in_workers)."""
    return measure_manoeuvres(job.inputs, grid, job.settings, ignore_progress, Cancel())


def _in_workers(
    job: SearchJob, grid: Grid, progress: ProgressFn, cancel: Cancel
) -> tuple[Sigmas, tuple[Variants, list[Motion]]]:
    """The record's passes (pitch, roll) in two workers; the manoeuvres meanwhile; both results.

    A caller without other threads forks its workers, which inherit the job, and measures the manoeuvres
    itself. Forking a process whose other threads run (a UI, a device session's reader) can copy a lock
    one of them holds into the child, so such a caller's workers come from a fork server (a clean process
    started for them) with the job sent to them, and the manoeuvres run in a third: in the caller's thread
    they would wait behind its other threads for the interpreter lock at every step, many times slower."""
    threaded = threading.active_count() > 1
    parts = [("pitch",), ("roll",)]
    ctx: multiprocessing.context.BaseContext
    if threaded:
        server = multiprocessing.get_context("forkserver")
        server.set_forkserver_preload([__name__])
        ctx = server
    else:
        ctx = multiprocessing.get_context("fork")
        _FORKED["job"] = job
        compile_kernels()  # once, here: the forked workers inherit them instead of each loading them
    with _quiet_stderr(threaded):
        pool = ProcessPoolExecutor(len(parts) + threaded, mp_context=ctx, initializer=_init_worker)
        if threaded:
            pool.submit(int).result()  # a no-op: the fork server and the resource tracker exist once it returns
    try:
        # The workers start at the first submit. A Ctrl-C during a fork would be dropped by the fork's own
        # hooks in this process, or reach a child before it ignores it: hold it until they exist.
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            sent = job if threaded else None
            futures: list[Future[Any]] = [pool.submit(stationary_work, axes, sent) for axes in parts]
            if threaded:
                futures.append(pool.submit(manoeuvres_work, job, grid))
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        here = None
        if not threaded:
            with threadpool_limits(1):  # two workers already hold the cores' BLAS
                here = measure_manoeuvres(job.inputs, grid, job.settings, progress, cancel)
        pending = set(futures)
        while pending:
            cancel.check("nothing was written")
            _done, pending = wait(pending, timeout=0.1, return_when=FIRST_COMPLETED)
            finished = len(futures) - len(pending)
            base = 0.1 if threaded else 0.95  # a forked search has measured the manoeuvres here meanwhile (to 0.95)
            fraction = base + (0.98 - base) * finished / len(futures)
            progress(
                Step("search", f"{finished} of {len(futures)} parts", fraction, {"done": finished, "of": len(futures)})
            )
        sigma: Sigmas = {}
        for f in futures[: len(parts)]:
            sigma.update(f.result())
        return sigma, here if here is not None else futures[-1].result()
    finally:  # cancelled or Ctrl-C: nothing more is started; what runs finishes in a moment, silently
        _FORKED.clear()
        pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def _quiet_stderr(quiet: bool) -> Iterator[None]:
    """With quiet, sys.stderr on /dev/null meanwhile: multiprocessing's fork server and resource tracker,
    started now, inherit it, and a UI may have put an object without a file behind it (Textual does); what
    they might print would land on the UI's screen."""
    if not quiet:
        yield
        return
    saved = sys.stderr
    with open(os.devnull, "w", encoding="utf-8") as null:
        sys.stderr = null
        try:
            yield
        finally:
            sys.stderr = saved
