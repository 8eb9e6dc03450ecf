"""`hilstation tune`: grid search of the firmware filter chain against a stated objective.

  hilstation tune run.mcap                            default grid (calibration/tune-grid.toml)
  hilstation tune run.mcap --bias-integrator          also the filter with a gyro-bias integrator (fusion 1)
  hilstation tune run.mcap --max-sigma 0.15 --max-gyro-delay 20
  hilstation tune run.mcap --objective stationary --max-settling 3 --max-delay 60

Objective (docs/tuning.md): the lowest tracking error on a documented manoeuvre set (steps, ramps, sines
across the crossover, built on the record's own noise) among the combinations whose stationary pitch and
roll sigma and whose gyro and accelerometer pre-filter delays are no worse than the paper's configuration
(b 0.985, median 5 and average 5 on both sensors), or than the budgets given; ties within the statistical
uncertainty go to the lower gyro delay, then the shorter windows. `--objective stationary` is the first
objective: the lowest stationary sigma within settling and delay budgets.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hilstation.bench.tune import TuneRequest, crossover_of, fusion_grid_path, response_of, tune
from hilstation.cli.damaged import add_allow_damaged, say_damage
from hilstation.cli.outputs import require_file
from hilstation.cli.progress_line import StepLine

if TYPE_CHECKING:
    from hilstation.tune.response import Response
    from hilstation.tune.search import Candidate


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("capture", type=Path, help="a stationary capture (.mcap)")
    grids = parser.add_mutually_exclusive_group()
    grids.add_argument("--grid", type=Path, help="grid TOML [calibration/tune-grid.toml]")
    grids.add_argument(
        "--bias-integrator",
        action="store_true",
        help="search the paper's filter and the one with a gyro-bias integrator (fusion 1): "
        "calibration/tune-grid-fusion.toml, each one's best is reported",
    )
    parser.add_argument("--record", type=Path, help="calibration record [calibration/<uid>.json]")
    parser.add_argument(
        "--objective",
        choices=("tracking", "stationary"),
        default="tracking",
        help="tracking: the lowest tracking error on the manoeuvre set within a sigma limit and per-path delay "
        "budgets; stationary: the lowest stationary sigma within settling and delay budgets (the first "
        "objective, docs/tuning.md) [tracking]",
    )
    parser.add_argument("--max-settling", type=float, help="settling-time budget in seconds [stationary: the paper's]")
    parser.add_argument("--max-delay", type=float, help="stationary: pre-filter delay budget in ms [the paper's]")
    parser.add_argument("--max-sigma", type=float, help="tracking: stationary sigma limit in deg [the paper's]")
    parser.add_argument("--max-gyro-delay", type=float, help="tracking: gyro pre-filter delay in ms [the paper's]")
    parser.add_argument("--max-accel-delay", type=float, help="tracking: accelerometer delay in ms [the paper's]")
    parser.add_argument(
        "--no-thermal",
        action="store_true",
        help="leave out the record's thermal compensation (tune as if the board ran without it)",
    )
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="processes [all cores]")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="draw the trade-off and the Pareto front to this PNG")
    parser.add_argument("--progress", action="store_true", help="progress on stderr even when it is not a terminal")
    add_allow_damaged(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    require_file(args.record, "--record", "tune updates the calibration record in place")
    require_file(args.plot, "--plot", "the trade-off figure is a PNG file")
    request = TuneRequest(
        capture=args.capture,
        grid=fusion_grid_path() if args.bias_integrator else args.grid,
        record=args.record,
        max_settling_s=args.max_settling,
        max_delay_ms=args.max_delay,
        jobs=args.jobs,
        objective=args.objective,
        max_sigma_deg=args.max_sigma,
        max_gyro_delay_ms=args.max_gyro_delay,
        max_accel_delay_ms=args.max_accel_delay,
        allow_damaged=args.allow_damaged,
        thermal=not args.no_thermal,
    )
    line = StepLine("tune", always=args.progress)
    try:
        done = tune(request, line)
    finally:
        line.done()
    say_damage(args.capture, done.damage)
    response_plot = None if args.plot is None else args.plot.with_name(f"{args.plot.stem}-response.png")
    result = {
        **done.summary,
        "plot": None if args.plot is None else str(args.plot),
        "response_plot": None if response_plot is None else str(response_plot),
    }
    if response_plot is not None:
        from hilstation.plots.pareto import pareto_png  # noqa: PLC0415 (Qt loads only when a figure is asked for)
        from hilstation.plots.response import dense_frequencies_hz, response_png  # noqa: PLC0415

        def of(c: Candidate) -> Response:
            return response_of(c, float(done.summary["sample_period_s"]), dense_frequencies_hz())

        win = done.choice.winner
        response_png(
            response_plot,
            of(done.paper),
            of(win),
            paper_label="paper b 0.985 5/5/5/5",
            winner_label=f"winner {win.label}",
        )

        pareto_png(
            args.plot,
            done.candidates,
            done.front,
            done.choice.winner,
            done.paper,
            max_settling_s=done.choice.max_settling_s,
            max_delay_s=done.choice.max_delay_s,
            x="tracking_deg" if done.choice.objective == "tracking" else "settling_s",
        )
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        _report(result, done.choice.winner, done.paper, done.front, done.record_path)
    return 0


def _front_by_b(front: list[Candidate], key: str) -> list[Candidate]:
    """One line per b: the front's member with the lowest `key` (its first axis) at that b, b ascending."""
    best: dict[float, Candidate] = {}
    for c in front:
        if c.b not in best or getattr(c, key) < getattr(best[c.b], key):
            best[c.b] = c
    return [best[b] for b in sorted(best)]


_AXIS_WORDS = {
    "sigma_pitch_deg": "stationary pitch sigma",
    "settling_s": "settling time (drift recovery)",
    "delay_s": "delay",
    "tracking_deg": "tracking error",
}


def _row(label: str, c: Candidate, ts_s: float) -> str:
    ki = f" ki {c.ki:<5g} 1/s^2 " if c.ki else ""
    return (
        f"  {label:<8} b {c.b:<6g}{ki} gyro {c.gyro_median_len}/{c.gyro_avg_len}  "
        f"accel {c.accel_median_len}/"
        f"{c.accel_avg_len}   pitch {c.sigma_pitch_deg:.4f}  roll {c.sigma_roll_deg:.4f} deg   tracking "
        f"{c.tracking_deg:.3f} deg   settling {c.settling_s:.2f} s   delay gyro {1000 * c.gyro_delay_s:.0f} / "
        f"accel {1000 * c.accel_delay_s:.0f} ms   crossover {crossover_of(c, ts_s):.3f} Hz"
    )


def _report(
    result: dict[str, Any], winner: Candidate, paper: Candidate, front: list[Candidate], record_path: Path
) -> None:
    print(
        f"{result['capture']}: {result['combinations']} combinations in {result['seconds']:.1f} s "
        f"({result['jobs']} processes); {result['source_of_calibration']}"
    )
    print("  windows are median/average lengths in samples; sigma = stationary std over the run")
    ts_s = float(result["sample_period_s"])
    print(_row("paper", paper, ts_s))
    print(_row("tuned", winner, ts_s))
    print(f"  {result['verdict']}")
    print(
        "  tracking error (deg) per manoeuvre, paper -> tuned: "
        + ", ".join(
            f"{name} {p:.3f} -> {w:.3f}"
            for (name, p), (_, w) in zip(paper.tracking_per_manoeuvre, winner.tracking_per_manoeuvre, strict=True)
        )
    )
    print(f"  why: {result['why']}")
    for name, best in result.get("by_fusion", {}).items():
        label = {
            "complementary": "the paper's filter (fusion 0)",
            "bias_integrator": "with the bias integrator (fusion 1)",
        }[name]
        if best is None:
            print(f"  best {label}: none within the budgets")
        else:
            ki = f" ki {best['cf_ki']:g} 1/s^2" if best["fusion"] else ""
            print(
                f"  best {label}: b {best['cf_b']:g}{ki} windows {best['gyro_median_len']}/{best['gyro_avg_len']}/"
                f"{best['accel_median_len']}/{best['accel_avg_len']} samples, tracking {best['tracking_deg']:.3f} deg, "
                f"sigma {best['sigma_pitch_deg']:.4f} / {best['sigma_roll_deg']:.4f} deg"
            )
    axes = result["pareto_axes"]
    print(
        f"  Pareto front ({' vs '.join(_AXIS_WORDS[a] for a in axes)}): {len(front)} combinations "
        f"(all in --json); per b, its lowest {_AXIS_WORDS[axes[0]]}:"
    )
    for c in _front_by_b(front, axes[0]):
        mark = "winner" if c == winner else ("paper" if c == paper else "")
        print(_row(mark, c, ts_s))
    print(f"parameters written to {record_path} (tuning, parameters: cf_b, fusion, cf_ki and the window lengths)")
    if result.get("plot"):
        print(f"trade-off plot: {result['plot']}; frequency response: {result['response_plot']}")
