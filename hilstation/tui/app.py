"""`hilstation tui`: the whole bench job in the terminal.

Tabs (their number is the key that shows them): 1 Connect, 2 Live, 3 Capture, 4 Calibrate, 5 Tumble,
6 Tune, 7 Push, 8 Parameters. Every action is a key shown in the footer and an entry of the command
palette (ctrl+p). The workflows are hilstation.bench's, run in Textual thread workers; the screen never
waits on the port. One BoardLink holds the port for the live view; a workflow that needs the port (capture,
push, verify, parameter commits) gets it handed over and hands it back, and the live view watches its
stream meanwhile.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import threading
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import ClassVar, TypeVar

from textual import events
from textual.app import App, ComposeResult, SystemCommand
from textual.binding import Binding, BindingType
from textual.css.query import NoMatches
from textual.screen import Screen
from textual.widget import Widget
from textual.widgets import Footer, Static, TabbedContent, TabPane
from textual.worker import Worker

from hilstation.bench.board import BoardLink, describe
from hilstation.bench.live import LiveStream
from hilstation.bench.ports import PortChoice, port_choices
from hilstation.bench.progress import Cancel
from hilstation.bench.scope import scope_process
from hilstation.errors import HilstationError
from hilstation.protocol.messages import DeviceInfo
from hilstation.tui.panes.base import Made, Pane
from hilstation.tui.panes.calibrate import CalibratePane
from hilstation.tui.panes.capture import CapturePane
from hilstation.tui.panes.connect import ConnectPane
from hilstation.tui.panes.live import LivePane
from hilstation.tui.panes.params import ParamsPane
from hilstation.tui.panes.push import PushPane
from hilstation.tui.panes.tumble import TumblePane
from hilstation.tui.panes.tune import TunePane

T = TypeVar("T")
SCOPE_JOB = "the scope"
P = TypeVar("P", bound=Widget)
PANES: tuple[type[Pane], ...] = (
    ConnectPane,
    LivePane,
    CapturePane,
    CalibratePane,
    TumblePane,
    TunePane,
    PushPane,
    ParamsPane,
)
TICK_S = 1 / 15  # the live view redraws 15 times a second (at least 10 on a busy machine)


FULL_GC_EVERY = 100  # middle-generation passes between two full ones (Python's default: 10)


def _settle_heap(collect: bool) -> None:
    """Leave the objects the screen is made of out of the garbage collector's full passes. A full pass walks
    every object the process holds (some 200,000 once the tabs are up) and stops every thread for 100-150 ms:
    the session's reader too, and a board streaming at 10x real time drops what it cannot send meanwhile (a
    capture in the CLI, without the screen's objects, never sees such a pause). Frozen, they are never walked
    again; a pass takes what was made since. `collect` first (only before a board streams: it is one such pass)
    so no garbage is frozen."""
    if collect:
        gc.collect()
    gc.freeze()
    # with the screen frozen, the objects left for a full pass are few, and a full pass would come when those
    # grew by a quarter: every few seconds. Once every 100 middle passes instead (tens of seconds at the live
    # view's rate), each one short.
    young, middle, _old = gc.get_threshold()
    gc.set_threshold(young, middle, FULL_GC_EVERY)


class BenchApp(App[int]):
    """The bench: one board, its live stream, and the workflows of the job."""

    TITLE = "hilstation"
    # the tab shown, not the tab bar: its keys (the port list's arrows and enter too) work at once; each app sets
    # its own from its first tab (__init__)
    AUTO_FOCUS = "Pane, #ports"
    CSS = """
    Screen { layout: vertical; }
    #device { height: auto; max-height: 3; padding: 0 1; background: $boost; }
    #message { height: auto; max-height: 3; padding: 0 1; color: $warning; }
    #message.error { color: $error; text-style: bold; }
    TabbedContent { height: 1fr; }
    TabPane { padding: 0; }
    """
    BINDINGS: ClassVar[list[BindingType]] = [
        *(Binding(str(i + 1), f"show_tab('{p.PANE_ID}')", p.TITLE, show=False) for i, p in enumerate(PANES)),
        Binding("space", "toggle_stream", "stream"),
        Binding("w", "scope", "scope"),
        Binding("escape", "leave_field", "leave field", show=False),
        Binding("q", "quit", "quit"),
    ]

    def __init__(
        self,
        port: str | None = None,
        *,
        captures: Path = Path("captures"),
        root: Path = Path("calibration"),
        ports: Callable[[], list[PortChoice]] = port_choices,
        live_tick_s: float = TICK_S,
    ) -> None:
        super().__init__()
        self.port = port
        self.captures = captures
        self.root = root
        self.list_ports = ports
        self.live_tick_s = live_tick_s
        # Textual focuses the first focusable widget the selector finds: the first tab's own (a pane of a hidden tab
        # would show that tab, as the Live pane did on a terminal when the list was not focusable yet)
        self.AUTO_FOCUS = "#live-pane" if port else "#ports"  # type: ignore[misc]
        self.link: BoardLink | None = None
        self.job: str | None = None  # the workflow that holds the port or the CPU now
        self._job_worker: Worker[None] | None = None
        self.job_cancel = Cancel()
        self._last: dict[Made, Path | None] = {"capture": None, "record": None}
        self._device_lock = threading.Lock()  # one device request sequence at a time from the workers

    # -- layout ---------------------------------------------------------------------------------------

    def compose(self) -> ComposeResult:
        yield Static("not connected: pick a port (1 Connect)", id="device")
        with TabbedContent(initial=PANES[1].PANE_ID if self.port else PANES[0].PANE_ID):
            for i, pane in enumerate(PANES):
                with TabPane(f"{i + 1} {pane.TITLE}", id=pane.PANE_ID):
                    yield pane(id=f"{pane.PANE_ID}-pane")
        yield Static("", id="message")
        yield Footer(compact=True)

    def on_mount(self) -> None:
        self.set_interval(self.live_tick_s, self._tick)
        if self.port:
            self.connect(self.port)

    @property
    def last_capture(self) -> Path | None:
        """The newest capture recorded here (3 Capture, 5 Tumble); setting it fills the fields that take one."""
        return self._last["capture"]

    @last_capture.setter
    def last_capture(self, path: Path | None) -> None:
        self._made("capture", path)

    @property
    def last_record(self) -> Path | None:
        """The newest calibration record written here (4 Calibrate, 6 Tune); setting it fills 7 Push's field."""
        return self._last["record"]

    @last_record.setter
    def last_record(self, path: Path | None) -> None:
        self._made("record", path)

    def made(self, kind: Made) -> Path | None:
        return self._last[kind]

    def _made(self, kind: Made, path: Path | None) -> None:
        self._last[kind] = path
        if self.is_running:  # before the panes exist, each fills its empty field when first shown
            for pane in self.query(Pane):
                pane.follow(kind, path)

    def pane(self, kind: type[P]) -> P:
        return self.query_one(kind)

    @property
    def active_pane(self) -> Pane | None:
        """The pane of the tab shown, or None (before the tabs exist, or while the app closes)."""
        try:
            active = self.query_one(TabbedContent).active
        except NoMatches:
            return None
        return next((p for p in self.query(Pane) if active == p.PANE_ID), None)

    def _tick(self) -> None:
        pane = self.active_pane
        if pane is not None and pane.is_mounted:
            with contextlib.suppress(NoMatches):  # the app is closing: its widgets are going away
                pane.tick()

    def action_show_tab(self, pane_id: str) -> None:
        self.query_one(TabbedContent).active = pane_id
        pane = self.active_pane
        if pane is not None:
            pane.focus_first()
            # a pane that was hidden takes focus once it is shown: the one shown then (another key may have come)
            self.call_after_refresh(self._focus_active)

    def on_key(self, event: events.Key) -> None:
        """A tab's key works whatever has the focus on that tab's screen (the tab bar, a pane that was just
        shown and has not taken the focus yet): a key no focused widget used is the active pane's, if it has it.
        A text field keeps its letters: it uses them first."""
        pane = self.active_pane
        if pane is None or self.screen is not self.screen_stack[0]:
            return  # a modal (a confirmation, the file list) answers its own keys
        focused = self.focused
        if focused is not None and pane in focused.ancestors_with_self:
            return  # the pane's own bindings see this key
        for binding in pane.pane_bindings():
            if event.key in binding.key.split(","):
                event.stop()
                pane.invoke(binding.action)
                return

    def action_leave_field(self) -> None:
        """Out of a text field, back to the tab's keys."""
        pane = self.active_pane
        if pane is not None:
            pane.focus_first()

    def _focus_active(self) -> None:
        pane = self.active_pane
        focused = self.focused
        # the user's own choice of a field in the pane since (a click, tab) stays
        if pane is not None and (focused is None or focused is pane or pane not in focused.ancestors_with_self):
            pane.focus_first()

    def on_tabbed_content_tab_activated(self, event: TabbedContent.TabActivated) -> None:
        self.refresh_bindings()
        pane = self.active_pane
        if pane is not None:
            pane.shown()
            self.call_after_refresh(self._focus_active)  # shown now (a number key, a click on the tab)

    # -- messages -------------------------------------------------------------------------------------

    def say(self, text: str, *, error: bool = False) -> None:
        """The message line (an error in its own colour); safe from any thread."""
        if threading.get_ident() != self._thread_id:
            self.call_from_thread(self.say, text, error=error)
            return
        message = self.query_one("#message", Static)
        message.update(text)
        message.set_class(error, "error")

    def ui(self, fn: Callable[..., object], *args: object) -> None:
        """Run fn(*args) on the event loop, from a worker thread (or directly when already there). Once the
        app is closing there is nothing to show a result on: a worker that finishes while q tears the panes
        down must not fail on a widget that is gone."""

        def show() -> None:
            if not (self._closing or self._closed):
                fn(*args)

        if threading.get_ident() == self._thread_id:
            show()
        elif self._loop is not None and self._loop.is_running() and not (self._closing or self._closed):
            # the loop ended between the check and the call (its future cancelled, or the loop closed): the
            # workflow must not fail on it, a recording least of all (its file would end early and mislabelled)
            with contextlib.suppress(Exception, asyncio.CancelledError):
                self.call_from_thread(show)

    # -- the board ------------------------------------------------------------------------------------

    def connect(self, url: str) -> None:
        if self.job is not None:
            self.say(f"{self.job} is running: stop it before connecting elsewhere", error=True)
            return
        self.say(f"connecting to {url} ...")
        self.run_worker(lambda: self._connect(url), thread=True, group="device", exclusive=True)

    def _connect(self, url: str) -> None:
        """The new board first, then the old one goes: a port that does not answer leaves the board shown
        connected (the same port again, once it is gone, is closed before it is opened anew)."""
        with self._device_lock:
            old = self.link
            if old is not None and url == self.port:
                if old.alive:
                    self.say(f"already connected to {url}")
                    return
                old.close()
            link = BoardLink(url)
            try:
                info = link.open()
                _settle_heap(True)  # the one full pass, before the board streams
                link.set_stream(True)
            except HilstationError as exc:
                link.close()
                kept = old is not None and old.alive
                if not kept:
                    self.link = None
                    self.ui(self._set_device, f"not connected ({url})")
                self.say(f"cannot connect: {exc}" + (f" (still connected to {self.port})" if kept else ""), error=True)
                return
            self.ui(self._connected, link, url, info)
            if old is not None:
                old.close()

    def _connected(self, link: BoardLink, url: str, info: DeviceInfo) -> None:
        self.link, self.port = link, url
        self._set_device(describe(info, url))
        self.say(f"connected: {info.board_name}, streaming (space stops)")
        self.action_show_tab(LivePane.PANE_ID)
        self.pane_params_reload()
        self.call_after_refresh(_settle_heap, False)  # the tabs' tables and plots are filled by now

    def pane_params_reload(self) -> None:
        self.pane(ParamsPane).reload(quiet=True)

    def _set_device(self, text: str) -> None:
        self.query_one("#device", Static).update(text)
        self.sub_title = text

    def not_connected(self) -> str:
        """The line for an action that needs the board when there is none, with why the link died if it did
        (a stream fault the session refused: the board's words, not only 'not connected')."""
        reason = None if self.link is None else self.link.lost_reason
        lost = f" (the link to {self.link.port} was lost: {reason})" if self.link is not None and reason else ""
        return f"not connected{lost}: pick a port on 1 Connect"

    def need_link(self) -> BoardLink | None:
        """The board link, or None with the reason on the message line."""
        if self.link is None or not self.link.alive:
            self.say(self.not_connected(), error=True)
            return None
        if self.job is not None:
            self.say(f"{self.job} holds the port: wait for it or stop it", error=True)
            return None
        return self.link

    def device_call(self, what: str, fn: Callable[[BoardLink], T], done: Callable[[T], None] | None = None) -> None:
        """fn(link) in a worker; done(result) on the event loop; errors on the message line."""
        link = self.need_link()
        if link is None:
            return

        def work() -> None:
            try:
                with self._device_lock:
                    result = fn(link)
            except HilstationError as exc:
                self.say(f"{what} failed: {exc}", error=True)
                return
            if done is not None:
                self.ui(done, result)

        self.run_worker(work, thread=True, group="device")

    def action_toggle_stream(self) -> None:
        def toggle(link: BoardLink) -> bool:
            link.set_stream(not link.streaming)
            return link.streaming

        self.device_call(
            "the stream",
            toggle,
            lambda on: self.say("streaming (space stops)" if on else "stream stopped (space starts it)"),
        )

    def action_scope(self) -> None:
        """The live scope in its own window (hilstation scope), on the board's port; w again closes it."""
        if self.job == SCOPE_JOB:
            self.cancel_job()
            return
        from hilstation.plots.display import display_problem  # noqa: PLC0415 (sets Qt's platform: only when asked)

        problem = display_problem()
        if problem is not None:
            self.say(problem, error=True)
            return
        link = self.link
        if link is None or not link.alive:
            self.say(self.not_connected(), error=True)
            return
        port = link.port
        if self.start_job(SCOPE_JOB, lambda cancel: scope_process(port, cancel), self.say, needs_port=True):
            self.say(f"the scope window is open on {port}: close it (or w) to come back here")

    @property
    def live(self) -> LiveStream | None:
        return None if self.link is None else self.link.live

    # -- jobs -----------------------------------------------------------------------------------------

    def start_job(
        self,
        name: str,
        work: Callable[[Cancel], T],
        done: Callable[[T], None],
        *,
        needs_port: bool,
        failed: Callable[[HilstationError], None] | None = None,
    ) -> bool:
        """Run a workflow in a worker: with needs_port, the board link hands the port over and takes it back
        after (the stream as it was). done(result) or failed(error) run on the event loop."""
        if self.job is not None:
            self.say(f"{self.job} is running: wait for it or stop it first", error=True)
            return False
        link = self.link
        if needs_port and (link is None or not link.alive):
            self.say(self.not_connected(), error=True)
            return False
        self.job = name
        self.job_cancel = Cancel()
        cancel = self.job_cancel
        self.refresh_bindings()

        def run() -> None:
            streaming = False
            outcome: tuple[bool, object] | None = None
            try:
                if needs_port and link is not None:
                    with self._device_lock:
                        streaming = link.release()
                try:
                    outcome = (True, work(cancel))
                except HilstationError as exc:
                    self.say(f"{name} failed: {exc}" if str(exc) else f"{name} failed", error=True)
                    outcome = (False, exc)
            finally:
                if needs_port and link is not None:
                    self._take_back(link, streaming)
                self.job = None  # before done() runs: it may start the next job
                self.ui(self.refresh_bindings)
            if outcome is None:
                return
            ok, value = outcome
            if ok:
                self.ui(done, value)
            elif failed is not None:
                self.ui(failed, value)

        self._job_worker = self.run_worker(run, thread=True, group="job")
        return True

    def _take_back(self, link: BoardLink, streaming: bool) -> None:
        try:
            with self._device_lock:
                link.reopen(stream=streaming)
        except HilstationError as exc:
            self.say(f"the board did not answer after the job: {exc} (1 Connect to try again)", error=True)

    async def action_quit(self) -> None:
        """Quit; a workflow running is stopped first and its end waited for, as Ctrl-C stops the CLI's: a
        recording's file ends "interrupted", complete up to then."""
        worker = self._job_worker
        if self.job is not None and worker is not None:
            self.cancel_job()
            with contextlib.suppress(Exception):  # its failure is on the message line already
                await worker.wait()
        self.exit()

    def cancel_job(self) -> None:
        if self.job is not None:
            self.job_cancel.cancel()
            self.say(f"stopping {self.job} ...")

    # -- bindings and the command palette -------------------------------------------------------------

    def get_system_commands(self, screen: Screen[object]) -> Iterable[SystemCommand]:
        yield from super().get_system_commands(screen)
        for i, pane in enumerate(PANES):
            yield SystemCommand(
                f"Show {pane.TITLE} ({i + 1})", pane.HELP, lambda p=pane.PANE_ID: self.action_show_tab(p)
            )
        yield SystemCommand("Stream on/off (space)", "start or stop the board's live stream", self.action_toggle_stream)
        for pane_widget in self.query(Pane):
            for binding in pane_widget.pane_bindings():
                yield SystemCommand(
                    f"{pane_widget.TITLE}: {binding.description} ({binding.key})",
                    binding.tooltip,  # each action's own help (the tab's is on "Show ...")
                    lambda p=pane_widget, a=binding.action: self._palette_run(p, a),
                )

    def _palette_run(self, pane: Pane, action: str) -> None:
        self.action_show_tab(pane.PANE_ID)
        self.call_later(pane.invoke, action)

    def on_unmount(self) -> None:
        self.job_cancel.cancel()  # a recording finishes its file; its worker ends with the app
        if self.link is not None:
            self.link.close()
