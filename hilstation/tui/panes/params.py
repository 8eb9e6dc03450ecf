"""9 Parameters: every parameter with unit, range, default and whether it differs from flash; edits are
checked against the schema as they are typed and committed together as one transaction."""

from __future__ import annotations

from typing import ClassVar

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal
from textual.widgets import Checkbox, DataTable, Input, Label

from hilstation.bench.board import BoardLink, Parameters, ParamRow, parse_edit, staged_values
from hilstation.bench.progress import Cancel
from hilstation.bench.push import PushOutcome, PushRequest, push
from hilstation.errors import HilstationError, UsageError
from hilstation.tui.jobs import DeviceRequest, Job
from hilstation.tui.messages import CallDevice, StartJob
from hilstation.tui.panes.base import Pane
from hilstation.tui.panes.confirm import Confirm

COLUMNS = ("parameter", "value", "unit", "range", "default", "flash")


class ParamsPane(Pane):
    TITLE = "Params"
    PANE_ID = "params"
    HELP = "the board's parameters: read, edit (checked against the schema), commit as one transaction"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding(
            "e",
            "edit",
            "edit",
            tooltip="edit the highlighted parameter's value (checked against the schema as it is staged)",
        ),
        Binding(
            "c",
            "commit",
            "commit",
            tooltip="send every staged edit in one transaction (and save them to flash, unless unticked)",
        ),
        Binding("x", "discard", "discard", tooltip="drop the staged edits: nothing is sent"),
        Binding("r", "reload", "reread", tooltip="read every parameter from the board again"),
    ]

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.params: Parameters | None = None
        self.staged: dict[str, str] = {}
        self.editing: str | None = None

    def compose(self) -> ComposeResult:
        yield DataTable(id="params-table", cursor_type="row", zebra_stripes=True)
        with Horizontal(id="edit-row"):
            yield Label("edit", id="edit-label")
            yield Input("", id="edit-value", placeholder="e on a row edits its value; enter stages it")
            yield Checkbox("save on commit", True, id="params-save")

    def on_mount(self) -> None:
        table = self.query_one("#params-table", DataTable)
        for name in COLUMNS:
            table.add_column(name, key=name)

    def reload(self, *, quiet: bool = False) -> None:
        """Read the board's parameters again (quiet: without a line on the message bar)."""

        def read(link: BoardLink) -> Parameters:
            return link.parameters()

        def done(params: Parameters) -> None:
            self.show(params, quiet=quiet)

        self.post_message(CallDevice(DeviceRequest("reading parameters", read, done)))

    def watch_link(self, link: BoardLink | None) -> None:
        if link is not None:
            self.reload(quiet=True)  # a board connected: its parameters

    def watch_board_writes(self, writes: int) -> None:
        if writes:
            self.reload(quiet=True)  # a push or a rollback changed them

    def action_reload(self) -> None:
        self.reload()

    def show(self, params: Parameters, *, quiet: bool = False) -> None:
        self.params = params
        table = self.query_one("#params-table", DataTable)
        row = table.cursor_row
        table.clear()
        for r in params.rows:
            self._add_row(table, r.name, r.value, r.unit, f"{r.minimum} .. {r.maximum}", r.default, _flash(r))
        if 0 <= row < table.row_count:
            table.move_cursor(row=row)
        unsaved = params.unsaved
        if quiet:
            return
        self.say(
            f"{len(params.rows)} parameters read, generation {params.generation}"
            + (f"; {unsaved} differ from the board's flash" if unsaved else "; all as in flash")
        )

    def _add_row(self, table: DataTable[object], name: str, value: str, *cells: str) -> None:
        """A parameter's row; a staged edit shows under the board's value (two lines, nothing clipped)."""
        staged = self.staged.get(name)
        shown: str | Text = value if staged is None else Text(f"{value}\n-> {staged}")
        table.add_row(name, shown, *cells, key=name, height=1 if staged is None else 2)

    def _highlighted(self) -> str | None:
        table = self.query_one("#params-table", DataTable)
        if self.params is None or not 0 <= table.cursor_row < len(self.params.rows):
            return None
        return self.params.rows[table.cursor_row].name

    def action_edit(self) -> None:
        name = self._highlighted()
        if name is None or self.params is None:
            self.say("no parameter highlighted (r reads them)", error=True)
            return
        row = next(r for r in self.params.rows if r.name == name)
        if row.read_only:
            self.say(f"{name} is read-only on the board", error=True)
            return
        self.editing = name
        self.query_one("#edit-label", Label).update(f"{name} [{row.minimum} .. {row.maximum}] {row.unit}")
        value = self.query_one("#edit-value", Input)
        value.value = self.staged.get(name, row.value)
        value.focus()

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        self.action_edit()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        if event.input.id != "edit-value" or self.editing is None:
            return
        name = self.editing
        try:
            parse_edit(name, event.value)
        except UsageError as exc:
            self.say(str(exc), error=True)  # nothing staged, nothing sent
            return
        self.staged[name] = event.value.strip()
        self.editing = None
        self.query_one("#edit-label", Label).update("edit")
        event.input.value = ""
        if self.params is not None:
            self.show(self.params, quiet=True)
        self.query_one("#params-table", DataTable).focus()
        self.say(f"{len(self.staged)} edit(s) staged: c commits them in one transaction, x discards")

    def action_discard(self) -> None:
        self.staged.clear()
        if self.params is not None:
            self.show(self.params, quiet=True)
        self.say("staged edits discarded")

    def action_commit(self) -> None:
        if not self.staged:
            self.say("nothing staged: e on a row edits it", error=True)
            return
        try:
            values = staged_values(self.staged)
        except UsageError as exc:
            self.say(str(exc), error=True)
            return
        save = self.query_one("#params-save", Checkbox).value
        request = PushRequest(port=self.port or "", values=values, save=save, root=self.root)
        listing = ", ".join(f"{k} = {v}" for k, v in self.staged.items())

        def answered(yes: bool | None) -> None:
            if not yes:
                return
            link = self.link
            tap = None if link is None else link.live

            def work(cancel: Cancel) -> PushOutcome:
                return push(request, lambda _s: None, cancel, tap=tap)

            self.post_message(StartJob(Job("commit", work, self._committed, needs_port=True, failed=self._failed)))

        self.app.push_screen(
            Confirm(f"Commit {listing} as one transaction{' and save to flash' if save else ''}?"), answered
        )

    def _committed(self, outcome: PushOutcome) -> None:
        n = len(outcome.plan.changes)
        self.staged.clear()
        self.say(f"committed {n} change(s): generation {outcome.generation}" + (", saved" if outcome.saved else ""))
        self.reload(quiet=True)  # the table follows; the commit's line stays on the message bar

    def _failed(self, exc: HilstationError) -> None:
        self.say(f"commit failed: {exc}", error=True)


def _flash(row: ParamRow) -> str:
    return "fixed" if row.read_only else ("DIFFERS" if row.unsaved else "same")
