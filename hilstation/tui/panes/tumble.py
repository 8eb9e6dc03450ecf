"""6 Tumble: guided multi-position calibration of the accelerometer, face by face, into one capture."""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import numpy as np
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.widgets import Static

from hilstation.bench.calibrate import CalibrateRequest, CalibrationRun, calibrate, multi_position_lines
from hilstation.bench.capture import DAY_S, CaptureRequest, CaptureResult, capture, default_capture_path
from hilstation.bench.poses import FACE_NAMES, FACES, PoseGuide, PoseState
from hilstation.bench.progress import Cancel
from hilstation.errors import HilstationError, InternalError
from hilstation.tui.jobs import Job, not_connected
from hilstation.tui.messages import CaptureFinished, StartJob, StopJob
from hilstation.tui.panes.base import Pane


class TumblePane(Pane):
    TITLE = "Tumble"
    PANE_ID = "tumble"
    HELP = "guided six-face accelerometer calibration: the screen names each pose, detects it, then fits"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding(
            "g",
            "guide",
            "guide on/off",
            tooltip="start the guided six-face tumble (one capture, then the fit), or stop it",
        ),
    ]

    def __init__(self, *, id: str | None = None, dwell_s: float = 5.0) -> None:
        super().__init__(id=id)
        self.guide: PoseGuide | None = None
        self.dwell_s = dwell_s
        self.recording: Path | None = None
        self.state: PoseState | None = None
        self.fit: CalibrationRun | None = None
        self._first_sample = 0  # the live view's sample count when the recording began

    def compose(self) -> ComposeResult:
        yield Static(self._faces_text(()), id="faces")
        yield Static(
            "g starts: the board is recorded while you turn it; hold each face still for a few seconds", id="pose"
        )
        yield Static("", id="tumble-result")

    @staticmethod
    def _faces_text(done: tuple[str, ...], current: str | None = None) -> Text:
        text = Text()
        for face in FACES:
            mark = "[x]" if face in done else ("[>]" if face == current else "[ ]")
            style = "green" if face in done else ("yellow" if face == current else "")
            text.append(f"{mark} {face:<3} {FACE_NAMES[face]}\n", style=style)
        return text

    def action_guide(self) -> None:
        if self.recording is not None:
            self.post_message(StopJob())
            return
        link = self.link
        if link is None or link.info is None:
            self.say(not_connected(link), error=True)
            return
        out = default_capture_path(self.captures, link.info.device_uid, "tumble")
        request = CaptureRequest(port=self.port or "", out=out, duration_s=DAY_S, label="tumble")
        live = link.live

        def work(cancel: Cancel) -> CaptureResult:
            return capture(request, lambda _step: None, cancel, tap=live, make_parent=True)

        self.guide = PoseGuide(dwell_s=self.dwell_s)
        self.fit = None
        self._first_sample = live.samples if live is not None else 0

        def started() -> None:
            self.recording = out
            self.query_one("#tumble-result", Static).update("")
            self.say(f"recording the tumble into {out} (g stops)")

        job = Job("tumble capture", work, self._captured, needs_port=True, failed=self._failed, started=started)
        self.post_message(StartJob(job))

    def tick(self) -> None:
        live, guide = None if self.link is None else self.link.live, self.guide
        if live is None or guide is None or self.recording is None:
            return
        v = live.view()
        # only what arrived since g, which the recording holds: a face seen in the samples before it (the board
        # still on its first face while the capture opens the port) would count a pose the fit never gets
        new = live.samples - self._first_sample
        if new <= 0:
            return
        last = np.flatnonzero(v.t_s >= -1.0)[-new:]
        state = self.state = guide.update(v.device_time_s, v.gyro_dps[last], v.accel_g[last])
        self.show_state(state)
        if state.next_face is None:
            self.post_message(StopJob())

    def show_state(self, state: PoseState) -> None:
        """The faces done, the face the board shows now and the next one to turn to."""
        self.query_one("#faces", Static).update(self._faces_text(state.done, state.current))
        if state.next_face is None:
            self.query_one("#pose", Static).update("all six faces done: fitting ...")
            return
        now = "moving" if state.current is None else f"still on {state.current} for {state.still_s:.1f} s"
        if state.current is not None and state.current in state.done:
            now += " (done already)"
        self.query_one("#pose", Static).update(
            f"next: turn the board {state.next_face} up ({FACE_NAMES[state.next_face]}), hold it still "
            f"{self.dwell_s:g} s   now: {now}"
        )

    def _captured(self, result: CaptureResult) -> None:
        self.recording = None
        self.tell(CaptureFinished(result.path))
        guide = self.guide
        if guide is None or not guide.complete:
            self.query_one("#pose", Static).update(f"stopped before all faces were done; {result.path} kept")
            return
        request = CalibrateRequest(capture=result.path, tumble=True)

        def work(cancel: Cancel) -> CalibrationRun:
            return calibrate(request, lambda _s: None, cancel)

        self.post_message(StartJob(Job("tumble fit", work, self._fitted, needs_port=False, failed=self._refused)))

    def _fitted(self, run: CalibrationRun) -> None:
        self.fit = run
        mp = run.multi_position
        if mp is None:
            raise InternalError(f"the tumble fit of {run.meta.capture} has no multi-position result")
        rows = [
            f"{mp.poses} static poses in {run.meta.capture}",
            f"residual |a| - 1 g: rms {mp.residual_rms_mg:.3f} mg, max {mp.residual_max_mg:.3f} mg "
            f"(before: rms {mp.residual_before_rms_mg:.1f} mg)",
        ]
        rows += multi_position_lines(mp)
        rows.append(f"record written to {run.record_path}")
        self.query_one("#pose", Static).update("fitted")
        self.query_one("#tumble-result", Static).update("\n".join(rows))
        self.say(f"tumble fit: residual rms {mp.residual_rms_mg:.3f} mg; record {run.record_path}")

    def _refused(self, exc: HilstationError) -> None:
        self.query_one("#pose", Static).update("the fit refused the capture")
        self.query_one("#tumble-result", Static).update(f"refused: {exc}")

    def _failed(self, exc: HilstationError) -> None:
        self.recording = None
