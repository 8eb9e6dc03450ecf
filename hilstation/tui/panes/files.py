"""A modal list of capture files to pick from (the captures folder, sample_logs/, the working folder)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import ClassVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.screen import ModalScreen
from textual.widgets import DataTable, Static


def capture_files(folders: list[Path]) -> list[Path]:
    """The .mcap files in these folders (not recursive), newest first, each once."""
    seen: dict[Path, float] = {}
    for folder in folders:
        if folder.is_dir():
            for p in folder.glob("*.mcap"):
                try:
                    seen[p] = p.stat().st_mtime
                except OSError:
                    continue
    return sorted(seen, key=lambda p: -seen[p])


class FilePicker(ModalScreen[Path | None]):
    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "dismiss_none", "cancel")]

    def __init__(self, files: list[Path]) -> None:
        super().__init__()
        self.files = files

    def compose(self) -> ComposeResult:
        yield DataTable(id="files", cursor_type="row")
        yield Static("enter picks, escape cancels")

    def on_mount(self) -> None:
        table = self.query_one(DataTable)
        table.border_title = "captures"
        table.add_columns("file", "size MB", "modified")
        for i, p in enumerate(self.files):
            st = p.stat()
            table.add_row(
                str(p),
                f"{st.st_size / 1e6:.1f}",
                time.strftime("%Y-%m-%d %H:%M", time.localtime(st.st_mtime)),
                key=str(i),
            )
        table.focus()

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        self.dismiss(self.files[event.cursor_row])

    def action_dismiss_none(self) -> None:
        self.dismiss(None)
