"""The capture workflow: a board's stream into an MCAP capture for a stretch of device time.

The recorder (hilstation.capture.recorder) does the work: reconnects, exact loss accounting, a file that
survives a crash. This layer checks the request, turns the recorder's progress into Steps and lets a UI
watch the stream while it records (`tap`, called on the session's reader thread with every stream frame).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hilstation.bench.progress import Cancel, ProgressFn, Step, ignore_progress
from hilstation.capture.recorder import CaptureOptions, CaptureResult, Progress, Recorder
from hilstation.device.session import StreamSink
from hilstation.errors import UsageError

DAY_S = 24 * 3600.0
__all__ = ["CaptureRequest", "CaptureResult", "capture", "check_request", "progress_step"]


@dataclass(frozen=True)
class CaptureRequest:
    """duration_s: device time to record (an accelerated simulated hour takes seconds)."""

    port: str
    out: Path
    duration_s: float
    label: str = ""
    notes: str = ""
    raw_frames: bool = False
    overwrite: bool = False
    reconnect_timeout_s: float = 60.0
    make_parent: bool = False  # create out's directory (a UI's default folder) instead of refusing


def check_request(req: CaptureRequest) -> None:
    """Refuse what cannot be recorded before the port is opened (raises UsageError)."""
    if not req.duration_s > 0:
        raise UsageError(f"the duration must be positive, got {req.duration_s:g} s")
    if req.make_parent:
        try:
            req.out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UsageError(f"cannot create {req.out.parent}: {exc.strerror or exc}") from None
    if not req.out.parent.exists():
        raise UsageError(f"the directory {req.out.parent} does not exist")
    if req.out.exists() and not req.overwrite:
        raise UsageError(f"{req.out} exists; choose another name or pass --force to replace it")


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
) -> CaptureResult:
    """Record; returns the result with reason "complete", "interrupted" (cancelled: the file is complete up to
    then) or "device lost" (the board did not come back within reconnect_timeout_s). Raises UsageError, PortError
    (the port cannot be opened) or DeviceError (the board failed at the start)."""
    check_request(req)
    cancel = cancel or Cancel()
    options = CaptureOptions(
        port=req.port,
        out=req.out,
        duration_s=req.duration_s,
        label=req.label,
        notes=req.notes,
        raw_frames=req.raw_frames,
        overwrite=req.overwrite,
        reconnect_timeout_s=req.reconnect_timeout_s,
    )
    recorder = Recorder(options, lambda p: progress(progress_step(p)), should_stop=lambda: cancel.requested, tap=tap)
    return recorder.run()
