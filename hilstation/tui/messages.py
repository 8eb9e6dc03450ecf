"""What a tab tells the bench (Textual's messages up): a line for the message bar, a file it made, a job or a
device request to run, a board to connect to or close. The bench answers with attributes down (the state
each tab binds: hilstation.tui.app.BenchApp's reactives), never by calling into a tab."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from textual.message import Message

from hilstation.tui.jobs import DeviceRequest, Job


class Say(Message):
    """A line for the message bar (an error in its own colour)."""

    def __init__(self, text: str, *, error: bool = False) -> None:
        super().__init__()
        self.text = text
        self.error = error


class CaptureFinished(Message):
    """A capture was recorded here (3 Capture, 5 Thermal, 6 Tumble): the tabs that take one follow it."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path


class RecordWritten(Message):
    """A calibration record was written here (4 Calibrate, 5 Thermal, 7 Tune): the tabs that take one follow it."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path


class BoardChanged(Message):
    """A workflow changed what the board runs (a push, a rollback): what the tabs show of it is read again."""


class StartJob(Message):
    """Run a workflow in the bench's job worker (refused, on the message bar, while another one runs)."""

    def __init__(self, job: Job[Any]) -> None:
        super().__init__()
        self.job = job


class StopJob(Message):
    """Stop the job that runs (a recording ends with a complete file that says interrupted)."""


class CallDevice(Message):
    """A short request on the board link (a parameter read), in a device worker."""

    def __init__(self, request: DeviceRequest[Any]) -> None:
        super().__init__()
        self.request = request


class ConnectTo(Message):
    """Connect to this port (the board shown stays connected if it does not answer)."""

    def __init__(self, url: str) -> None:
        super().__init__()
        self.url = url


class CloseBoard(Message):
    """Close the board's port."""
