"""1 Connect: the serial ports pyserial lists, the simulated board's presets and recent ports."""

from __future__ import annotations

from typing import ClassVar

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.widget import Widget
from textual.widgets import DataTable, Input, Static

from hilstation.bench.ports import PortChoice
from hilstation.tui.messages import CloseBoard, ConnectTo
from hilstation.tui.panes.base import Pane

PORT_COLUMN_OTHERS = 34  # VID:PID and serial number columns, every column's padding, a scroll bar, the margins


class ConnectPane(Pane):
    TITLE = "Connect"
    PANE_ID = "connect"
    HELP = "pick a serial port, a simulated board or a recent port and connect"
    can_focus = False  # the list takes the focus: its arrows and enter, and the pane's keys, work at once
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("c", "connect", "connect", tooltip="connect to the highlighted port, or to the one typed in the field"),
        Binding("l", "rescan", "rescan", tooltip="list the serial ports, simulated boards and recent ports again"),
        Binding("u", "edit_url", "type", tooltip="type a port: /dev/ttyACM0, socket://HOST:PORT or sim://?OPTIONS"),
        Binding(
            "x", "disconnect", "close", tooltip="close the board's port (a running workflow must be stopped first)"
        ),
    ]

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.choices: list[PortChoice] = []

    def compose(self) -> ComposeResult:
        yield DataTable(id="ports", cursor_type="row", zebra_stripes=True)
        yield Input(placeholder="or type a port: /dev/ttyACM0, socket://HOST:PORT, sim://?OPTIONS", id="url")
        yield Static("enter or c connects the highlighted port; an mbed LPC1768 shows as mbed", id="connect-help")

    def on_mount(self) -> None:
        table = self.query_one("#ports", DataTable)
        table.add_column("port", key="port")
        table.add_column("VID:PID", key="vid")
        table.add_column("serial", key="serial")  # "serial number" did not fit beside a scroll bar at 80

    def watch_list_ports(self) -> None:
        self.rescan()  # the bench's lister, given once the tab is mounted

    def action_rescan(self) -> None:
        self.rescan()

    def rescan(self, *, quiet: bool = False) -> None:
        if self.list_ports is None:
            return
        self.choices = self.list_ports()
        table = self.query_one("#ports", DataTable)
        table.clear()
        # the port column's room: the screen less the other two columns, the cells' padding and a scroll bar
        room = max(20, self.app.size.width - PORT_COLUMN_OTHERS)
        for i, c in enumerate(self.choices):
            # a port's path or URL (folded where it is longer than the column's room), then what it is (an mbed
            # says so): nothing clipped at 80 columns, nothing widens the table past the screen
            lines = [c.url[j : j + room] for j in range(0, len(c.url), room)] or [""]
            label = c.label[:room]
            port = Text("\n".join(lines), style="bold")
            port.append(f"\n{label}", style="dim")
            table.add_row(port, c.vid_pid or "-", c.serial_number or "-", key=str(i), height=len(lines) + 1)
        self._highlight_current()
        if quiet:
            return
        serial = sum(c.kind == "serial" for c in self.choices)
        self.say(f"{serial} serial port{'s' * (serial != 1)} found; {len(self.choices) - serial} other choices")

    def focus_target(self) -> Widget:
        """The list: its arrows and enter work as soon as the tab is shown (the tab's letter keys too)."""
        return self.query_one("#ports", DataTable)

    def shown(self) -> None:
        if self.port is not None and all(c.url != self.port for c in self.choices):
            self.rescan(quiet=True)  # connected since the list was made: the port is a recent one now
        self._highlight_current()

    def _highlight_current(self) -> None:
        """The cursor on the port the bench is connected to, when it is listed: c on a tab just shown does not
        connect to another port than the one in use."""
        port = self.port
        row = next((i for i, c in enumerate(self.choices) if c.url == port), None)
        if row is not None:
            self.query_one("#ports", DataTable).move_cursor(row=row)

    def highlighted(self) -> PortChoice | None:
        table = self.query_one("#ports", DataTable)
        if not self.choices or table.cursor_row < 0 or table.cursor_row >= len(self.choices):
            return None
        return self.choices[table.cursor_row]

    def action_connect(self) -> None:
        url_input = self.query_one("#url", Input)
        if url_input.has_focus and url_input.value.strip():
            self.post_message(ConnectTo(url_input.value.strip()))
            return
        choice = self.highlighted()
        if choice is None:
            self.say("no port highlighted", error=True)
            return
        self.post_message(ConnectTo(choice.url))

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        self.action_connect()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        if event.value.strip():
            self.post_message(ConnectTo(event.value.strip()))

    def action_edit_url(self) -> None:
        self.query_one("#url", Input).focus()

    def action_disconnect(self) -> None:
        self.post_message(CloseBoard())
