"""A workflow's progress on stderr: one line redrawn on a terminal, nothing when piped unless asked."""

from __future__ import annotations

import sys
import time

from hilstation.bench.progress import Step


class StepLine:
    """Call it with each Step. On a terminal it redraws one line at most 10 times a second; elsewhere it says
    nothing, so a script's stderr holds only what went wrong, unless always: then a line a second at most."""

    def __init__(self, command: str, *, always: bool = False) -> None:
        self.command = command
        self.tty = sys.stderr.isatty()
        self.on = self.tty or always
        self._last = 0.0
        self._text = ""
        self._shown = False

    def __call__(self, step: Step) -> None:
        if not self.on:
            return
        now = time.monotonic()
        text = f"{self.command}: {100 * (step.fraction or 0.0):3.0f}%  {step.message}"
        last = step.fraction in (0.0, 1.0)
        if self.tty:
            if now - self._last >= 0.1 or last:
                self._last = now
                print(f"\r{text}\x1b[K", end="", file=sys.stderr, flush=True)
                self._shown = True
        elif text != self._text and (now - self._last >= 1.0 or last):  # a log: a line a second at most
            self._last, self._text = now, text
            print(text, file=sys.stderr, flush=True)

    def done(self) -> None:
        """End the redrawn line (call before printing the result)."""
        if self._shown:
            print("\r\x1b[K", end="", file=sys.stderr, flush=True)
            self._shown = False
