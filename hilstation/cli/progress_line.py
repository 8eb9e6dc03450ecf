"""A workflow's progress on stderr: one line redrawn on a terminal, nothing when piped unless asked."""

from __future__ import annotations

import sys
import time

from hilstation.bench.progress import Step


class StepLine:
    """Call it with each Step. On a terminal (or with always) it redraws one line at most 10 times a second;
    elsewhere it says nothing, so a script's stderr holds only what went wrong."""

    def __init__(self, command: str, *, always: bool = False) -> None:
        self.command = command
        self.tty = sys.stderr.isatty()
        self.on = self.tty or always
        self._last = 0.0
        self._shown = False

    def __call__(self, step: Step) -> None:
        if not self.on:
            return
        now = time.monotonic()
        if now - self._last < 0.1 and step.fraction not in (0.0, 1.0):
            return
        self._last = now
        text = f"{self.command}: {100 * (step.fraction or 0.0):3.0f}%  {step.message}"
        if self.tty:
            print(f"\r{text}\x1b[K", end="", file=sys.stderr, flush=True)
            self._shown = True
        else:
            print(text, file=sys.stderr, flush=True)

    def done(self) -> None:
        """End the redrawn line (call before printing the result)."""
        if self._shown:
            print("\r\x1b[K", end="", file=sys.stderr, flush=True)
            self._shown = False
