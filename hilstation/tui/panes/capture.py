"""3 Capture: record the board's stream to an MCAP capture while the live view keeps running."""

from __future__ import annotations

import time
from pathlib import Path
from typing import ClassVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal
from textual.widgets import Input, Label, ProgressBar, Static

from hilstation.bench import tune as tune_workflow
from hilstation.bench.capture import CaptureRequest, CaptureResult, capture, default_capture_path
from hilstation.bench.progress import Cancel, Step
from hilstation.calib import calibrate as calibration
from hilstation.durations import format_duration_s, parse_duration_s
from hilstation.errors import HilstationError, UsageError
from hilstation.tui.jobs import Job, not_connected, on_screen
from hilstation.tui.messages import CaptureFinished, StartJob, StopJob
from hilstation.tui.panes.base import Pane


def needs() -> str:
    """What the next tabs want of a capture, from the very limits their workflows check (no copy of a number)."""
    return (
        f"4 Calibrate wants at least {calibration.MIN_STATIONARY_S:g} s of device time (an hour for bias "
        f"instability and rate random walk);\n7 Tune at least {tune_workflow.MIN_DEVICE_S:g} s"
    )


class CapturePane(Pane):
    TITLE = "Capture"
    PANE_ID = "capture"
    HELP = "record a stretch of device time to an MCAP capture (the live view keeps running)"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding(
            "r",
            "toggle_record",
            "record/stop",
            tooltip="record the stream for the duration given; pressed again, stop (the file says interrupted)",
        ),
    ]

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.result: CaptureResult | None = None
        self.recording: Path | None = None
        self._started = 0.0

    def compose(self) -> ComposeResult:
        with Horizontal():
            yield Label("duration")
            yield Input("1h", id="cap-duration", placeholder="device time: 90s, 10m, 1h")
            yield Label("label")
            yield Input("", id="cap-label", placeholder="a short name")
        with Horizontal():
            yield Label("notes")
            yield Input("", id="cap-notes", placeholder="setup, temperature, ...")
        with Horizontal():
            yield Label("file")
            yield Input("", id="cap-out", placeholder="captures/<uid>-<UTC>.mcap")
        yield ProgressBar(total=1.0, id="cap-progress", show_eta=False)
        yield Static(
            f"r starts a recording (the duration is device time); r again stops it with a complete file\n{needs()}",
            id="cap-figures",
        )

    def default_out(self) -> Path:
        info = None if self.link is None else self.link.info
        return default_capture_path(self.captures, None if info is None else info.device_uid)

    def action_toggle_record(self) -> None:
        if self.recording is not None:
            self.post_message(StopJob())
            return
        try:
            duration_s = parse_duration_s(self.query_one("#cap-duration", Input).value)
        except UsageError as exc:
            self.say(str(exc), error=True)
            return
        text = self.query_one("#cap-out", Input).value.strip()
        out = Path(text) if text else self.default_out()
        link = self.link
        request = CaptureRequest(
            port=self.port or "",
            out=out,
            duration_s=duration_s,
            label=self.query_one("#cap-label", Input).value,
            notes=self.query_one("#cap-notes", Input).value,
        )
        make_parent = not text  # the default folder is created; a folder the user typed must exist
        if link is None:
            self.say(not_connected(link), error=True)
            return
        live = link.live

        def work(cancel: Cancel) -> CaptureResult:
            return capture(request, self._progress, cancel, tap=live, make_parent=make_parent)

        def started() -> None:
            self.recording = out
            self._started = time.monotonic()
            short = duration_s < max(calibration.MIN_STATIONARY_S, tune_workflow.MIN_DEVICE_S)
            self.say(f"recording into {out} (r stops)" + (f"; too short for them: {needs()}" if short else ""))

        self.post_message(
            StartJob(Job("capture", work, self._done, needs_port=True, failed=self._failed, started=started))
        )

    def _progress(self, step: Step) -> None:
        on_screen(self.app, self._show_progress, step)

    def _show_progress(self, step: Step) -> None:
        f = step.figures
        self.query_one("#cap-progress", ProgressBar).update(progress=step.fraction or 0.0)
        state = "" if f["connected"] else "   BOARD DISCONNECTED: reconnecting"
        self.query_one("#cap-figures", Static).update(
            f"{self.recording}\n"
            f"device {format_duration_s(f['device_s'])} of {format_duration_s(f['duration_s'])} "
            f"({100 * (step.fraction or 0.0):.0f}%), remaining "
            f"{format_duration_s(f['remaining_s'])}, wall {format_duration_s(time.monotonic() - self._started)}\n"
            f"{f['samples']:,} samples at {f['rate_hz']:.2f} Hz   lost {f['lost']:,}   link errors "
            f"{f['link_errors']:,}   outages/reconnects {f['outages']}{state}"
        )

    def _done(self, result: CaptureResult) -> None:
        self.recording = None
        self.result = result
        self.tell(CaptureFinished(result.path))
        outages = len(result.outages)
        self.query_one("#cap-figures", Static).update(
            f"{result.path}: {result.samples:,} samples, {format_duration_s(result.device_s)} of device time in "
            f"{format_duration_s(result.wall_s)}; {result.lost} lost in {result.gaps} gaps, {result.link_errors} "
            f"link errors, {outages} outage{'s' * (outages != 1)}; {result.reason}"
        )
        self.say(f"saved {result.path} ({result.reason}); 4 Calibrate, 5 Thermal, 7 Tune use it")

    def _failed(self, exc: HilstationError) -> None:
        self.recording = None
