"""5 Thermal: a soak-and-warm run at the bench. While the board streams, the watch's figures (T now, dT/dt, the
coverage of the range in 1 degC bins, still or moving, enough or what is missing; hilstation.bench.thermal_watch);
the warm-up recorded as 3 Capture records; the thermal fit of a capture (`hilstation calibrate --thermal`) as
tables, its residuals and its bias curve against temperature; the record written as 4 Calibrate writes it."""

from __future__ import annotations

import contextlib
import math
import re
import time
from pathlib import Path
from typing import ClassVar

import numpy as np
import numpy.typing as npt
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, VerticalScroll
from textual.css.query import NoMatches
from textual.widgets import ContentSwitcher, DataTable, Input, Label, ProgressBar, Static

from hilstation.bench.board import BoardLink
from hilstation.bench.calibrate import CalibrateRequest, CalibrationRun, calibrate, thermal_lines
from hilstation.bench.capture import CaptureRequest, CaptureResult, capture, default_capture_path
from hilstation.bench.progress import Cancel, Step
from hilstation.bench.thermal_watch import ThermalWatch, WatchState, coverage_row, shade_legend
from hilstation.calib.thermal import MAX_RAMP_DEGC_PER_MIN, ThermalAxis, ThermalFit, ThermalSensor
from hilstation.durations import format_duration_s, parse_duration_s
from hilstation.errors import HilstationError, UsageError
from hilstation.protocol.messages import Status
from hilstation.tui.jobs import Job, not_connected, on_screen
from hilstation.tui.messages import CaptureFinished, RecordWritten, StartJob, StopJob
from hilstation.tui.panes.base import Made, Pane
from hilstation.tui.panes.files import FilePicker, capture_files
from hilstation.tui.panes.live import AXIS_COLORS, XYZ
from hilstation.tui.plot import Plot, Series

FEED_EVERY_S = 0.25  # the watch takes the live view's new samples 4 times a second, whichever tab is shown
VIEWS = ("tables", "residuals", "curve")  # what v cycles through
COOLING_COLORS = ("light_pink1", "pale_green1", "light_sky_blue1")  # each axis's pale colour: its cooling bins
WATCH_LINES = 5


def sci(value: float, digits: int = 2, *, sign: bool = True) -> str:
    """A number in short scientific form, "+3.09e-2" (the exponent without its padding zero: the tables fit 80
    columns)."""
    text = format(value, f"{'+' if sign else ''}.{digits}e")
    return re.sub(r"e([+-])0(\d)$", r"e\1\2", text)


def axis_cells(a: ThermalAxis, at_ref_digits: int) -> tuple[str, ...]:
    """One axis's row: order, the value at T_ref and the coefficients over their 95% half-widths, the residuals' rms
    over their largest, the largest as % of the raw bins' peak-to-peak, the heating-cooling gap over its largest."""
    coeffs = [
        f"{sci(c)}\n+-{sci(h, 1, sign=False)}" if k < a.order else "-"
        for k, (c, h) in enumerate(zip(a.coeffs, a.coeffs_ci95, strict=True))
    ]
    gap = "-" if a.gap is None or a.gap_max is None else f"{sci(a.gap)}\n({sci(a.gap_max, 1, sign=False)})"
    return (
        a.axis,
        str(a.order),
        f"{a.at_ref:+.{at_ref_digits}f}\n+-{sci(a.at_ref_ci95, 1, sign=False)}",
        *coeffs,
        f"{sci(a.residual_rms, sign=False)}\n{sci(a.residual_max, sign=False)}",
        "-" if math.isnan(a.left_fraction) else f"{a.left_fraction * 100:.{1 if a.left_fraction < 1 else 0}f}",
        gap,
    )


def columns(name: str, unit: str) -> tuple[tuple[str, int], ...]:
    """The tables' headings (the sensor's unit in the first) and widths: the same for both, so that they line up,
    and within 80 columns."""
    return (
        (f"{name}\n{unit}", 5),
        ("ord", 3),
        ("at T_ref\n+-95%", 8),
        ("c1\n/degC", 8),
        ("c2\n/degC^2", 8),
        ("c3\n/degC^3", 8),
        ("resid\nrms/max", 7),
        ("max\n%p-p", 4),
        ("gap\n(max)", 8),
    )


def watch_text(s: WatchState, *, width: int, connected: bool, recording: Path | None, status: Status | None) -> Text:
    """The watch's figures in WATCH_LINES lines of at most `width` cells."""
    text = Text()
    if s.temp_degc is None:
        text.append("T -    dT/dt -    " + ("waiting for the board's samples" if connected else "not connected"))
    else:
        text.append(f"T {s.temp_degc:.2f} degC", style="bold")
        ramp = "-" if s.ramp_degc_per_min is None else f"{s.ramp_degc_per_min:+.2f}"
        fast = s.ramp_degc_per_min is not None and abs(s.ramp_degc_per_min) > MAX_RAMP_DEGC_PER_MIN
        text.append(f"   dT/dt {ramp} degC/min", style="bold red" if fast else "bold")
        if s.still is not None:
            text.append("   ")
            text.append(
                f"{'still' if s.still else 'MOVING'} {format_duration_s(s.still_for_s)}",
                style="green" if s.still else "bold red",
            )
        text.append(f"   watched {format_duration_s(s.watched_s)}")
    text.append("\n")
    label_lo = f"{s.coverage.lo_degc:g} "
    label_hi = f" {s.coverage.hi_degc:g} degC"
    row, per_char = coverage_row(s.coverage, max(1, width - len(label_lo) - len(label_hi) - 14))
    text.append("coverage " + (label_lo if row else "-"), style="dim")
    text.append(row, style="cyan")
    if row:
        text.append(label_hi + ("" if per_char == 1 else f" ({per_char:g} degC a cell)"), style="dim")
    text.append("\n")
    if s.t_min_degc is None or s.t_max_degc is None:
        text.append("no still seconds in the fit's bins yet")
    else:
        ramp_max = "-" if s.ramp_max_degc_per_min is None else f"{s.ramp_max_degc_per_min:.2f}"
        text.append(
            f"still {s.t_min_degc:.1f} .. {s.t_max_degc:.1f} degC ({s.range_degc:.1f}), "
            f"{format_duration_s(s.still_s)} still, fastest ramp {ramp_max} degC/min"
        )
    text.append("\n")
    if s.enough:
        text.append(
            "ENOUGH for the fit: "
            + ("r stops the recording, then c fits it" if recording else "c fits its capture (r records one)"),
            style="bold green",
        )
    else:
        text.append("not yet: " + "; ".join(s.missing), style="yellow")
    text.append("\n")
    out_of_cal = 0 if status is None else status.samples_out_of_cal
    if s.hint is not None:
        text.append(s.hint, style="bold")
    elif out_of_cal:
        text.append(f"the board's compensation: {out_of_cal:,} samples outside its calibrated range", style="yellow")
    else:
        text.append(shade_legend(), style="dim")
    return text


class ThermalPane(Pane):
    TITLE = "Thermal"
    PANE_ID = "thermal"
    HELP = "a soak-and-warm run: live temperature, ramp and coverage; the warm-up's capture; the thermal fit"
    FOLLOWS: ClassVar[dict[Made, str]] = {"last_capture": "#th-file"}
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding(
            "r",
            "toggle_record",
            "record/stop",
            tooltip="record the warm-up for the duration given (the watch starts over with it); again, stop it",
        ),
        Binding(
            "c",
            "fit",
            "fit",
            tooltip="the thermal fit of the capture in the field; the record goes to calibration/<uid>.json",
        ),
        Binding(
            "o", "pick", "pick", tooltip="pick a capture from the captures folder, sample_logs/ or the working one"
        ),
        Binding("v", "view", "view", tooltip="the fit's tables, its residuals against temperature, its bias curve"),
    ]

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.watcher = ThermalWatch()
        self.fit: ThermalFit | None = None
        self.run_result: CalibrationRun | None = None
        self.recording: Path | None = None
        self.view_mode = VIEWS[0]
        self._watched: BoardLink | None = None  # the link the watch's samples come from
        self._fed_at = -math.inf
        self._status: Status | None = None

    def compose(self) -> ComposeResult:
        yield Static(self._watch_text(self.watcher.state()), id="th-watch")
        with Horizontal(id="th-row"):
            yield Label("capture")
            yield Input("", id="th-file", placeholder="a warm-up capture, o picks")
            yield Label("up")
            yield Input("+z", id="th-up")
            yield Label("record")
            yield Input("1h", id="th-duration", placeholder="90m")
        with Horizontal(id="th-progress"):
            yield ProgressBar(total=1.0, id="th-bar", show_eta=False)
            yield Static("r records the warm-up, c fits a capture", id="th-stage")
        with ContentSwitcher(initial="th-tables", id="th-view"):
            with VerticalScroll(id="th-tables"):
                yield DataTable(id="th-gyro", show_cursor=False)
                yield DataTable(id="th-accel", show_cursor=False)
                yield Static(
                    "c fits the capture above: the bias and the accelerometer against temperature", id="th-notes"
                )
            with Horizontal(id="th-plots"):
                yield Plot(f"gyro deg/s  {XYZ}", id="th-gyro-plot", x_unit="degC")
                yield Plot(f"accel g  {XYZ}", id="th-accel-plot", x_unit="degC")

    def on_mount(self) -> None:
        for table_id, name, unit in (("#th-gyro", "gyro", "deg/s"), ("#th-accel", "accel", "g")):
            table = self.query_one(table_id, DataTable)
            table.header_height = 2
            for heading, width in columns(name, unit):
                table.add_column(heading, width=width)

    # -- the watch ------------------------------------------------------------------------------------

    def watch_clock(self) -> None:
        """The watch takes the new samples at every FEED_EVERY_S, whichever tab is shown (a run is watched from the
        connect on); the figures are drawn while this tab is."""
        now = time.monotonic()
        if self.is_mounted and now - self._fed_at >= FEED_EVERY_S:
            self._fed_at = now
            with contextlib.suppress(NoMatches):  # the app is closing: its widgets are going away
                self.feed()
                if self.tab == self.PANE_ID:
                    self.show_watch(self.watcher.state())
        super().watch_clock()

    def feed(self) -> None:
        """The live view's samples since the last feed into the watch (a new board starts it over)."""
        link = self.link
        if link is not self._watched:
            self._watched = link
            self.watcher = ThermalWatch()
        if link is None or link.info is None or link.live is None:
            return
        info = link.info
        if not (math.isfinite(info.temp_lsb_per_degc) and info.temp_lsb_per_degc != 0):
            return  # a board that gives no scale for its temperature: nothing to watch
        v = link.live.view()
        self._status = v.status
        if v.t_s.size == 0 or v.temp_raw_lsb.size != v.t_s.size:
            return
        temp = v.temp_raw_lsb / info.temp_lsb_per_degc + info.temp_offset_degc
        self.watcher.add(v.device_time_s + v.t_s, temp, v.gyro_dps, v.accel_g)

    def shown(self) -> None:
        super().shown()
        self.show_watch(self.watcher.state())

    def _watch_text(self, state: WatchState) -> Text:
        width = self.content_region.width if self.is_mounted else 0
        return watch_text(
            state,
            width=width - 2 if width > 2 else 78,  # the Static's padding
            connected=self.link is not None,
            recording=self.recording,
            status=self._status,
        )

    def show_watch(self, state: WatchState) -> None:
        self.query_one("#th-watch", Static).update(self._watch_text(state))

    # -- recording the warm-up ------------------------------------------------------------------------

    def action_toggle_record(self) -> None:
        if self.recording is not None:
            self.post_message(StopJob())
            return
        try:
            duration_s = parse_duration_s(self.query_one("#th-duration", Input).value)
        except UsageError as exc:
            self.say(str(exc), error=True)
            return
        link = self.link
        if link is None or link.info is None:
            self.say(not_connected(link), error=True)
            return
        out = default_capture_path(self.captures, link.info.device_uid, "thermal")
        request = CaptureRequest(port=self.port or "", out=out, duration_s=duration_s, label="thermal warm-up")
        live = link.live

        def work(cancel: Cancel) -> CaptureResult:
            return capture(request, self._progress, cancel, tap=live, make_parent=True)

        def started() -> None:
            self.recording = out
            # the watch starts over with the recording: what it shows is what the capture holds
            view = live.view() if live is not None else None
            self.watcher = ThermalWatch(after_s=view.device_time_s if view is not None and view.t_s.size else -math.inf)
            self._watched = link
            self.show_watch(self.watcher.state())
            self.say(f"recording the warm-up into {out} (r stops; the watch counts from now)")

        job = Job("thermal capture", work, self._recorded, needs_port=True, failed=self._not_recorded, started=started)
        self.post_message(StartJob(job))

    def _progress(self, step: Step) -> None:
        on_screen(self.app, self._show_progress, step)

    def _show_progress(self, step: Step) -> None:
        f = step.figures
        self.query_one("#th-bar", ProgressBar).update(progress=step.fraction or 0.0)
        if "device_s" in f:  # a recording's, in the one line beside the bar
            done = f"{format_duration_s(f['device_s'])} of {format_duration_s(f['duration_s'])}"
            state = f", {f['lost']:,} lost" if f.get("connected", True) else ": RECONNECTING"
            self.query_one("#th-stage", Static).update(done + state)
        else:
            self.query_one("#th-stage", Static).update(step.message)

    def _recorded(self, result: CaptureResult) -> None:
        self.recording = None
        self.tell(CaptureFinished(result.path))
        self.query_one("#th-stage", Static).update(
            f"saved {format_duration_s(result.device_s)}, {result.lost:,} lost ({result.reason})"
        )
        outside = f"; {result.out_of_cal:,} samples outside the board's calibrated range" if result.out_of_cal else ""
        self.say(f"saved {result.path} ({result.reason}){outside}; c fits it")

    def _not_recorded(self, exc: HilstationError) -> None:
        self.recording = None
        self.query_one("#th-stage", Static).update("the recording failed")  # why: on the message line

    # -- the fit --------------------------------------------------------------------------------------

    def action_pick(self) -> None:
        def picked(path: Path | None) -> None:
            if path is not None:
                self.query_one("#th-file", Input).value = str(path)

        self.app.push_screen(FilePicker(capture_files([self.captures, Path("sample_logs"), Path()])), picked)

    def action_fit(self) -> None:
        text = self.query_one("#th-file", Input).value.strip()
        if not text:
            self.say("no capture: r records a warm-up, or o picks a file", error=True)
            return
        request = CalibrateRequest(
            capture=Path(text), up=self.query_one("#th-up", Input).value.strip() or "+z", thermal=True
        )

        def work(cancel: Cancel) -> CalibrationRun:
            return calibrate(request, self._progress, cancel)

        def started() -> None:
            self.say(f"fitting {text} ...")

        self.post_message(
            StartJob(Job("thermal fit", work, self._fitted, needs_port=False, failed=self._failed, started=started))
        )

    def _fitted(self, run: CalibrationRun) -> None:
        self.run_result = run
        if run.record_path is not None:
            self.tell(RecordWritten(run.record_path))
        if run.thermal is None:  # the workflow was asked for it: a run without one is no fit to show
            self._failed(UsageError(f"{run.meta.capture}: the calibration gave no thermal fit"))
            self.say("thermal fit failed: the calibration gave no thermal fit", error=True)
            return
        self.show_fit(run.thermal, run.record_path)
        if run.thermal.enough:
            self.say(f"fitted, enough: {run.record_path} turns the compensation on (8 Push)")
        else:
            self.say(f"fitted, NOT enough (the notes say why): {run.record_path} leaves it as it was")

    def show_fit(self, fit: ThermalFit, record_path: Path | None) -> None:
        """The fit as the two tables, the notes, and the two plots of the view chosen."""
        self.fit = fit
        self.query_one("#th-bar", ProgressBar).update(progress=1.0)
        self.query_one("#th-stage", Static).update("fitted" + ("" if fit.enough else ": NOT enough (the notes)"))
        for table_id, sensor, digits in (("#th-gyro", fit.gyro, 4), ("#th-accel", fit.accel, 5)):
            table = self.query_one(table_id, DataTable)
            table.clear()
            for a in sensor.axes:
                table.add_row(*axis_cells(a, digits), height=2)
        lines = thermal_lines(fit)
        table_lines = 1 + sum(1 + len(s.axes) for s in (fit.gyro, fit.accel))  # the header, each sensor's rows
        notes = [lines[0], "  (each value over its 95% half-width)", *lines[table_lines:]]
        if record_path is not None:
            notes.append(f"  record written to {record_path}")
        self.query_one("#th-notes", Static).update("\n".join(line.removeprefix("  ") for line in notes))
        self._draw_plots()

    def action_view(self) -> None:
        self.view_mode = VIEWS[(VIEWS.index(self.view_mode) + 1) % len(VIEWS)]
        view = self.query_one("#th-view", ContentSwitcher)
        view.current = "th-tables" if self.view_mode == "tables" else "th-plots"
        self._draw_plots()
        if self.fit is None and self.view_mode != "tables":
            self.say("no fit yet: c fits a capture")

    def _draw_plots(self) -> None:
        fit = self.fit
        if fit is None or self.view_mode == "tables":
            return
        for plot_id, name, sensor, means in (
            ("#th-gyro-plot", "gyro", fit.gyro, fit.bins.gyro_dps),
            ("#th-accel-plot", "accel", fit.accel, fit.bins.accel_g),
        ):
            plot = self.query_one(plot_id, Plot)
            if self.view_mode == "residuals":
                plot.border_title = f"{name} residual {sensor.unit}  {XYZ}"
                # about 0 (the midline), so the middle label is the fit itself
                top = 1.05 * max(*(a.residual_max for a in sensor.axes), 1e-12)
                plot.set_data(
                    residual_series(fit, sensor), y_range=(-top, top), subtitle="heating, [italic]pale[/]: cooling"
                )
            else:
                plot.border_title = f"{name} {sensor.unit} less at T_ref  {XYZ}"
                plot.set_data(curve_series(fit, sensor, np.asarray(means)), subtitle="dots bins, line the fit")

    def _failed(self, exc: HilstationError) -> None:
        """The reason where it has room (the notes, under the tables), kept there until the next fit."""
        self.query_one("#th-stage", Static).update("failed")
        self.query_one("#th-notes", Static).update(f"thermal fit failed: {exc}")


def residual_series(fit: ThermalFit, sensor: ThermalSensor) -> list[Series]:
    """Each axis's bin residuals against the bins' temperature as dots, heating's in the axis's colour and cooling's
    in its pale one (a line through hundreds of noisy bins fills the plot), over the midline itself (0)."""
    temp = np.asarray(fit.bins.temp_degc)
    heating = np.asarray(fit.bins.heating, dtype=np.bool_)
    out = [Series(np.array([fit.t_min_degc, fit.t_max_degc]), np.zeros(2), "grey50")]
    for j, a in enumerate(sensor.axes):
        r = np.asarray(a.residuals)
        out.append(Series(temp[heating], r[heating], AXIS_COLORS[j], a.axis, points=True))
        out.append(Series(temp[~heating], r[~heating], COOLING_COLORS[j], points=True))
    return out


def curve_series(fit: ThermalFit, sensor: ThermalSensor, means: npt.NDArray[np.float64]) -> list[Series]:
    """Each axis's bin means (dots; means (M, 3), the bins' order) and the fitted midline (a line) against
    temperature, less the value at T_ref: the thermal swing of every axis on one scale (the accelerometer's z carries
    gravity)."""
    temp = np.asarray(fit.bins.temp_degc)
    grid = np.linspace(fit.t_min_degc, fit.t_max_degc, 200)
    out = []
    for j, a in enumerate(sensor.axes):
        out.append(Series(temp, means[:, j] - a.at_ref, AXIS_COLORS[j], points=True))
        out.append(Series(grid, fit.at(a, grid) - a.at_ref, AXIS_COLORS[j], a.axis))
    return out
