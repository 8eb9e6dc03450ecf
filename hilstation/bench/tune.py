"""The tune workflow: a grid search of the filter chain on a stationary capture, and the record it updates.

Objective (default "tracking"): the lowest tracking error on the manoeuvre set among the combinations whose
stationary sigma and per-path delays are no worse than the paper's configuration (b 0.985, median 5 and
average 5 on both sensors), or than the budgets given; "stationary": the lowest stationary sigma within
settling and delay budgets. With jobs > 1 two workers stream the record (one per axis) while the manoeuvres
are measured meanwhile (see _in_workers).
"""

from __future__ import annotations

import contextlib
import dataclasses
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from threadpoolctl import threadpool_limits

from hilstation.bench.progress import Cancel, ProgressFn, Step, ignore_progress
from hilstation.calib.record_check import record_parameters
from hilstation.calib.record_model import tuning_section
from hilstation.errors import UsageError
from hilstation.log.counts import CaptureCounts, CaptureScan, scan_capture
from hilstation.log.reader import Damage, accept_damage
from hilstation.protocol import SCHEMA_HASH
from hilstation.records import default_record_path, read_record, write_record
from hilstation.tune.fusion import Fusion
from hilstation.tune.grid import PAPER_B, PAPER_WINDOWS, Grid, parse_grid
from hilstation.tune.response import Response, crossover_hz, response, response_record
from hilstation.tune.search import (
    MANOEUVRES,
    PARETO_AXES,
    BResult,
    Candidate,
    Choice,
    Motion,
    TuneInputs,
    Variants,
    candidates,
    choose,
    choose_tracking,
    combine,
    find,
    keys_of,
    motion,
    pareto,
    prepare,
    settings_of,
    stationary_of,
)
from hilstation.tune.stationary import AXES, compile_kernels
from hilstation.tune.verdict import verdict
from hilstation.user_files import parse_toml

MIN_DEVICE_S = 60.0  # of device time, samples lost on the way included (a board that dropped a few still ran a minute)
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class TuneRequest:
    """capture: a stationary .mcap. record: the calibration record to read bias/offsets from and update (None:
    calibration/<uid>.json). objective: "stationary" (the lowest stationary sigma within settling and delay
    budgets) or "tracking" (the lowest tracking error on the manoeuvre set within a stationary sigma limit
    and per-path delay budgets). Budgets: None = the paper configuration's; max_settling_s is not budgeted by
    the tracking objective unless given."""

    capture: Path
    grid: Path | None = None
    record: Path | None = None
    max_settling_s: float | None = None
    max_delay_ms: float | None = None  # the stationary objective's, on the larger of the two paths
    jobs: int = 1
    objective: str = "tracking"
    max_sigma_deg: float | None = None
    max_gyro_delay_ms: float | None = None
    max_accel_delay_ms: float | None = None
    allow_damaged: bool = False  # go on with a capture some of whose data could not be read (DamagedCaptureError)


@dataclass(frozen=True)
class TuneRun:
    """Every candidate, the paper's configuration, the choice within the budgets and the Pareto front.

    summary: what the record's "tuning" section and `tune --json` hold (units in the keys)."""

    candidates: list[Candidate]
    paper: Candidate
    choice: Choice
    front: list[Candidate]
    summary: dict[str, Any]
    record_path: Path
    jobs: int
    chosen: Candidate  # the record's parameters: the objective's winner, or the front member the user adopted
    # with fusion 1 in the grid: the objective's winner among each fusion stage alone (None: none in budget)
    by_fusion: dict[str, Candidate | None] = dataclasses.field(default_factory=dict)
    damage: Damage = dataclasses.field(default_factory=Damage)  # what reading the capture skipped (allowed)


def default_grid_path() -> Path:
    """calibration/tune-grid.toml of the source tree, or the copy an installed wheel carries."""
    return _grid_file("tune-grid.toml")


def fusion_grid_path() -> Path:
    """calibration/tune-grid-fusion.toml: the default grid with the bias integrator's gains too (fusion 1)."""
    return _grid_file("tune-grid-fusion.toml")


def _grid_file(name: str) -> Path:
    here = Path(__file__).resolve()
    for candidate in (here.parents[1] / "tune" / name, here.parents[2] / "calibration" / name):
        if candidate.exists():
            return candidate
    raise UsageError(f"the tuning grid calibration/{name} is missing; give --grid FILE")


def load_grid(path: Path | None) -> Grid:
    """The grid of b values and window lengths (the default one for None)."""
    path = path or default_grid_path()
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"cannot read the grid {path}: {exc}") from exc
    data = parse_toml(text, source=str(path), what="a tuning grid")
    return parse_grid(data, str(path))


@dataclass(frozen=True)
class _Job:
    """What a worker needs: the record (a capture's is read from its file), the variants' keys, the settings."""

    inputs: TuneInputs
    keys: tuple[list[tuple[int, int]], list[tuple[int, int]]]
    settings: list[Fusion]


_FORKED: dict[str, _Job] = {}  # the job a forked worker inherits (a record in memory is not copied to it)


def _init_worker() -> None:
    """A terminal's Ctrl-C reaches the whole process group: the parent answers it, the workers ignore it
    (else each would print a KeyboardInterrupt traceback of its own). Each worker's BLAS runs one thread:
    there is one worker per core, and OpenBLAS threads that outnumber the cores spin against each other
    (the search took twice as long)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threadpool_limits(1)
    compile_kernels()  # a forked worker has them already; one from the fork server loads them


def work(axes: tuple[str, ...], job: _Job | None = None) -> dict[str, list[npt.NDArray[np.float64]]]:
    """A worker's share: the stationary sigmas on these axes for every setting (each pass over the record
    costs its pre-filters, so the work is split by axis). job None: the one this forked worker inherited."""
    j = job or _FORKED["job"]
    return stationary_of(j.inputs, *j.keys, j.settings, axes).sigma


def manoeuvres_work(job: _Job, grid: Grid) -> tuple[Variants, list[Motion]]:
    """The manoeuvres, in a worker of their own when the caller has threads (see _in_workers)."""
    return _manoeuvres(job.inputs, grid, job.settings, ignore_progress, Cancel())


def _vec3(values: Any) -> Vec3:
    a, b, c = (float(v) for v in values)
    return (a, b, c)


_GYRO_BIAS = tuple(f"gyro_bias_{a}_dps" for a in "xyz")
_ACCEL_OFFSET = tuple(f"accel_offset_{a}_g" for a in "xyz")


def _calibration(record_path: Path, c: CaptureScan) -> tuple[Vec3, Vec3, str]:
    """The gyro bias (deg/s) and accelerometer offsets (g) to apply, and where they come from: the record's
    calibration where it has one, else the capture's means (+z up). A record that holds only what a tune
    wrote into it (no calibration) is not taken for a zero bias."""
    params: dict[str, float] = {}
    if record_path.exists():
        params = record_parameters(read_record(record_path), source=str(record_path), required=False).values
    # the capture's means of the counts (exact sums from the scan), then scaled
    n = max(c.samples, 1)
    bias = c.gyro_sum_lsb / n / c.scale("gyro_lsb_per_dps")
    offset = c.accel_sum_lsb / n / c.scale("accel_lsb_per_g") - np.array([0.0, 0.0, 1.0])
    have_bias = all(k in params for k in _GYRO_BIAS)
    have_offset = all(k in params for k in _ACCEL_OFFSET)
    if have_bias:
        bias = np.array([float(params[k]) for k in _GYRO_BIAS])
    if have_offset:
        offset = np.array([float(params[k]) for k in _ACCEL_OFFSET])
    if have_bias and have_offset:
        source = f"bias and offsets from {record_path}"
    elif have_bias or have_offset:
        mine, theirs = ("bias", "offsets") if have_bias else ("offsets", "bias")
        source = f"{mine} from {record_path}; it has no {theirs}: those estimated from this capture (+z up)"
    elif record_path.exists():
        source = f"{record_path} holds no calibration: bias and offsets estimated from this capture (+z up)"
    else:
        source = f"no record at {record_path}: bias and offsets estimated from this capture (+z up)"
    return _vec3(bias), _vec3(offset), source


def _run_grid(  # noqa: PLR0917
    settings: list[Fusion], inputs: TuneInputs, grid: Grid, jobs: int, progress: ProgressFn, cancel: Cancel
) -> tuple[list[BResult], Variants]:
    """Every setting's results, and the pre-filtered manoeuvres they were measured on. With jobs > 1 two
    forked workers stream the record (pitch, roll) while this process pre-filters the manoeuvres and
    measures every setting on them."""
    gyro_keys, accel_keys = keys_of(grid)
    n = inputs.samples
    if jobs <= 1:

        def on_block(done: int) -> None:
            cancel.check("nothing was written")
            progress(Step("search", f"{done} of {n} samples", 0.1 + 0.7 * done / max(n, 1), {"done": done, "of": n}))

        sigma = stationary_of(inputs, gyro_keys, accel_keys, settings, AXES, on_block).sigma
        variants, moves = _manoeuvres(inputs, grid, settings, progress, cancel)
    else:
        job = _Job(inputs, (gyro_keys, accel_keys), settings)
        sigma, (variants, moves) = _in_workers(job, grid, progress, cancel)
    return [combine(s, sigma["pitch"][i], sigma["roll"][i], moves[i]) for i, s in enumerate(settings)], variants


def _manoeuvres(
    inputs: TuneInputs, grid: Grid, settings: list[Fusion], progress: ProgressFn, cancel: Cancel
) -> tuple[Variants, list[Motion]]:
    progress(Step("prepare", "pre-filtering every window of the grid on the manoeuvres", 0.8))
    variants = prepare(inputs, grid)
    moves = []
    for i, s in enumerate(settings):
        cancel.check("nothing was written")
        moves.append(motion(variants, s))
        progress(Step("manoeuvres", f"{s.label}", 0.8 + 0.15 * (i + 1) / len(settings)))
    return variants, moves


def _in_workers(
    job: _Job, grid: Grid, progress: ProgressFn, cancel: Cancel
) -> tuple[dict[str, list[npt.NDArray[np.float64]]], tuple[Variants, list[Motion]]]:
    """The record's passes (pitch, roll) in two workers; the manoeuvres meanwhile; both results.

    A caller without other threads forks its workers, which inherit the job, and measures the manoeuvres
    itself. Forking a process whose other threads run (a UI, a device session's reader) can copy a lock
    one of them holds into the child, so such a caller's workers come from a fork server (a clean process
    started for them) with the job sent to them, and the manoeuvres run in a third: in the caller's thread
    they would wait on its other threads for the interpreter lock at every step (an hour took 73 s in the
    TUI beside a simulated board at full speed, instead of 4)."""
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
            futures: list[Future[Any]] = [pool.submit(work, axes, sent) for axes in parts]
            if threaded:
                futures.append(pool.submit(manoeuvres_work, job, grid))
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        here = None
        if not threaded:
            with threadpool_limits(1):  # two workers already hold the cores' BLAS
                here = _manoeuvres(job.inputs, grid, job.settings, progress, cancel)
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
        sigma: dict[str, list[npt.NDArray[np.float64]]] = {}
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


OBJECTIVES = {
    "stationary": "lowest stationary pitch sigma within the settling and delay budgets",
    "tracking": "lowest tracking error on the manoeuvre set within the stationary sigma and per-path delay budgets",
}


def _ms(value: float | None) -> float | None:
    return None if value is None else value / 1000


def _choose(req: TuneRequest, cands: list[Candidate], paper: Candidate) -> Choice:
    if req.objective == "tracking":
        return choose_tracking(
            cands,
            paper,
            max_sigma_deg=req.max_sigma_deg,
            max_gyro_delay_s=_ms(req.max_gyro_delay_ms),
            max_accel_delay_s=_ms(req.max_accel_delay_ms),
            max_settling_s=req.max_settling_s,
        )
    if req.objective != "stationary":
        raise UsageError(f"objective must be tracking or stationary, got {req.objective!r}")
    return choose(cands, paper, max_settling_s=req.max_settling_s, max_delay_s=_ms(req.max_delay_ms))


FUSION_NAMES = {0: "complementary", 1: "bias_integrator"}  # params.toml fusion 0 and 1


def _by_fusion(req: TuneRequest, cands: list[Candidate], paper: Candidate) -> dict[str, Candidate | None]:
    """The objective's winner among each fusion stage's candidates alone (None: none meets the budgets), so
    that the two filters are compared on the same objective, budgets and record."""
    out: dict[str, Candidate | None] = {}
    for fusion, name in FUSION_NAMES.items():
        own = [c for c in cands if c.fusion == fusion]
        try:
            out[name] = _choose(req, own, paper).winner if own else None
        except ValueError:
            out[name] = None
    return out


def response_of(c: Candidate, ts_s: float, freqs_hz: npt.NDArray[np.float64] | None = None) -> Response:
    """A candidate's frequency response (tune/response.py) at freqs_hz (default: the JSON's frequencies)."""
    return response(c.b, c.windows, ts_s, freqs_hz, c.ki)


def crossover_of(c: Candidate, ts_s: float) -> float:
    """Where a candidate's gyro and accelerometer paths carry the angle equally (Hz)."""
    return crossover_hz(c.b, c.windows, ts_s, c.ki)


def candidate_record(c: Candidate, ts_s: float) -> dict[str, Any]:
    """A candidate as the record and `tune --json` hold it, with its frequency response (tune/response.py)."""
    return {
        **c.params(),
        "sigma_pitch_deg": c.sigma_pitch_deg,
        "sigma_roll_deg": c.sigma_roll_deg,
        "track_rms_deg": c.track_rms_deg,
        "settling_s": c.settling_s,
        "gyro_delay_s": c.gyro_delay_s,
        "accel_delay_s": c.accel_delay_s,
        "tracking_deg": c.tracking_deg,
        "tracking_by_manoeuvre_deg": dict(c.tracking_per_manoeuvre),
        "tracking_by_noise_deg": list(c.tracking_by_noise_deg),
        "frequency_response": response_record(response_of(c, ts_s)),
    }


def write_tuning(path: Path, uid: str, summary: dict[str, Any], chosen: Candidate) -> None:
    """The record at path with its tuning section and the chosen candidate's parameters (atomically)."""
    record = read_record(path, missing_ok=True)
    report = {k: v for k, v in summary.items() if k != "pareto"} | {"pareto_size": len(summary["pareto"])}
    record = dataclasses.replace(
        record,
        device_uid=uid if record.device_uid is None else record.device_uid,
        parameter_schema_hash=SCHEMA_HASH,  # the schema the parameters were checked against
        tuning=tuning_section(report, source=str(path)),
    )
    write_record(path, record.with_parameters(chosen.params()))


def _verdict_fields(chosen: Candidate, paper: Candidate, objective: str) -> dict[str, Any]:
    """The verdict against the paper's configuration, as every UI shows it (tune/verdict.py): the sentence,
    its brief form for a narrow pane and, one item each, what the chosen combination gives up for its gains."""
    v = verdict(chosen, paper, objective)
    return {"verdict": v.text, "verdict_brief": v.brief, "verdict_costs": [c.full for c in v.costs]}


def adopt(run: TuneRun, chosen: Candidate) -> TuneRun:
    """Make another candidate (one of the front, picked by the user) the record's parameters; the tuning
    section then says it was chosen by hand and keeps the search's own winner beside it."""
    summary = dict(run.summary)
    ts_s = float(run.summary["sample_period_s"])
    summary["winner"] = candidate_record(chosen, ts_s)
    summary["chosen_by"] = "the user, from the Pareto front" if chosen != run.choice.winner else "the objective"
    summary["objective_winner"] = candidate_record(run.choice.winner, ts_s)
    summary["margin_sigma_pitch_percent"] = 100 * (1 - chosen.sigma_pitch_deg / run.paper.sigma_pitch_deg)
    summary |= _verdict_fields(chosen, run.paper, run.choice.objective)
    uid = read_record(run.record_path, missing_ok=True).device_uid or "unknown"
    write_tuning(run.record_path, uid, summary, chosen)
    return dataclasses.replace(run, summary=summary, chosen=chosen)


def tune(req: TuneRequest, progress: ProgressFn = ignore_progress, cancel: Cancel | None = None) -> TuneRun:
    """Search the grid and write the winner into the record. Cancelling leaves the record as it was.
    Raises UsageError (too short a capture, an unreadable grid, budgets nothing meets) or CancelledError."""
    cancel = cancel or Cancel()
    started = time.perf_counter()
    progress(Step("load", f"reading {req.capture}", 0.0))
    # The capture is read a chunk at a time, here and by each worker: memory does not grow with its length.
    c = scan_capture(req.capture)
    accept_damage(req.capture, c.damage, allow_damaged=req.allow_damaged)
    damage = c.damage
    device_s = (c.samples + c.lost_samples) * c.sample_period_s
    if device_s < MIN_DEVICE_S - 1e-9:
        raise UsageError(f"{req.capture} holds {c.samples} samples ({device_s:.1f} s); tuning wants at least a minute")
    uid = c.device.get("device_uid", "unknown")
    record_path: Path = req.record or default_record_path(uid)
    bias, offset, source = _calibration(record_path, c)
    grid = load_grid(req.grid)
    inputs = TuneInputs(
        CaptureCounts(c),
        c.sample_period_s,
        c.scale("gyro_lsb_per_dps"),
        c.scale("accel_lsb_per_g"),
        bias,
        offset,
    )
    jobs = max(1, min(req.jobs, len(AXES)))  # the record's work splits by axis (see work)
    results, variants = _run_grid(settings_of(grid), inputs, grid, jobs, progress, cancel)
    cands = candidates(results, variants)
    paper = find(cands, PAPER_B, *PAPER_WINDOWS)
    try:
        choice = _choose(req, cands, paper)
    except ValueError:
        raise UsageError(
            f"no combination of the grid meets the {req.objective} objective's budgets; relax them"
        ) from None
    front = pareto(cands, choice.objective)
    summary: dict[str, Any] = {
        "capture": str(req.capture),
        "source_of_calibration": source,
        "combinations": len(cands),
        "seconds": time.perf_counter() - started,
        "jobs": jobs,
        "objective": OBJECTIVES[choice.objective],
        "objective_name": choice.objective,
        "budgets": dict(choice.budgets),
        "tied_with_winner": choice.ties,
        "manoeuvres": [{"name": n, "seconds": d} for n, d, _ in MANOEUVRES],
        "sample_period_s": inputs.ts_s,
        "winner": candidate_record(choice.winner, inputs.ts_s),
        "paper": candidate_record(paper, inputs.ts_s),
        "why": choice.why,
        "margin_sigma_pitch_percent": 100 * (1 - choice.winner.sigma_pitch_deg / paper.sigma_pitch_deg),
        **_verdict_fields(choice.winner, paper, choice.objective),
        "pareto": [candidate_record(p, inputs.ts_s) for p in front],
        "pareto_axes": list(PARETO_AXES[choice.objective]),  # lower is better in each
    }
    by_fusion = _by_fusion(req, cands, paper) if any(c.ki for c in cands) else {}
    if by_fusion:
        summary["by_fusion"] = {
            name: None if c is None else candidate_record(c, inputs.ts_s) for name, c in by_fusion.items()
        }
    cancel.check("nothing was written")
    progress(Step("write", f"writing {record_path}", 0.97))
    write_tuning(record_path, uid, summary, choice.winner)
    progress(Step("done", "tuned", 1.0))
    return TuneRun(cands, paper, choice, front, summary, record_path, jobs, choice.winner, by_fusion, damage)
