"""The bench workflows: capture, calibrate, tune, push, verify, probe and the live board link.

One layer below both user interfaces. Each workflow takes a typed request, reports through a progress
callback (a `Step`: stage, message, fraction, running figures), can be cancelled through a `Cancel`
token, prints nothing and returns a typed result. `hilstation.cli` presents them as text, `hilstation.tui`
runs them in Textual workers; neither opens a device session or writes a record by itself
(tests/test_layering.py holds them to it).
"""

from hilstation.bench.progress import Cancel, CancelledError, ProgressFn, Step, ignore_progress

__all__ = ["Cancel", "CancelledError", "ProgressFn", "Step", "ignore_progress"]
