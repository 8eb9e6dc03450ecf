"""What every tab of the TUI shares: its title, its keys, the bench's state it is given, and a tick while it
is shown."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from pathlib import Path
from typing import ClassVar, Literal

from textual.binding import Binding, BindingType
from textual.containers import Vertical
from textual.css.query import NoMatches
from textual.message import Message
from textual.reactive import var
from textual.widget import Widget
from textual.widgets import Input, RichLog

from hilstation.bench.board import BoardLink
from hilstation.bench.ports import PortChoice
from hilstation.tui.messages import Say

Made = Literal["last_capture", "last_record"]  # what the bench made that other tabs take: a capture, a record file


def write_log(log: RichLog, text: str) -> None:
    """A line into a log, wrapped at the log's own width: without a width RichLog wraps at the narrower of its
    width and the console's (the COLUMNS of the environment, or 80 where that is not a terminal), so the same
    screen wrapped its log differently by where it was started."""
    width = log.scrollable_content_region.width
    log.write(text, width=width if width > 0 else None)


class Pane(Vertical):
    """A tab's content. Its BINDINGS are its actions: shown in the footer while focus is inside it, and
    listed in the command palette (which shows the tab first).

    The bench's state comes down as these reactives, bound to the app's (BenchApp.compose): a tab reads them and
    watches them, and tells the bench what it did with messages (hilstation.tui.messages)."""

    TITLE: ClassVar[str] = ""
    PANE_ID: ClassVar[str] = ""
    HELP: ClassVar[str] = ""
    # the fields that follow the bench's newest capture or record: selector of the Input, by what it holds
    FOLLOWS: ClassVar[dict[Made, str]] = {}
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "leave_field", "leave field", show=False),  # out of a text field, back to the tab's keys
    ]
    can_focus = True

    link: var[BoardLink | None] = var(None)  # the connected board (None before a connect and after a close)
    port: var[str | None] = var(None)  # the port connected to last
    tab: var[str] = var("")  # the tab shown
    clock: var[float] = var(0.0)  # the live view's clock (seconds): a tick while the tab is shown
    captures: var[Path] = var(Path("captures"))  # where recordings go
    root: var[Path] = var(Path("calibration"))  # the calibration records and rollback points
    list_ports: var[Callable[[], list[PortChoice]] | None] = var(None)
    last_capture: var[Path | None] = var(None)  # the newest capture recorded here
    last_record: var[Path | None] = var(None)  # the newest calibration record written here
    board_writes: var[int] = var(0)  # how many times a workflow here changed what the board runs

    @classmethod
    def pane_bindings(cls) -> list[Binding]:
        """The tab's own actions (its keys in the footer and the command palette)."""
        return [b for b in cls.BINDINGS if isinstance(b, Binding) and b.show]

    def say(self, text: str, *, error: bool = False) -> None:
        """A line on the message bar. Posted to the app itself, not bubbled up through the tabs: a bubbled line
        arrives a few hops later, after a line a worker posted meanwhile (a job's failure overtaken by its
        "starting" line), and the bar must show them in the order they were said."""
        self.tell(Say(text, error=error))

    def tell(self, message: Message) -> None:
        """A message for the app (a capture saved, a record written): posted to the app itself, in the same queue
        as the lines said, so "saved X; 4 Calibrate, 5 Thermal, 7 Tune use it" is never shown before the fields
        follow X."""
        self.app.post_message(message)

    def focus_target(self) -> Widget:
        """What takes the focus when the tab is shown: the pane itself, its keys live at once (tab moves into its
        fields)."""
        return self

    def action_leave_field(self) -> None:
        self.focus_target().focus()

    def watch_tab(self, tab: str) -> None:
        """This tab was asked for, or shown (a number key, a click on the tab bar): it takes the focus once drawn."""
        if tab == self.PANE_ID:
            self.shown()
            # at once, so a key right after the tab's number finds it (a focus inside a tab also shows that tab,
            # over an older focus elsewhere), and again once drawn
            self._take_focus()
            self.call_after_refresh(self._take_focus)

    def _take_focus(self) -> None:
        """The focus into the tab, if it is still the one shown (another key may have come), unless the user chose a
        field in it since (a click, tab)."""
        focused = self.screen.focused
        mine = focused is not None and focused is not self and self in focused.ancestors_with_self
        if self.tab == self.PANE_ID and not mine:
            self.screen.set_focus(self.focus_target())

    def shown(self) -> None:
        """The tab was just shown: an empty field that takes a capture or a record gets the newest one."""
        for kind, selector in self.FOLLOWS.items():
            if not self.query_one(selector, Input).value:
                self._follow(kind, getattr(self, kind))

    def watch_last_capture(self, path: Path | None) -> None:
        self._follow("last_capture", path)

    def watch_last_record(self, path: Path | None) -> None:
        self._follow("last_record", path)

    def _follow(self, kind: Made, path: Path | None) -> None:
        """A new capture or record was made here: a field that takes one shows it. The field holds the newest
        of what the bench made and what the user typed or picked: typing after a capture keeps what was typed
        until the next capture (the message line says which tab uses a new one)."""
        selector = self.FOLLOWS.get(kind)
        if selector is not None and path is not None:
            for field in self.query(selector).results(Input):  # none before the tab is composed
                field.value = str(path)

    def watch_clock(self) -> None:
        if self.tab == self.PANE_ID and self.is_mounted:
            with contextlib.suppress(NoMatches):  # the app is closing: its widgets are going away
                self.tick()

    def tick(self) -> None:
        """Called at the live view's rate while the tab is shown."""
