"""`hilstation tune`: grid search of the firmware filter chain against a stated objective.

  hilstation tune run.mcap                            default grid (calibration/tune-grid.toml)
  hilstation tune run.mcap --max-settling 3 --max-delay 60

Objective: the lowest stationary pitch sigma (noise and drift over the run) among the combinations whose
settling time and pre-filter delay are no worse than the paper's configuration (b 0.985, median 5 and
average 5 on both sensors), or than the budgets given. Stationary data alone would push b towards 1;
the settling and delay budgets are what it is traded against, and the tracking error on tilt steps and
ramps (built on the record's own noise) is shown for every candidate.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import signal
import time
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from hilstation.calib.record_format import RECORD_FORMAT, RECORD_VERSION
from hilstation.cli.outputs import require_file
from hilstation.errors import UsageError
from hilstation.log.reader import load_capture
from hilstation.protocol import SCHEMA_HASH
from hilstation.records import default_record_path, read_record, write_record
from hilstation.tune.grid import PAPER_B, PAPER_WINDOWS, Grid, parse_grid
from hilstation.tune.search import (
    BResult,
    Candidate,
    TuneInputs,
    Variants,
    candidates,
    choose,
    evaluate_b,
    find,
    pareto,
    prepare,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("capture", type=Path, help="a stationary capture (.mcap)")
    parser.add_argument("--grid", type=Path, help="grid TOML [calibration/tune-grid.toml]")
    parser.add_argument("--record", type=Path, help="calibration record [calibration/<uid>.json]")
    parser.add_argument("--max-settling", type=float, help="settling-time budget in seconds [the paper's]")
    parser.add_argument("--max-delay", type=float, help="pre-filter delay budget in milliseconds [the paper's]")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="processes [all cores]")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="draw the trade-off and the Pareto front to this PNG")
    parser.set_defaults(run=run)


_SHARED: dict[str, Any] = {}  # the pre-filtered variants, inherited by forked workers instead of pickled


def _quiet_worker() -> None:
    """A terminal's Ctrl-C reaches the whole process group: the parent answers it, the workers ignore it
    (else each would print a KeyboardInterrupt traceback of its own)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _work(b: float) -> BResult:
    variants: Variants = _SHARED["variants"]
    return evaluate_b(variants, b, variants.accel_keys)


Vec3 = tuple[float, float, float]


def _vec3(values: Any) -> Vec3:
    a, b, c = (float(v) for v in values)
    return (a, b, c)


def _calibration(record_path: Path, c: Any) -> tuple[Vec3, Vec3, str]:
    if record_path.exists():
        params = read_record(record_path).get("parameters", {})
        bias = _vec3(params.get(f"gyro_bias_{a}_dps", 0.0) for a in "xyz")
        offset = _vec3(params.get(f"accel_offset_{a}_g", 0.0) for a in "xyz")
        return bias, offset, f"bias and offsets from {record_path}"
    bias = _vec3(c.gyro_dps.mean(axis=0))
    offset = _vec3(c.accel_g.mean(axis=0) - np.array([0.0, 0.0, 1.0]))
    return bias, offset, f"no record at {record_path}: bias and offsets estimated from this capture (+z up)"


def default_grid_path() -> Path:
    """calibration/tune-grid.toml of the source tree, or the copy an installed wheel carries."""
    here = Path(__file__).resolve()
    for candidate in (here.parents[1] / "tune" / "tune-grid.toml", here.parents[2] / "calibration" / "tune-grid.toml"):
        if candidate.exists():
            return candidate
    raise UsageError("the default tuning grid calibration/tune-grid.toml is missing; give --grid FILE")


def load_grid(path: Path | None) -> Grid:
    path = path or default_grid_path()
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise UsageError(f"cannot read the grid {path}: {exc}") from exc
    return parse_grid(data, str(path))


def run(args: argparse.Namespace) -> int:
    require_file(args.record, "--record", "tune updates the calibration record in place")
    require_file(args.plot, "--plot", "the trade-off figure is a PNG file")
    started = time.perf_counter()
    c = load_capture(args.capture)
    if c.samples.size < 6000:
        raise UsageError(f"{args.capture} holds {c.samples.size} samples; tuning wants at least a minute")
    uid = c.device.get("device_uid", "unknown")
    record_path: Path = args.record or default_record_path(uid)
    bias, offset, source = _calibration(record_path, c)
    grid = load_grid(args.grid)
    inputs = TuneInputs(
        c.samples["gyro_raw_lsb"].astype(np.int64),
        c.samples["accel_raw_lsb"].astype(np.int64),
        c.sample_period_s,
        float(c.device["gyro_lsb_per_dps"]),
        float(c.device["accel_lsb_per_g"]),
        bias,
        offset,
    )
    variants = prepare(inputs, grid)
    _SHARED["variants"] = variants
    jobs = max(1, min(args.jobs, len(grid.b)))
    if jobs > 1:
        pool = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("fork"), initializer=_quiet_worker)
        try:
            # The workers are forked by the first submit. A Ctrl-C during a fork would be dropped by the fork's
            # own hooks in this process, or reach a child before it ignores it: hold it until they exist.
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
            try:
                futures = [pool.submit(_work, b) for b in grid.b]
            finally:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
            results = [f.result() for f in futures]
        finally:  # Ctrl-C: nothing more is started; what runs finishes in a moment, silently
            pool.shutdown(wait=True, cancel_futures=True)
    else:
        results = [_work(b) for b in grid.b]
    cands = candidates(results, variants)
    paper = find(cands, PAPER_B, *PAPER_WINDOWS)
    try:
        choice = choose(
            cands,
            paper,
            max_settling_s=args.max_settling,
            max_delay_s=None if args.max_delay is None else args.max_delay / 1000,
        )
    except ValueError:
        raise UsageError("no combination of the grid meets the settling and delay budgets; relax them") from None
    front = pareto(cands)
    elapsed = time.perf_counter() - started
    result = {
        "capture": str(args.capture),
        "source_of_calibration": source,
        "combinations": len(cands),
        "seconds": elapsed,
        "jobs": jobs,
        "objective": "lowest stationary pitch sigma within the budgets",
        "budgets": {"max_settling_s": choice.max_settling_s, "max_delay_s": choice.max_delay_s},
        "winner": _cand(choice.winner),
        "paper": _cand(paper),
        "why": choice.why,
        "margin_sigma_pitch_percent": 100 * (1 - choice.winner.sigma_pitch_deg / paper.sigma_pitch_deg),
        "pareto": [_cand(p) for p in front],
        "plot": None if args.plot is None else str(args.plot),
    }
    _write_record(record_path, uid, result, choice.winner)
    if args.plot is not None:
        from hilstation.plots.pareto import pareto_png  # noqa: PLC0415 (Qt loads only when a figure is asked for)

        pareto_png(
            args.plot,
            cands,
            front,
            choice.winner,
            paper,
            max_settling_s=choice.max_settling_s,
            max_delay_s=choice.max_delay_s,
        )
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        _report(result, choice.winner, paper, front, record_path)
    return 0


def _cand(c: Candidate) -> dict[str, Any]:
    return {
        **c.params(),
        "sigma_pitch_deg": c.sigma_pitch_deg,
        "sigma_roll_deg": c.sigma_roll_deg,
        "track_rms_deg": c.track_rms_deg,
        "settling_s": c.settling_s,
        "gyro_delay_s": c.gyro_delay_s,
        "accel_delay_s": c.accel_delay_s,
    }


def _write_record(path: Path, uid: str, result: dict[str, Any], winner: Candidate) -> None:
    record = read_record(path, missing_ok=True)
    record.setdefault("format", RECORD_FORMAT)
    record.setdefault("version", RECORD_VERSION)
    record.setdefault("device_uid", uid)
    record["parameter_schema_hash"] = f"0x{SCHEMA_HASH:08X}"  # the schema the parameters were checked against
    record["tuning"] = {k: v for k, v in result.items() if k != "pareto"} | {"pareto_size": len(result["pareto"])}
    params = dict(record.get("parameters", {}))
    params.update(winner.params())
    record["parameters"] = params
    write_record(path, record)


def _front_by_b(front: list[Candidate]) -> list[Candidate]:
    """One line per b: the front's lowest-sigma member at that b, b ascending (settling grows with b)."""
    best: dict[float, Candidate] = {}
    for c in front:
        if c.b not in best or c.sigma_pitch_deg < best[c.b].sigma_pitch_deg:
            best[c.b] = c
    return [best[b] for b in sorted(best)]


def _row(label: str, c: Candidate) -> str:
    return (
        f"  {label:<8} b {c.b:<6g} gyro {c.gyro_median_len}/{c.gyro_avg_len}  accel {c.accel_median_len}/"
        f"{c.accel_avg_len}   pitch {c.sigma_pitch_deg:.4f}  roll {c.sigma_roll_deg:.4f} deg   tracking "
        f"{c.track_rms_deg:.3f} deg   settling {c.settling_s:.2f} s   delay gyro {1000 * c.gyro_delay_s:.0f} / "
        f"accel {1000 * c.accel_delay_s:.0f} ms"
    )


def _report(
    result: dict[str, Any], winner: Candidate, paper: Candidate, front: list[Candidate], record_path: Path
) -> None:
    print(
        f"{result['capture']}: {result['combinations']} combinations in {result['seconds']:.1f} s "
        f"({result['jobs']} processes); {result['source_of_calibration']}"
    )
    print("  windows are median/average lengths in samples; sigma = stationary std over the run")
    print(_row("paper", paper))
    print(_row("tuned", winner))
    track = 100 * (1 - winner.track_rms_deg / paper.track_rms_deg)
    margin = result["margin_sigma_pitch_percent"]
    print(
        f"  against the paper's configuration on this capture: stationary pitch sigma {abs(margin):.1f}% "
        f"{'lower' if margin >= 0 else 'higher'}, tracking error {abs(track):.0f}% "
        f"{'lower' if track >= 0 else 'higher'}, settling and delay no worse"
    )
    print(f"  why: {result['why']}")
    print(
        f"  Pareto front (stationary pitch sigma vs settling time vs delay): {len(front)} combinations "
        "(all in --json); per b, its lowest sigma:"
    )
    for c in _front_by_b(front):
        mark = "winner" if c == winner else ("paper" if c == paper else "")
        print(_row(mark, c))
    print(f"parameters written to {record_path} (tuning, parameters: cf_b and the window lengths)")
    if result.get("plot"):
        print(f"trade-off plot: {result['plot']}")
