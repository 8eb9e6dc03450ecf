"""4 Calibrate: the capture just recorded (or one picked) through the calibration, with the report as tables."""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, VerticalScroll
from textual.widgets import Checkbox, ContentSwitcher, DataTable, Input, Label, ProgressBar, Static

from hilstation.bench.calibrate import CalibrateRequest, CalibrationRun, calibrate
from hilstation.bench.progress import Cancel, Step
from hilstation.calib.gyro import bias_readings_text
from hilstation.errors import HilstationError
from hilstation.tui.jobs import Job, on_screen
from hilstation.tui.messages import RecordWritten, StartJob
from hilstation.tui.panes.base import Made, Pane
from hilstation.tui.panes.files import FilePicker, capture_files
from hilstation.tui.panes.live import AXIS_COLORS, XYZ
from hilstation.tui.plot import Plot, Series


def fmt(value: float | None, spec: str) -> str:
    """A figure, or a dash for a term the record does not reach (the notes say why)."""
    return "-" if value is None else format(value, spec)


class CalibratePane(Pane):
    TITLE = "Calibrate"
    PANE_ID = "calibrate"
    HELP = "bias, noise, drift, Allan terms and offsets of a capture, into the board's calibration record"
    FOLLOWS: ClassVar[dict[Made, str]] = {"last_capture": "#cal-file"}
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding(
            "c",
            "calibrate",
            "calibrate",
            tooltip="run the calibration of the capture in the field; the record goes to calibration/<uid>.json",
        ),
        Binding(
            "o",
            "pick",
            "pick",
            tooltip="pick a capture from the captures folder, sample_logs/ or the working folder",
        ),
        Binding(
            "a",
            "toggle_allan",
            "Allan",
            tooltip="switch between the report's tables and the gyro Allan deviation plot",
        ),
    ]

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.run_result: CalibrationRun | None = None

    def compose(self) -> ComposeResult:
        with Horizontal(id="cal-row"):
            yield Label("capture")
            yield Input("", id="cal-file", placeholder="the last capture, or o to pick one")
            yield Label("up")
            yield Input("+z", id="cal-up")
            yield Checkbox("tumble", id="cal-tumble")
        with Horizontal(id="cal-progress"):
            yield ProgressBar(total=1.0, id="cal-bar", show_eta=False)
            yield Static("", id="cal-stage")
        with ContentSwitcher(initial="cal-tables", id="cal-view"):
            with VerticalScroll(id="cal-tables"):
                yield DataTable(id="cal-gyro", show_cursor=False)
                yield DataTable(id="cal-accel", show_cursor=False)
                yield Static("c runs the calibration of the capture above", id="cal-notes")
            yield Plot(f"Allan deviation, gyro deg/s vs tau s  {XYZ}", id="cal-allan", x_unit="s")

    def on_mount(self) -> None:
        gyro = self.query_one("#cal-gyro", DataTable)
        gyro.header_height = 2
        gyro.add_columns(
            "gyro",
            "bias\ndeg/s",
            "+-95%\ndeg/s",
            "sigma\ndeg/s",
            "drift\ndeg",
            "ARW\ndeg/rt(h)",
            "BI\ndeg/h",
            "RRW\ndeg/h/rt(h)",
        )
        accel = self.query_one("#cal-accel", DataTable)
        accel.header_height = 2
        accel.add_columns("accel", "sigma\ng", "VRW\nm/s/rt(h)", "offset\ng", "scale\nerror", "misalign\ndeg")

    def action_pick(self) -> None:
        folders = [self.captures, Path("sample_logs"), Path()]

        def picked(path: Path | None) -> None:
            if path is not None:
                self.query_one("#cal-file", Input).value = str(path)

        self.app.push_screen(FilePicker(capture_files(folders)), picked)

    def action_toggle_allan(self) -> None:
        view = self.query_one("#cal-view", ContentSwitcher)
        view.current = "cal-allan" if view.current == "cal-tables" else "cal-tables"

    def action_calibrate(self) -> None:
        text = self.query_one("#cal-file", Input).value.strip()
        if not text:
            self.say("no capture: record one on 3 Capture, or o to pick a file", error=True)
            return
        tumble = self.query_one("#cal-tumble", Checkbox).value
        request = CalibrateRequest(
            capture=Path(text), up=self.query_one("#cal-up", Input).value.strip() or "+z", tumble=tumble
        )

        def work(cancel: Cancel) -> CalibrationRun:
            return calibrate(request, self._progress, cancel)

        def started() -> None:
            self.say(f"calibrating {text} ...")

        self.post_message(
            StartJob(Job("calibrate", work, self.show_run, needs_port=False, failed=self._failed, started=started))
        )

    def _progress(self, step: Step) -> None:
        on_screen(self.app, self._show_step, step)

    def _show_step(self, step: Step) -> None:
        self.query_one("#cal-bar", ProgressBar).update(progress=step.fraction or 0.0)
        self.query_one("#cal-stage", Static).update(step.message)

    def show_run(self, run: CalibrationRun) -> None:
        self.run_result = run
        if run.record_path is not None:
            self.tell(RecordWritten(run.record_path))
        self.query_one("#cal-bar", ProgressBar).update(progress=1.0)
        gyro = self.query_one("#cal-gyro", DataTable)
        accel = self.query_one("#cal-accel", DataTable)
        gyro.clear()
        accel.clear()
        notes: list[str] = []
        meta = run.meta
        head = f"{meta.samples:,} samples, {meta.lost_samples} lost"
        st, mp = run.stationary, run.multi_position
        if st is not None:
            for g in st.gyro:
                gyro.add_row(
                    g.axis,
                    f"{g.bias_dps:+.5f}",
                    f"{g.bias_ci95_dps:.5f}",
                    f"{g.sigma_dps:.5f}",
                    f"{g.drift_deg:+.2f}",
                    fmt(g.arw_deg_per_sqrt_h, ".4f"),
                    fmt(g.bias_instability_deg_per_h, ".3f"),
                    fmt(g.rrw_deg_per_h_per_sqrt_h, ".3f"),
                )
            for a, off in zip(st.accel, st.accel_offsets.offset_g, strict=True):
                accel.add_row(a.axis, f"{a.sigma_g:.5f}", fmt(a.vrw_mps_per_sqrt_h, ".4f"), f"{off:+.5f}", "-", "-")
            notes.append(
                f"{head}; {st.duration_s:.0f} s used; pitch sigma {st.accel_pitch_sigma_deg:.4f} deg, "
                f"roll sigma {st.accel_roll_sigma_deg:.4f} deg (accelerometer)"
            )
            notes.append(f"the bias interval assumes of the slow noise: {bias_readings_text(st.gyro)}")
            if st.temperature is not None:
                t = st.temperature
                notes.append(f"temperature {t.range_degc[0]:.2f} .. {t.range_degc[1]:.2f} degC ({t.note})")
            for name, label in (("N", "ARW"), ("B", "BI"), ("K", "RRW"), ("Q", "Q"), ("R", "R")):
                reasons = {g.fit.terms[name].note for g in st.gyro if g.fit.terms[name].value is None}
                if reasons:
                    notes.append(f"gyro {label} ({name}) not reported: {'; '.join(sorted(reasons))}")
            self.query_one("#cal-allan", Plot).set_data(
                [Series(g.curve.tau_s, g.curve.adev, AXIS_COLORS[i], g.axis) for i, g in enumerate(st.gyro)],
                log_x=True,
                log_y=True,
                subtitle="N at tau 1 s: " + " ".join(fmt(g.fit.terms["N"].value, ".2e") for g in st.gyro),
            )
        if mp is not None:
            angles = mp.misalignment_deg
            for i, axis in enumerate("xyz"):
                ang = "n/d" if angles is None else f"{angles[i]:+.4f}"
                accel.add_row(axis, "-", "-", f"{mp.offset_g[i]:+.5f}", f"{mp.scale_error[i]:+.5f}", ang)
            notes += list(mp.notes)
            notes.append(
                f"{head}; {mp.poses} static poses; residual |a| - 1 g rms {mp.residual_rms_mg:.3f} mg, max "
                f"{mp.residual_max_mg:.3f} mg (before {mp.residual_before_rms_mg:.1f} mg)"
            )
        notes.append(f"record written to {run.record_path}")
        self.query_one("#cal-notes", Static).update("\n".join(notes))
        self.query_one("#cal-stage", Static).update("done")
        self.say(f"calibrated: record written to {run.record_path} (7 Tune, 8 Push)")

    def _failed(self, exc: HilstationError) -> None:
        """The reason where it has room (the notes, under the tables), kept there until the next run."""
        self.query_one("#cal-stage", Static).update("failed")
        self.query_one("#cal-notes", Static).update(f"calibrate failed: {exc}")
