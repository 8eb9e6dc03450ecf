"""The capture workflow: a board's stream into an MCAP capture for a stretch of device time.

The recorder (hilstation.capture.recorder) does the work: reconnects, exact loss accounting, a file that
survives a crash. This layer checks the request, turns the recorder's progress into Steps and lets a UI
watch the stream while it records (`tap`, called on the session's reader thread with every stream frame).
"""

from __future__ import annotations

import time
from pathlib import Path

from hilstation.bench.progress import Cancel, ProgressFn, Step, ignore_progress
from hilstation.capture.recorder import CaptureEnd, CaptureOptions, CaptureResult, Progress, Recorder
from hilstation.device.session import StreamSink
from hilstation.errors import UsageError

DAY_S = 24 * 3600.0
__all__ = [
    "CaptureEnd",
    "CaptureRequest",
    "CaptureResult",
    "capture",
    "check_request",
    "default_capture_path",
    "progress_step",
]


# What to record is the recorder's own options (port, out, duration_s of device time, label, notes, ...).
CaptureRequest = CaptureOptions


def check_request(req: CaptureRequest, *, make_parent: bool = False) -> None:
    """Refuse what cannot be recorded before the port is opened (raises UsageError). make_parent: create the
    output's directory (a UI's default folder) instead of refusing."""
    if not req.duration_s > 0:
        raise UsageError(f"the duration must be positive, got {req.duration_s:g} s")
    if make_parent:
        try:
            req.out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UsageError(f"cannot create {req.out.parent}: {exc.strerror or exc}") from None
    if not req.out.parent.exists():
        raise UsageError(f"the directory {req.out.parent} does not exist")
    if req.out.exists() and not req.overwrite:
        raise UsageError(f"{req.out} exists; choose another name or pass --force to replace it")


def default_capture_path(folder: Path, device_uid: bytes | None, kind: str = "") -> Path:
    """Where a UI records when the user names no file: folder/<uid's first 8 hex digits>[-kind]-<UTC>.mcap ("board"
    for a board not identified yet), never the name of a file already there (a second recording within the same
    second gets -2, -3, ...)."""
    stem = "-".join([device_uid.hex()[:8] if device_uid is not None else "board", *([kind] if kind else [])])
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    out = folder / f"{stem}-{stamp}.mcap"
    n = 2
    while out.exists():
        out = folder / f"{stem}-{stamp}-{n}.mcap"
        n += 1
    return out


def progress_step(p: Progress) -> Step:
    """The recorder's running figures as a Step (fraction of the requested device time)."""
    fraction = min(1.0, p.device_s / p.duration_s) if p.duration_s else 0.0
    figures = {
        "device_s": p.device_s,
        "duration_s": p.duration_s,
        "remaining_s": max(0.0, p.duration_s - p.device_s),
        "samples": p.samples,
        "lost": p.lost,
        "link_errors": p.link_errors,
        "outages": p.outages,
        "rate_hz": p.rate_hz,
        "wall_s": p.wall_s,
        "connected": p.connected,
    }
    stage = "record" if p.connected else "reconnect"
    return Step(stage, "" if p.connected else "board disconnected, reconnecting", fraction, figures)


def capture(
    req: CaptureRequest,
    progress: ProgressFn = ignore_progress,
    cancel: Cancel | None = None,
    *,
    tap: StreamSink | None = None,
    make_parent: bool = False,
) -> CaptureResult:
    """Record; returns the result with its CaptureEnd: complete, interrupted (cancelled: the file is complete up
    to then), device lost (the board did not come back within reconnect_timeout_s) or outage past the end (it
    came back after the run's end; the tail is counted lost). Raises UsageError, PortError
    (the port cannot be opened) or DeviceError (the board failed at the start)."""
    check_request(req, make_parent=make_parent)
    cancel = cancel or Cancel()
    recorder = Recorder(req, lambda p: progress(progress_step(p)), should_stop=lambda: cancel.requested, tap=tap)
    return recorder.run()
