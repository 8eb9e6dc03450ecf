"""7 Tune: grid search of b and the pre-filter windows; the paper's configuration beside the winner, the
Pareto front drawn and listed, any front member adoptable as the record's parameters."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal
from textual.widgets import Checkbox, ContentSwitcher, DataTable, Input, Label, ProgressBar, Static

from hilstation.bench.progress import Cancel, Step
from hilstation.bench.tune import TuneRequest, TuneRun, adopt, fusion_grid_path, tune
from hilstation.errors import HilstationError
from hilstation.tui.jobs import Job, on_screen
from hilstation.tui.messages import RecordWritten, StartJob
from hilstation.tui.panes.base import Made, Pane
from hilstation.tui.plot import Plot, Series

if TYPE_CHECKING:
    from hilstation.tune.search import Candidate


def _budget(text: str, what: str) -> float | None:
    text = text.strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{what} {text!r} is not a number") from None
    if not value > 0:
        raise ValueError(f"{what} must be positive")
    return value


def cells(label: str, c: Candidate) -> tuple[str, ...]:
    return (
        label,
        f"{c.b:g}" + (f" ki {c.ki:g}" if c.ki else ""),
        f"{c.gyro_median_len}/{c.gyro_avg_len}",
        f"{c.accel_median_len}/{c.accel_avg_len}",
        f"{c.sigma_pitch_deg:.4f}",
        f"{c.tracking_deg:.3f}",
        f"{c.settling_s:.2f}",
        f"{1000 * c.gyro_delay_s:.0f}/{1000 * c.accel_delay_s:.0f}",
    )


COLUMNS = ("", "b", "gyro\nmed/avg", "accel\nmed/avg", "sigma\ndeg", "track\ndeg", "settle\ns", "delay\ng/a ms")


class TunePane(Pane):
    TITLE = "Tune"
    PANE_ID = "tune"
    HELP = "grid search of the filter chain against the stated objective, within editable budgets"
    FOLLOWS: ClassVar[dict[Made, str]] = {"last_capture": "#tune-file"}
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("t", "tune", "tune", tooltip="search the grid on the capture in the field, within the budgets given"),
        Binding(
            "u",
            "use_candidate",
            "use row",
            tooltip="make the highlighted front row the record's parameters (marked as chosen by hand)",
        ),
        Binding("f", "toggle_front", "table/plot", tooltip="switch the Pareto front between its table and its plot"),
    ]

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.run_result: TuneRun | None = None
        self.front: list[Candidate] = []

    def compose(self) -> ComposeResult:
        with Horizontal(classes="row"):
            yield Label("capture")
            yield Input("", id="tune-file", placeholder="a stationary capture")
            yield Label("settle s")
            yield Input("", id="tune-settle", placeholder="free")
            yield Label("delay ms")
            yield Input("", id="tune-delay", placeholder="paper")
        with Horizontal(id="tune-progress"):
            yield Checkbox("bias integrator too", id="tune-fusion")
            yield ProgressBar(total=1.0, id="tune-bar", show_eta=False)
            yield Static("", id="tune-stage")
        yield DataTable(id="tune-summary", show_cursor=False)
        yield Static(
            "t searches the grid for the lowest tracking error within the paper's sigma and delays (each path); "
            "settling free unless given",
            id="tune-why",
        )
        with ContentSwitcher(initial="tune-front", id="tune-view"):
            yield DataTable(id="tune-front", cursor_type="row")
            yield Plot("Pareto front: stationary pitch sigma deg vs tracking error deg", id="tune-plot", x_unit="deg")

    def on_mount(self) -> None:
        for table_id in ("#tune-summary", "#tune-front"):
            table = self.query_one(table_id, DataTable)
            table.header_height = 2
            table.add_columns(*COLUMNS)

    def action_toggle_front(self) -> None:
        view = self.query_one("#tune-view", ContentSwitcher)
        view.current = "tune-plot" if view.current == "tune-front" else "tune-front"

    def action_tune(self) -> None:
        text = self.query_one("#tune-file", Input).value.strip()
        if not text:
            self.say("no capture: record one on 3 Capture or type its path", error=True)
            return
        try:
            settle = _budget(self.query_one("#tune-settle", Input).value, "settling budget")
            delay = _budget(self.query_one("#tune-delay", Input).value, "delay budget")
        except ValueError as exc:
            self.say(str(exc), error=True)
            return
        request = TuneRequest(
            capture=Path(text),
            grid=fusion_grid_path() if self.query_one("#tune-fusion", Checkbox).value else None,
            record=self.last_record,
            max_settling_s=settle,  # the tracking objective budgets drift recovery only when asked
            max_gyro_delay_ms=delay,
            max_accel_delay_ms=delay,
            jobs=os.cpu_count() or 1,  # from a fork server: this process has threads (hilstation.bench.tune)
        )

        def work(cancel: Cancel) -> TuneRun:
            return tune(request, self._progress, cancel)

        def started() -> None:
            self.say(f"tuning on {text} ...")

        self.post_message(
            StartJob(Job("tune", work, self.show_run, needs_port=False, failed=self._failed, started=started))
        )

    def _progress(self, step: Step) -> None:
        on_screen(self.app, self._show_step, step)

    def _show_step(self, step: Step) -> None:
        self.query_one("#tune-bar", ProgressBar).update(progress=step.fraction or 0.0)
        f = step.figures
        done = f"{f['done']} of {f['of']}" if "done" in f else ""
        self.query_one("#tune-stage", Static).update(step.message or done)

    def show_run(self, run: TuneRun) -> None:
        self.run_result = run
        self.tell(RecordWritten(run.record_path))
        self.query_one("#tune-bar", ProgressBar).update(progress=1.0)
        summary = self.query_one("#tune-summary", DataTable)
        summary.clear()
        summary.add_row(*cells("paper", run.paper))
        summary.add_row(*cells("in record", run.chosen))
        for name, label in (("complementary", "best f0"), ("bias_integrator", "best f1")):
            if name in run.by_fusion:
                best = run.by_fusion[name]
                none = (label, "none", "within", "the", "budgets", *[""] * (len(COLUMNS) - 5))
                summary.add_row(*(cells(label, best) if best else none))
        # the workflow's verdict (the CLI prints its full form): the gains and what the winner gives up for them
        self.query_one("#tune-why", Static).remove_class("failed")
        self.query_one("#tune-why", Static).update(
            f"{run.summary['combinations']} combinations in {run.summary['seconds']:.1f} s: "
            f"{run.summary['verdict_brief']}; {run.choice.why}"
        )
        self.front = list(run.front)
        front = self.query_one("#tune-front", DataTable)
        front.clear()
        for i, c in enumerate(self.front):
            mark = "winner" if c == run.choice.winner else ("paper" if c == run.paper else "")
            front.add_row(*cells(mark, c), key=str(i))
        everyone = run.candidates
        plot = self.query_one("#tune-plot", Plot)
        tracking = run.choice.objective == "tracking"
        # the front of the objective's trade-off: sigma against tracking error, or against settling time
        x_name = "tracking_deg" if tracking else "settling_s"
        plot.border_title = (
            "Pareto front: stationary pitch sigma deg vs tracking error deg"
            if tracking
            else "Pareto front: stationary pitch sigma deg vs settling time s"
        )
        plot.x_unit = "deg" if tracking else "s"

        def series(cands: list[Candidate], colour: str, name: str) -> Series:
            return Series(
                np.array([float(getattr(c, x_name)) for c in cands]),
                np.array([c.sigma_pitch_deg for c in cands]),
                colour,
                name,
                points=True,
            )

        plot.set_data(
            [
                series(everyone, "grey50", "all"),
                series(self.front, "cyan", "front"),
                series([run.paper], "yellow", "paper"),
                series([run.choice.winner], "green", "winner"),
            ],
            subtitle="[grey50]all[/] [cyan]front[/] [yellow]paper[/] [green]winner[/]",
        )
        self.say(f"tuned: parameters written to {run.record_path} (u uses the highlighted front row instead)")

    def action_use_candidate(self) -> None:
        run = self.run_result
        table = self.query_one("#tune-front", DataTable)
        if run is None or not self.front or not 0 <= table.cursor_row < len(self.front):
            self.say("nothing to choose: run t first", error=True)
            return
        chosen = self.front[table.cursor_row]
        try:
            self.show_run(adopt(run, chosen))
        except HilstationError as exc:
            self.say(f"cannot write the record: {exc}", error=True)
            return
        self.say(f"the record now holds {chosen.label} (b, windows gyro/accel median/average) ({run.record_path})")

    def _failed(self, exc: HilstationError) -> None:
        """The reason where it has room (the lines under the summary), kept there until the next search: the
        stage's one line would cut it, and the message line is the next message's."""
        self.query_one("#tune-stage", Static).update("failed")
        why = self.query_one("#tune-why", Static)
        why.update(f"tune failed: {exc}")
        why.add_class("failed")
