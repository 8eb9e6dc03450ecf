"""8 Push: the diff board vs record, a confirmation, the transaction, read-back, save, reboot; verify;
rollback. Every line is the one `hilstation push` prints, every failure message the one it gives."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal
from textual.widgets import Checkbox, DataTable, Input, Label, ProgressBar, RichLog

from hilstation.bench.progress import Cancel, Step
from hilstation.bench.push import LATEST, PushOutcome, PushRequest, diff_rows, push
from hilstation.bench.verify import Verification, VerifyRequest, verify
from hilstation.durations import parse_duration_s
from hilstation.errors import HilstationError, UsageError
from hilstation.tui.jobs import Job, on_screen
from hilstation.tui.messages import BoardChanged, StartJob
from hilstation.tui.panes.base import Made, Pane, write_log
from hilstation.tui.panes.confirm import Confirm


class PushPane(Pane):
    TITLE = "Push"
    PANE_ID = "push"
    HELP = "push the record's parameters to the board (diff, confirm, transaction, read-back, save, reboot)"
    FOLLOWS: ClassVar[dict[Made, str]] = {"last_record": "#push-record"}
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("d", "diff", "diff", tooltip="the diff board vs record, a dry run: nothing is written"),
        Binding(
            "a", "apply", "push", tooltip="push what the diff lists, after a y/n confirmation (a rollback point first)"
        ),
        Binding(
            "v",
            "verify",
            "verify",
            tooltip="compare the board's filtered pitch/roll with the host chain on its raw samples",
        ),
        Binding(
            "b",
            "rollback",
            "rollback",
            tooltip="restore the values from before the last push, and save them to flash (confirmed)",
        ),
    ]

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.plan: PushOutcome | None = None
        self.outcome: PushOutcome | None = None
        self.verification: Verification | None = None

    def compose(self) -> ComposeResult:
        with Horizontal(classes="row"):
            yield Label("record")
            yield Input("", id="push-record", placeholder="calibration/<board uid>.json")
            yield Checkbox("save", True, id="push-save")
            yield Checkbox("reboot", False, id="push-reboot")
            yield Label("verify")
            yield Input("10s", id="push-verify-s")
        yield DataTable(id="push-diff", show_cursor=False)
        yield ProgressBar(total=1.0, id="push-bar", show_eta=False)
        yield RichLog(id="push-log", wrap=True, markup=False, max_lines=500, min_width=20)  # as the live log

    def on_mount(self) -> None:
        self.query_one("#push-diff", DataTable).add_columns("parameter", "unit", "board", "->", "record")
        log = self.query_one("#push-log", RichLog)
        log.border_title = "push log"
        # at its last line whatever its box does: it shrinks as the diff table fills, after the lines are in
        log.anchor()

    def _request(self, **kw: object) -> PushRequest:
        text = self.query_one("#push-record", Input).value.strip()
        save = self.query_one("#push-save", Checkbox).value
        reboot = self.query_one("#push-reboot", Checkbox).value
        base: dict[str, Any] = {
            "port": self.port or "",
            "record": Path(text) if text else None,
            "save": save,
            "reboot": reboot and save,
            "root": self.root,
        }
        base.update(kw)
        return PushRequest(**base)

    def _log(self, step: Step) -> None:
        on_screen(self.app, self._show_step, step)

    def _show_step(self, step: Step) -> None:
        if step.fraction is not None:
            self.query_one("#push-bar", ProgressBar).update(progress=step.fraction)
        if step.lasting:
            write_log(self.query_one("#push-log", RichLog), step.message)

    def _show_diff(self, outcome: PushOutcome) -> None:
        table = self.query_one("#push-diff", DataTable)
        table.clear()
        for name, unit, old, new in diff_rows(outcome.plan.changes):
            table.add_row(name, unit, old, "->", new)
        if not outcome.plan.changes:
            table.add_row("(nothing differs)", "", "", "", "")

    def action_diff(self) -> None:
        self._run_push(self._request(dry_run=True), "diff", self._diffed)

    def _diffed(self, outcome: PushOutcome) -> None:
        self.plan = outcome
        self._show_diff(outcome)
        n = len(outcome.plan.changes)
        self.say(f"{n} parameter{'s' * (n != 1)} differ: a pushes them" if n else "the board already runs these")

    def action_apply(self) -> None:
        plan = self.plan
        if plan is None:
            self.say("d shows the diff first; a then pushes what it lists", error=True)
            return
        request = self._request(expected_changes=plan.plan.changes)
        if plan.plan.source and request.record is not None and str(request.record) != plan.plan.source:
            self.say("the record changed since the diff: d again", error=True)
            return
        n = len(plan.plan.changes)
        steps = ["push", "read back"] + (["save"] if request.save else []) + (["reboot"] if request.reboot else [])
        question = (
            f"Push {n} parameter{'s' * (n != 1)} from {plan.plan.source} to board "
            f"{plan.plan.info.device_uid.hex()}?\n({', '.join(steps)}; a rollback point is written first)"
        )

        def answered(yes: bool | None) -> None:
            if yes:
                self._run_push(request, "push", self._pushed)
            else:
                self.say("nothing was pushed")

        self.app.push_screen(Confirm(question), answered)

    def _pushed(self, outcome: PushOutcome) -> None:
        """The tab shows what the board runs now: nothing left to push (read back bit for bit), the bar full."""
        self.outcome = outcome
        self.plan = None
        self.query_one("#push-bar", ProgressBar).update(progress=1.0)
        n = len(outcome.plan.changes)
        what = "rolled back" if outcome.plan.rollback else "pushed"
        flash = (
            f"saved to flash slot {'AB'[outcome.saved.slot] if outcome.saved.slot < 2 else outcome.saved.slot}"
            if outcome.saved is not None
            else "not saved: a power cycle brings back what flash holds"
        )
        table = self.query_one("#push-diff", DataTable)
        table.clear()
        table.add_row(f"(nothing differs: {what}, generation {outcome.generation}; d diffs again)", "", "", "", "")
        self.say(
            f"{what} {n} parameter{'s' * (n != 1)}: generation {outcome.generation}, {flash}; "
            "v verifies the board against the host chain"
        )
        self.tell(BoardChanged())  # 9 Params reads the board again

    def action_rollback(self) -> None:
        def answered(yes: bool | None) -> None:
            if yes:
                self._run_push(
                    self._request(record=None, rollback=LATEST, save=True, reboot=False), "rollback", self._pushed
                )

        self.app.push_screen(
            Confirm("Restore the values the board had before the last push (and save them)?"), answered
        )

    def _run_push(self, request: PushRequest, name: str, done: Callable[[PushOutcome], None]) -> None:
        link = self.link
        tap = None if link is None else link.live

        def work(cancel: Cancel) -> PushOutcome:
            return push(request, self._log, cancel, tap=tap)

        write_log(self.query_one("#push-log", RichLog), f"--- {name} ---")
        self.query_one("#push-bar", ProgressBar).update(progress=0.0)  # this run's steps, not the last one's
        self.post_message(StartJob(Job(name, work, done, needs_port=True, failed=self._failed)))

    def _failed(self, exc: HilstationError) -> None:
        write_log(self.query_one("#push-log", RichLog), f"error: {exc}")

    def action_verify(self) -> None:
        try:
            duration_s = parse_duration_s(self.query_one("#push-verify-s", Input).value)
        except UsageError as exc:
            self.say(str(exc), error=True)
            return
        request = VerifyRequest(port=self.port or "", duration_s=duration_s)
        link = self.link
        tap = None if link is None else link.live

        def work(cancel: Cancel) -> Verification:
            return verify(request, self._log, cancel, tap=tap)

        write_log(self.query_one("#push-log", RichLog), "--- verify ---")
        self.post_message(StartJob(Job("verify", work, self._verified, needs_port=True, failed=self._failed)))

    def _verified(self, v: Verification) -> None:
        self.verification = v
        s = v.summary
        verdict = "PASS" if v.passed else "FAIL"
        line = (
            f"{verdict}: {s['compared']} samples compared, largest difference pitch {s['max_pitch_err_deg']:.2e} / "
            f"roll {s['max_roll_err_deg']:.2e} deg (tolerance {s['tolerance_deg']:g}), generation {s['generation']}"
        )
        write_log(self.query_one("#push-log", RichLog), line)
        self.say(line, error=not v.passed)
