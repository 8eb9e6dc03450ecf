"""What every tab of the TUI shares: its title, its keys, and a tick while it is shown."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, ClassVar, Literal

from textual.binding import Binding
from textual.containers import Vertical
from textual.widgets import Input, RichLog

if TYPE_CHECKING:
    from hilstation.tui.app import BenchApp

Made = Literal["capture", "record"]  # what the bench makes that other tabs take: a capture file, a record file


def write_log(log: RichLog, text: str) -> None:
    """A line into a log, wrapped at the log's own width: without a width RichLog wraps at the narrower of its
    width and the console's (the COLUMNS of the environment, or 80 where that is not a terminal), so the same
    screen wrapped its log differently by where it was started."""
    width = log.scrollable_content_region.width
    log.write(text, width=width if width > 0 else None)


class Pane(Vertical):
    """A tab's content. Its BINDINGS are its actions: shown in the footer while focus is inside it, and
    listed in the command palette (which shows the tab first)."""

    TITLE: ClassVar[str] = ""
    PANE_ID: ClassVar[str] = ""
    HELP: ClassVar[str] = ""
    # the fields that follow the bench's newest capture or record: selector of the Input, by what it holds
    FOLLOWS: ClassVar[dict[Made, str]] = {}
    can_focus = True

    @property
    def bench(self) -> BenchApp:
        return self.app  # type: ignore[return-value]

    def pane_bindings(self) -> list[Binding]:
        return [b for b in self.BINDINGS if isinstance(b, Binding) and b.show]

    def invoke(self, action: str) -> None:
        """Run one of this pane's actions by name (from the command palette)."""
        getattr(self, f"action_{action.split('(', maxsplit=1)[0]}")()

    def focus_first(self) -> None:
        """Focus the pane itself: its keys are live at once (tab moves into its fields)."""
        self.focus()

    def follow(self, kind: Made, path: Path | None) -> None:
        """A new capture or record was made here: a field that takes one shows it. The field holds the newest
        of what the bench made and what the user typed or picked: typing after a capture keeps what was typed
        until the next capture (the message line says which tab uses a new one)."""
        selector = self.FOLLOWS.get(kind)
        if selector is not None and path is not None:
            self.query_one(selector, Input).value = str(path)

    def shown(self) -> None:
        """The tab was just shown: an empty field that takes a capture or a record gets the newest one."""
        for kind, selector in self.FOLLOWS.items():
            if not self.query_one(selector, Input).value:
                self.follow(kind, self.bench.made(kind))

    def tick(self) -> None:
        """Called ten times a second while the tab is shown."""
