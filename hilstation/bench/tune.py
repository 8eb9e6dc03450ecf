"""The tune workflow: a grid search of the filter chain on a stationary capture, and the record it updates.

Objective (default "tracking"): the lowest tracking error on the manoeuvre set among the combinations whose
stationary sigma and per-path delays are no worse than the paper's configuration (b 0.985, median 5 and
average 5 on both sensors), or than the budgets given; "stationary": the lowest stationary sigma within
settling and delay budgets. With jobs > 1 two workers stream the record (one per axis) while the manoeuvres
are measured meanwhile (bench/tune_pool.py).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hilstation.bench.progress import Cancel, ProgressFn, Step, ignore_progress
from hilstation.bench.tune_pool import measure_grid
from hilstation.calib.record_check import record_parameters
from hilstation.calib.record_model import tuning_section
from hilstation.errors import UsageError
from hilstation.filters.board import params_from_values
from hilstation.filters.params import ITG3200_TEMP_LSB_PER_DEGC, ITG3200_TEMP_OFFSET_DEGC, ThermalParams
from hilstation.log.counts import CaptureCounts, CaptureScan, scan_capture
from hilstation.log.reader import Damage, accept_damage
from hilstation.protocol import SCHEMA_HASH
from hilstation.records import default_record_path, read_record, write_record
from hilstation.tune.choice import PARETO_AXES, Choice, candidate_at, choose_stationary, choose_tracking, pareto
from hilstation.tune.grid import PAPER_B, PAPER_WINDOWS, Grid, parse_grid
from hilstation.tune.manoeuvres import MANOEUVRES
from hilstation.tune.response import Response, crossover_hz, response, response_record
from hilstation.tune.search import Candidate, TuneInputs, candidates, settings_of
from hilstation.tune.stationary import AXES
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
    thermal: bool = True  # apply the record's thermal compensation when it turns it on (False: as if off)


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


def _vec3(values: Any) -> Vec3:
    a, b, c = (float(v) for v in values)
    return (a, b, c)


_GYRO_BIAS = tuple(f"gyro_bias_{a}_dps" for a in "xyz")
_ACCEL_OFFSET = tuple(f"accel_offset_{a}_g" for a in "xyz")


def _thermal(params: dict[str, float], c: CaptureScan, *, wanted: bool) -> tuple[ThermalParams, str]:
    """The record's thermal compensation (off when it has none or it is not wanted) and a note on it."""
    thermal = params_from_values(params, ts_s=0.01, gyro_lsb_per_dps=1.0, accel_lsb_per_g=1.0).thermal
    if not thermal.enable:
        return ThermalParams(), ""
    if not wanted:
        return ThermalParams(), "; its thermal compensation left out (--no-thermal)"
    if not c.has_temperature:
        raise UsageError(
            f"the record compensates the bias for temperature, but {c.path.name} carries no die temperature: "
            "tune with --no-thermal"
        )
    return thermal, (
        f"; compensated for temperature about {thermal.t_ref_c:g} degC over "
        f"{thermal.t_min_c:g}..{thermal.t_max_c:g} degC, as the board does"
    )


def _calibration(record_path: Path, c: CaptureScan) -> tuple[Vec3, Vec3, str, dict[str, float]]:
    """The gyro bias (deg/s) and accelerometer offsets (g) to apply, where they come from, and the record's
    parameters: the record's calibration where it has one, else the capture's means (+z up). A record that
    holds only what a tune wrote into it (no calibration) is not taken for a zero bias."""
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
    return _vec3(bias), _vec3(offset), source, params


OBJECTIVES = {
    "stationary": "lowest stationary pitch sigma within the settling and delay budgets",
    "tracking": "lowest tracking error on the manoeuvre set within the stationary sigma and per-path delay budgets",
}


def _ms(value: float | None) -> float | None:
    return None if value is None else value / 1000


def _choose_by_objective(req: TuneRequest, cands: list[Candidate], paper: Candidate) -> Choice:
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
    return choose_stationary(cands, paper, max_settling_s=req.max_settling_s, max_delay_s=_ms(req.max_delay_ms))


FUSION_NAMES = {0: "complementary", 1: "bias_integrator"}  # params.toml fusion 0 and 1


def _by_fusion(req: TuneRequest, cands: list[Candidate], paper: Candidate) -> dict[str, Candidate | None]:
    """The objective's winner among each fusion stage's candidates alone (None: none meets the budgets), so
    that the two filters are compared on the same objective, budgets and record."""
    out: dict[str, Candidate | None] = {}
    for fusion, name in FUSION_NAMES.items():
        own = [c for c in cands if c.fusion == fusion]
        try:
            out[name] = _choose_by_objective(req, own, paper).winner if own else None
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
    bias, offset, source, params = _calibration(record_path, c)
    thermal, thermal_note = _thermal(params, c, wanted=req.thermal)
    source += thermal_note
    grid = load_grid(req.grid)
    inputs = TuneInputs(
        CaptureCounts(c),
        c.sample_period_s,
        c.scale("gyro_lsb_per_dps"),
        c.scale("accel_lsb_per_g"),
        bias,
        offset,
        thermal,
        c.scale("temp_lsb_per_degc") if thermal.enable else ITG3200_TEMP_LSB_PER_DEGC,
        c.temp_offset_degc if thermal.enable else ITG3200_TEMP_OFFSET_DEGC,
    )
    jobs = max(1, min(req.jobs, len(AXES)))  # the record's work splits by axis (tune_pool.stationary_work)
    results, variants = measure_grid(settings_of(grid), inputs, grid, jobs, progress, cancel)
    cands = candidates(results, variants)
    paper = candidate_at(cands, PAPER_B, *PAPER_WINDOWS)
    try:
        choice = _choose_by_objective(req, cands, paper)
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
