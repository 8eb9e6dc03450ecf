"""What a tab asks of the bench and how a worker's result gets back to the screen: a job (a workflow that holds
the port or the CPU), a device request (a short call on the board link), the line for a missing board, and the
one safe way from a worker thread onto the event loop."""

from __future__ import annotations

import asyncio
import contextlib
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from textual.app import App

from hilstation.bench.board import BoardLink
from hilstation.bench.progress import Cancel
from hilstation.errors import HilstationError

T = TypeVar("T")


@dataclass(frozen=True)
class Job(Generic[T]):
    """A workflow run in the bench's one job worker. With needs_port, the board link hands the port over for the
    job and takes it back after (the stream as it was). The callbacks run on the event loop: started once the
    bench took the job (it refuses one while another runs, or a port job without a board), then done(result) or
    failed(error)."""

    name: str
    work: Callable[[Cancel], T]
    done: Callable[[T], None]
    needs_port: bool
    failed: Callable[[HilstationError], None] | None = None
    started: Callable[[], None] | None = None


@dataclass(frozen=True)
class DeviceRequest(Generic[T]):
    """fn(link) in a device worker, one request sequence at a time; done(result) on the event loop; an error is
    said on the message line as "<what> failed: ..."."""

    what: str
    fn: Callable[[BoardLink], T]
    done: Callable[[T], None] | None = None


def not_connected(link: BoardLink | None) -> str:
    """The line for an action that needs the board when there is none, with why the link died if it did (a stream
    fault the session refused: the board's words, not only 'not connected')."""
    reason = None if link is None else link.lost_reason
    lost = f" (the link to {link.port} was lost: {reason})" if link is not None and reason else ""
    return f"not connected{lost}: pick a port on 1 Connect"


def on_screen(app: App[Any], fn: Callable[..., object], *args: object) -> None:
    """Run fn(*args) on the app's event loop from a worker thread (directly when already there), waiting for it:
    what a worker shows comes in the order it was sent. Once the app is closing there is nothing to show it on: a
    worker that finishes while q tears the panes down must not fail on a widget that is gone."""

    def show() -> None:
        if not (app._closing or app._closed):
            fn(*args)

    if threading.get_ident() == app._thread_id:
        show()
    elif app._loop is not None and app._loop.is_running() and not (app._closing or app._closed):
        # the loop ended between the check and the call (its future cancelled, or the loop closed): the
        # workflow must not fail on it, a recording least of all (its file would end early and mislabelled)
        with contextlib.suppress(Exception, asyncio.CancelledError):
            app.call_from_thread(show)
