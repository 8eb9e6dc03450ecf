"""`hilstation tui`: the whole bench job in the terminal.

Tabs (their number is the key that shows them): 1 Connect, 2 Live, 3 Capture, 4 Calibrate, 5 Thermal,
6 Tumble, 7 Tune, 8 Push, 9 Parameters. Every action is a key shown in the footer and an entry of the command
palette (ctrl+p). The workflows are hilstation.bench's, run in Textual thread workers; the screen never
waits on the port. One BoardLink holds the port for the live view; a workflow that needs the port (capture,
push, verify, parameter commits) gets it handed over and hands it back, and the live view watches its
stream meanwhile.

The data flows as Textual's guide has it: the app holds the bench's state (the board, the newest capture and
record, the tab shown) as reactives each tab binds (attributes down); a tab tells the app what it did or wants
with messages (hilstation.tui.messages: messages up). Styles are in bench.tcss beside this module.
"""

from __future__ import annotations

import contextlib
import gc
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, ClassVar

from textual import work
from textual.app import App, ComposeResult, SystemCommand
from textual.binding import Binding, BindingType
from textual.css.query import NoMatches
from textual.reactive import var
from textual.screen import Screen
from textual.widgets import Footer, Static, TabbedContent, TabPane
from textual.worker import Worker

from hilstation.bench.board import BoardLink, describe
from hilstation.bench.live import LiveStream
from hilstation.bench.ports import PortChoice, port_choices
from hilstation.bench.progress import Cancel
from hilstation.bench.scope import scope_process
from hilstation.errors import HilstationError
from hilstation.protocol.messages import DeviceInfo
from hilstation.tui.jobs import DeviceRequest, Job, not_connected, on_screen
from hilstation.tui.messages import (
    BoardChanged,
    CallDevice,
    CaptureFinished,
    CloseBoard,
    ConnectTo,
    RecordWritten,
    Say,
    StartJob,
    StopJob,
)
from hilstation.tui.panes.base import Pane
from hilstation.tui.panes.calibrate import CalibratePane
from hilstation.tui.panes.capture import CapturePane
from hilstation.tui.panes.connect import ConnectPane
from hilstation.tui.panes.live import LivePane
from hilstation.tui.panes.params import ParamsPane
from hilstation.tui.panes.push import PushPane
from hilstation.tui.panes.thermal import ThermalPane
from hilstation.tui.panes.tumble import TumblePane
from hilstation.tui.panes.tune import TunePane

SCOPE_JOB = "the scope"
PANES: tuple[type[Pane], ...] = (
    ConnectPane,
    LivePane,
    CapturePane,
    CalibratePane,
    ThermalPane,
    TumblePane,
    TunePane,
    PushPane,
    ParamsPane,
)
# the app's reactives every tab binds to its own of the same name (Pane)
# (the tab shown last: a tab shown at start sees the rest bound)
SHARED = (
    "captures",
    "root",
    "list_ports",
    "port",
    "link",
    "last_capture",
    "last_record",
    "board_writes",
    "clock",
    "tab",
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


def _tab_keys() -> list[Binding]:
    """A tab's keys where the focus is not inside it (the tab bar, a tab just shown that has not taken the focus
    yet): each works for its own tab only (check_action). Inside the tab its own bindings come first, and a text
    field keeps its letters (Textual leaves out the keys a focused Input takes)."""
    return [
        Binding(b.key, f"on_tab('{p.PANE_ID}', '{b.action}')", b.description, show=False)
        for p in PANES
        for b in [*p.pane_bindings(), Binding("escape", "leave_field", show=False)]
    ]


class BenchApp(App[int]):
    """The bench: one board, its live stream, and the workflows of the job."""

    TITLE = "hilstation"
    # the tab shown, not the tab bar: its keys (the port list's arrows and enter too) work at once; each app sets
    # its own from its first tab (__init__)
    AUTO_FOCUS = "Pane, #ports"
    CSS_PATH = "bench.tcss"
    # the screen's width class: at 80 columns the nine tabs' labels fit only closer together (bench.tcss)
    HORIZONTAL_BREAKPOINTS = [(0, "-narrow"), (90, "-wide")]  # noqa: RUF012 (Textual declares it a plain attribute)
    BINDINGS: ClassVar[list[BindingType]] = [
        *(Binding(str(i + 1), f"show_tab('{p.PANE_ID}')", p.TITLE, show=False) for i, p in enumerate(PANES)),
        Binding("space", "toggle_stream", "stream"),
        Binding("w", "scope", "scope"),
        Binding("q", "quit", "quit"),
        *_tab_keys(),
    ]

    link: var[BoardLink | None] = var(None)  # the board connected (its live stream), or None
    port: var[str | None] = var(None)  # the port connected to last (the one given at start before that)
    job: var[str | None] = var(None)  # the workflow that holds the port or the CPU now
    tab: var[str] = var("", always_update=True)  # the tab shown (asked for again: it takes the focus again)
    clock: var[float] = var(0.0)  # the live view's tick (time.monotonic()): the tab shown redraws on it
    captures: var[Path] = var(Path("captures"))
    root: var[Path] = var(Path("calibration"))
    list_ports: var[Callable[[], list[PortChoice]] | None] = var(None)
    # what the bench made that other tabs take; a second record to the same path fills the fields again
    last_capture: var[Path | None] = var(None, always_update=True)  # 3 Capture, 5 Thermal, 6 Tumble
    last_record: var[Path | None] = var(None, always_update=True)  # 4 Calibrate, 5 Thermal, 7 Tune; into 8 Push's field
    board_writes: var[int] = var(0)  # pushes and rollbacks done here: 9 Params reads the board again after each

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
        self.tab = PANES[1].PANE_ID if port else PANES[0].PANE_ID
        # Textual focuses the first focusable widget the selector finds: the first tab's own (a pane of a hidden tab
        # would show that tab, as the Live pane did on a terminal when the list was not focusable yet)
        self.AUTO_FOCUS = "#live-pane" if port else "#ports"  # type: ignore[misc]
        self._job_worker: Worker[None] | None = None
        self.job_cancel = Cancel()
        self._device_lock = threading.Lock()  # one device request sequence at a time from the workers

    # -- layout ---------------------------------------------------------------------------------------

    def compose(self) -> ComposeResult:
        shared = [getattr(BenchApp, name) for name in SHARED]
        yield Static("not connected: pick a port (1 Connect)", id="device")
        with TabbedContent(initial=self.tab):
            for i, pane in enumerate(PANES):
                with TabPane(f"{i + 1} {pane.TITLE}", id=pane.PANE_ID):
                    yield pane(id=f"{pane.PANE_ID}-pane").data_bind(*shared)
        yield Static("", id="message")
        yield Footer(compact=True)

    def on_mount(self) -> None:
        self.set_interval(self.live_tick_s, self._tick)
        if self.port:
            self.connect(self.port)

    def _tick(self) -> None:
        self.clock = time.monotonic()

    @property
    def active_pane(self) -> Pane | None:
        """The pane of the tab shown, or None (before the tabs exist, or while the app closes)."""
        try:
            return self.query_one(f"#{self.tab}-pane", Pane)
        except NoMatches:
            return None

    @property
    def live(self) -> LiveStream | None:
        return None if self.link is None else self.link.live

    # -- keys -----------------------------------------------------------------------------------------

    def action_show_tab(self, pane_id: str) -> None:
        self.query_one(TabbedContent).active = pane_id
        self.tab = pane_id  # the pane takes the focus once drawn (its keys work meanwhile: _tab_keys)

    def on_tabbed_content_tab_activated(self, event: TabbedContent.TabActivated) -> None:
        # shown by a click on the tab bar, or its arrows (not the first tab's activation at start, which may come
        # after another tab was asked for)
        if event.pane.id is not None and event.pane.id == event.tabbed_content.active:
            self.tab = event.pane.id

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """A tab's keys forwarded from outside it (_tab_keys) are its own only while it is shown."""
        if action == "on_tab":
            return parameters[0] == self.tab
        return True

    async def action_on_tab(self, pane_id: str, action: str) -> None:
        """One of a tab's actions, for a key pressed where the focus is not inside the tab."""
        await self.run_action(action, self.query_one(f"#{pane_id}-pane", Pane))

    # -- what the tabs say and make -------------------------------------------------------------------

    def say(self, text: str, *, error: bool = False) -> None:
        """The message line (an error in its own colour); safe from any thread. Every line goes through the app's
        message queue, as the tabs' do: lines show in the order they were said (a job's failure from its worker
        never overtakes the "starting" line its tab said just before)."""
        self.post_message(Say(text, error=error))

    def ui(self, fn: Callable[..., object], *args: object) -> None:
        """Run fn(*args) on the event loop, from a worker thread (hilstation.tui.jobs.on_screen)."""
        on_screen(self, fn, *args)

    def on_say(self, message: Say) -> None:
        line = self.query_one("#message", Static)
        line.update(message.text)
        line.set_class(message.error, "error")

    def on_capture_finished(self, message: CaptureFinished) -> None:
        self.last_capture = message.path

    def on_record_written(self, message: RecordWritten) -> None:
        self.last_record = message.path

    def on_board_changed(self, _message: BoardChanged) -> None:
        self.board_writes += 1

    def on_start_job(self, message: StartJob) -> None:
        self.start_job(message.job)

    def on_stop_job(self, _message: StopJob) -> None:
        self.cancel_job()

    def on_call_device(self, message: CallDevice) -> None:
        self.device_call(message.request)

    def on_connect_to(self, message: ConnectTo) -> None:
        self.connect(message.url)

    def on_close_board(self, _message: CloseBoard) -> None:
        if self.job is not None:
            self.say(f"{self.job} is running: stop it first", error=True)
            return
        if self.link is not None:
            self.link.close()
            self.link = None
        self.query_one("#device", Static).update("not connected: pick a port (1 Connect)")
        self.say("disconnected")

    # -- the board ------------------------------------------------------------------------------------

    def connect(self, url: str) -> None:
        if self.job is not None:
            self.say(f"{self.job} is running: stop it before connecting elsewhere", error=True)
            return
        self.say(f"connecting to {url} ...")
        self._connect(url)

    @work(thread=True, group="device", exclusive=True)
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
                    self.ui(self._disconnected, f"not connected ({url})")
                self.say(f"cannot connect: {exc}" + (f" (still connected to {self.port})" if kept else ""), error=True)
                return
            self.ui(self._connected, link, url, info)
            if old is not None:
                old.close()

    def _connected(self, link: BoardLink, url: str, info: DeviceInfo) -> None:
        self.link, self.port = link, url  # 9 Params reads the new board's parameters
        self._set_device(describe(info, url))
        self.say(f"connected: {info.board_name}, streaming (space stops)")
        self.action_show_tab(LivePane.PANE_ID)
        self.call_after_refresh(_settle_heap, False)  # the tabs' tables and plots are filled by now

    def _disconnected(self, device: str) -> None:
        self.link = None
        self._set_device(device)

    def _set_device(self, text: str) -> None:
        self.query_one("#device", Static).update(text)
        self.sub_title = text

    def need_link(self) -> BoardLink | None:
        """The board link, or None with the reason on the message line."""
        if self.link is None or not self.link.alive:
            self.say(not_connected(self.link), error=True)
            return None
        if self.job is not None:
            self.say(f"{self.job} holds the port: wait for it or stop it", error=True)
            return None
        return self.link

    def device_call(self, request: DeviceRequest[Any]) -> None:
        """request.fn(link) in a worker; request.done(result) on the event loop; errors on the message line."""
        link = self.need_link()
        if link is not None:
            self._call_device(request, link)

    @work(thread=True, group="device")
    def _call_device(self, request: DeviceRequest[Any], link: BoardLink) -> None:
        try:
            with self._device_lock:
                result = request.fn(link)
        except HilstationError as exc:
            self.say(f"{request.what} failed: {exc}", error=True)
            return
        if request.done is not None:
            self.ui(request.done, result)

    def action_toggle_stream(self) -> None:
        def toggle(link: BoardLink) -> bool:
            link.set_stream(not link.streaming)
            return link.streaming

        def said(on: bool) -> None:
            self.say("streaming (space stops)" if on else "stream stopped (space starts it)")

        self.device_call(DeviceRequest("the stream", toggle, said))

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
            self.say(not_connected(link), error=True)
            return
        port = link.port
        if self.start_job(Job(SCOPE_JOB, lambda cancel: scope_process(port, cancel), self.say, needs_port=True)):
            self.say(f"the scope window is open on {port}: close it (or w) to come back here")

    # -- jobs -----------------------------------------------------------------------------------------

    def start_job(self, job: Job[Any]) -> bool:
        """Run a workflow in the job worker, if none runs and the board is there for one that needs the port."""
        if self.job is not None:
            self.say(f"{self.job} is running: wait for it or stop it first", error=True)
            return False
        link = self.link
        if job.needs_port and (link is None or not link.alive):
            self.say(not_connected(link), error=True)
            return False
        self.job = job.name
        self.job_cancel = Cancel()
        if job.started is not None:
            job.started()
        self._job_worker = self._run_job(job, link if job.needs_port else None, self.job_cancel)
        return True

    @work(thread=True, group="job")
    def _run_job(self, job: Job[Any], link: BoardLink | None, cancel: Cancel) -> None:
        """The job, with the port handed over by the link (when given) and taken back after."""
        streaming = False
        outcome: tuple[bool, Any] | None = None
        try:
            if link is not None:
                with self._device_lock:
                    streaming = link.release()
            try:
                outcome = (True, job.work(cancel))
            except HilstationError as exc:
                self.say(f"{job.name} failed: {exc}" if str(exc) else f"{job.name} failed", error=True)
                outcome = (False, exc)
        finally:
            if link is not None:
                self._take_back(link, streaming)
            self.ui(self._job_ended, job, outcome)

    def _job_ended(self, job: Job[Any], outcome: tuple[bool, Any] | None) -> None:
        self.job = None  # before done() runs: it may start the next job
        if outcome is None:
            return
        ok, value = outcome
        if ok:
            job.done(value)
        elif job.failed is not None:
            job.failed(value)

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

    # -- the command palette --------------------------------------------------------------------------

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
        self.call_later(self.run_action, action, pane)

    def on_unmount(self) -> None:
        self.job_cancel.cancel()  # a recording finishes its file; its worker ends with the app
        if self.link is not None:
            self.link.close()
