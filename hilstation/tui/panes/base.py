"""What every tab of the TUI shares: its title, its keys, and a tick while it is shown."""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

from textual.binding import Binding
from textual.containers import Vertical

if TYPE_CHECKING:
    from hilstation.tui.app import BenchApp


class Pane(Vertical):
    """A tab's content. Its BINDINGS are its actions: shown in the footer while focus is inside it, and
    listed in the command palette (which shows the tab first)."""

    TITLE: ClassVar[str] = ""
    PANE_ID: ClassVar[str] = ""
    HELP: ClassVar[str] = ""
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

    def shown(self) -> None:
        """The tab was just shown."""

    def tick(self) -> None:
        """Called ten times a second while the tab is shown."""
