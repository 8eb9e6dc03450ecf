"""How a workflow reports what it is doing, and how it is asked to stop (no I/O, no UI)."""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from hilstation.errors import HilstationError


@dataclass(frozen=True, slots=True)
class Step:
    """One report of a running workflow.

    stage: a short machine-readable name ("connect", "apply", "save", ...). message: a line for people ("" for
    a figures-only update). fraction: of the whole job, 0..1, or None when unknown. figures: running numbers
    under names that carry their units (`device_s`, `rate_hz`, `lost`). lasting: the line belongs in the job's
    log (the CLI prints it, the TUI keeps it); otherwise it is a transient status, replaced by the next.
    """

    stage: str
    message: str = ""
    fraction: float | None = None
    figures: Mapping[str, Any] = field(default_factory=dict)
    lasting: bool = False


ProgressFn = Callable[[Step], None]


def ignore_progress(step: Step) -> None:
    """A progress callback for callers that show nothing."""


class CancelledError(HilstationError):
    """The user stopped the workflow; the message says what was left behind (files, board state)."""

    exit_code = 130


class Cancel:
    """A thread-safe stop request: set by a UI (a key, a signal), checked by the workflow between steps."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def cancel(self) -> None:
        self._event.set()

    def clear(self) -> None:
        self._event.clear()

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    def check(self, what_is_left: str) -> None:
        """Raise CancelledError (with what the workflow leaves behind) if a stop was asked for."""
        if self._event.is_set():
            raise CancelledError(f"cancelled: {what_is_left}")


def say(progress: ProgressFn, stage: str, message: str) -> None:
    """A lasting line (what the CLI prints as the job goes)."""
    progress(Step(stage, message, lasting=True))
