"""The report workflow: what a lab-notebook page on one board holds, gathered from its record, a capture and
its push log (no rendering here: hilstation/report draws and writes the page).

With a capture, the stationary estimates are made again from it (nothing is written) for the figures; without
one, the page shows what the record holds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hilstation.bench.calibrate import CalibrateRequest, CalibrationRun, calibrate, record_chain
from hilstation.bench.progress import ProgressFn, Step, ignore_progress
from hilstation.calib.record_model import CalibrationRecord
from hilstation.errors import UsageError
from hilstation.filters import FilterParams
from hilstation.log.summary import capture_info
from hilstation.records import read_record
from hilstation.records.snapshots import snapshot_dir
from hilstation.tune.response import Response, response
from hilstation.user_files import try_json


@dataclass(frozen=True)
class ReportRequest:
    """record: the board's calibration record. capture: a capture for the figures (optional): a stationary
    run, or with tumble a multi-position run (its fit is made again, as calibrate --tumble makes it).
    root: the folder whose snapshots/<uid>/push-log.jsonl holds the pushes (default: the record's folder)."""

    record: Path
    capture: Path | None = None
    root: Path | None = None
    up: str = "+z"
    tumble: bool = False
    allow_damaged: bool = False  # go on with a capture some of whose data could not be read (DamagedCaptureError)


@dataclass(frozen=True)
class TunedResponse:
    role: str  # "paper" or "winner": which of the tuning's two configurations
    label: str
    response: Response


@dataclass(frozen=True)
class ReportData:
    record_path: Path
    record: CalibrationRecord
    capture: dict[str, Any] | None  # log.summary.capture_info of the capture
    run: CalibrationRun | None  # the estimates made again from the capture
    chain: FilterParams | None  # the record's chain at the capture's rate (figure 6)
    chain_label: str
    responses: tuple[TunedResponse, ...]  # the record's tuning: the paper's configuration and the winner
    push_log: Path
    pushes: tuple[dict[str, Any], ...]
    notes: tuple[str, ...] = field(default=())  # what the page cannot show, and why


def _pushes(path: Path) -> tuple[dict[str, Any], ...]:
    """The push log's lines (a line that is not JSON is shown as text: a log is never refused)."""
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        return ()
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror or exc}") from None
    out: list[dict[str, Any]] = []
    for line in lines:
        if not line.strip():
            continue
        entry = try_json(line)
        if entry is None:
            entry = {"unreadable line": line}
        out.append(entry if isinstance(entry, dict) else {"entry": entry})
    return tuple(out)


def _responses(record: CalibrationRecord, freqs_hz: np.ndarray) -> tuple[TunedResponse, ...]:
    tuning = record.tuning
    if tuning is None:
        return ()
    ts_s = tuning.sample_period_s or 0.01
    out = []
    for key, label, c in (("paper", "paper", tuning.paper), ("winner", "winner", tuning.winner)):
        if c is None:
            continue
        gm, ga, am, aa = c.windows
        if c.cf_b is None or gm is None or ga is None or am is None or aa is None:
            continue  # an entry without its chain has no response to draw
        w = (gm, ga, am, aa)
        r = response(c.cf_b, w, ts_s, freqs_hz, c.cf_ki or 0.0)
        out.append(TunedResponse(key, f"{label} b {c.cf_b:.3f} {'/'.join(map(str, w))}", r))
    return tuple(out)


def gather(req: ReportRequest, freqs_hz: np.ndarray, progress: ProgressFn = ignore_progress) -> ReportData:
    """Everything the page shows. freqs_hz: where the tuned frequency responses are evaluated (Hz)."""
    progress(Step("record", f"reading {req.record}", 0.0))
    record = read_record(req.record)
    notes: list[str] = []
    info = run = chain = None
    label = ""
    if req.capture is not None:
        progress(Step("capture", f"summarising {req.capture}", 0.05))
        info = capture_info(req.capture)
        if info["skipped"]:
            notes.append(f"the capture is damaged: {info['skipped']}")
        uid = record.device_uid
        if uid and info["device"].get("device_uid") not in (None, uid):
            notes.append(f"the capture is of board {info['device']['device_uid']}, the record of {uid}")
        kind = "the multi-position fit" if req.tumble else "stationary estimates"
        progress(Step("estimate", f"{kind} from {req.capture}", 0.1))
        run = calibrate(
            CalibrateRequest(req.capture, up=req.up, tumble=req.tumble, write=False, allow_damaged=req.allow_damaged)
        )
        chain, label = record_chain(record, run.inputs)
        if req.tumble and record.multi_position is None:
            notes.append(
                f"the record holds no multi-position fit: `hilstation calibrate {req.capture} --tumble` writes it"
            )
        if req.tumble and record.stationary is None:
            notes.append("a tumble capture has no figures of the rate, drift and angles: they need a stationary run")
    else:
        notes.append("no capture given (--capture): the figures of the rate, drift and angles need one")
    root = req.root if req.root is not None else req.record.parent
    log = snapshot_dir(root, record.device_uid or "unknown") / "push-log.jsonl"
    pushes = _pushes(log)
    if not pushes:
        notes.append(f"no pushes logged in {log}")
    if record.tuning is None:
        notes.append("the record has not been tuned (hilstation tune)")
    progress(Step("done", "gathered", 1.0))
    return ReportData(
        req.record, record, info, run, chain, label, _responses(record, freqs_hz), log, pushes, tuple(notes)
    )
