"""The emulator's loop: the core runs between events; asleep in WFI, time skips to the next event, paced to the
wall clock (`speed` x real time; 0: as fast as it goes), while the host's bytes come in from the pty.

Each pass: peripherals to now (their interrupt lines to the NVIC, a reset done), an interrupt taken if one is
deliverable, then either a slice of instructions up to the next event, or, asleep, a wait for the next event
or a byte from the host. A pending interrupt that PRIMASK holds back is looked at again after a few
instructions, so it is taken as soon as the firmware lets it (cpsie i), not at the next event.
"""

from __future__ import annotations

import select
import time
from collections import deque
from dataclasses import dataclass

from hilstation.emu.drive import InterfaceDrive
from hilstation.emu.lpc1768.board import Lpc1768
from hilstation.emu.mmio import EmulatorError
from hilstation.sim.serve import Endpoint

MAX_SLICE_CYCLES = 200_000  # about 2 ms at 96 MHz between looks at the host
MASKED_SLICE_CYCLES = 32
OUT_BUFFER_BYTES = 1 << 20  # what waits for a slow host before the oldest bytes go (the host lost them)
MAX_WAIT_S = 0.02


@dataclass
class RunStats:
    """What the run did: emulated seconds, instructions, wall seconds, boots, bytes each way."""

    emulated_s: float = 0.0
    instructions: int = 0
    wall_s: float = 0.0
    boots: int = 0
    bytes_to_host: int = 0
    bytes_from_host: int = 0
    bytes_dropped: int = 0


class Runner:
    """Runs a board against a host endpoint until stop() or until_s of emulated time."""

    def __init__(self, endpoint: Endpoint, speed: float, drive: InterfaceDrive | None = None) -> None:
        self.endpoint, self.speed, self.drive = endpoint, speed, drive
        self._out: deque[bytes] = deque()
        self._out_bytes = 0
        self.stats = RunStats()
        self._stop = False
        self._t0_wall = 0.0

    def to_host(self, data: bytes) -> None:
        """The UART's transmitted bytes (the board's `out`): to the host once it holds the port."""
        if not self.endpoint.host_present:
            self.stats.bytes_dropped += len(data)  # the mbed's bridge loses them while no host has the port
            return
        self._out.append(data)
        self._out_bytes += len(data)
        while self._out_bytes > OUT_BUFFER_BYTES:
            self._out_bytes -= len(dropped := self._out.popleft())
            self.stats.bytes_dropped += len(dropped)

    def stop(self) -> None:
        self._stop = True

    def run(self, board: Lpc1768, until_s: float | None = None) -> RunStats:
        started = time.monotonic()
        # the wall time at which the board's time was 0: its time now is now (a second run goes on from there)
        self._t0_wall = started - (board.clock.now_ns / 1e9 / self.speed if self.speed > 0 else 0.0)
        while not self._stop and (until_s is None or board.clock.now_ns < until_s * 1e9):
            self._pass(board)
        self._flush()
        self.stats.emulated_s = board.clock.now_ns / 1e9
        self.stats.instructions = board.clock.cycles
        self.stats.wall_s += time.monotonic() - started
        self.stats.boots = board.boots
        return self.stats

    def _pass(self, board: Lpc1768) -> None:
        core = board.core
        if self.drive is not None and (image := self.drive.poll()) is not None:
            self._reprogram(board, self.drive, image)
        board.service()
        if board.hung:
            self._idle(board)  # no instructions: time goes on to the watchdog
            return
        if core.sleeping:
            if not core.wakes():
                self._idle(board)
                return
            core.wake()
        if not core.masked() and (irq := core.deliverable()) is not None:
            core.enter(irq)
        self._receive(board, self._poll_host(0.0))
        budget = MAX_SLICE_CYCLES
        event = board.next_event_ns()
        if event is not None:
            budget = min(budget, board.clock.cycles_until(event))
        if core.masked() and core.wakes():
            budget = min(budget, MASKED_SLICE_CYCLES)
        core.run_slice(budget)

    @staticmethod
    def _reprogram(board: Lpc1768, drive: InterfaceDrive, image: bytes) -> None:
        """A .bin copied onto the drive: the interface chip programs it, or says why not in FAIL.TXT (as the
        mbed's does) and the board runs on what it had."""
        try:
            board.reprogram(image)
        except EmulatorError as exc:
            (drive.folder / "FAIL.TXT").write_text(f"{exc}\n")
            board.notice(f"the image copied onto the drive was not programmed: {exc}")
            return
        board.notice(f"programmed {len(image):,} bytes from the drive, reset")

    def _idle(self, board: Lpc1768) -> None:
        """Asleep: to the next event, in step with the wall clock, taking the host's bytes as they come (they
        start to arrive at the moment they came, not at the moment the wait began)."""
        event = board.next_event_ns()
        target_ns = event if event is not None else board.clock.now_ns + MAX_WAIT_S * 1e9
        if self.speed <= 0:
            self._receive(board, self._poll_host(0.0))
            board.clock.skip_to(target_ns, asleep=True)
            return
        wall_due = self._t0_wall + target_ns / 1e9 / self.speed
        data = self._poll_host(min(MAX_WAIT_S, wall_due - time.monotonic()))
        board.clock.skip_to(min(target_ns, (time.monotonic() - self._t0_wall) * self.speed * 1e9), asleep=True)
        self._receive(board, data)

    def _poll_host(self, wait_s: float) -> bytes:
        """Sends what waits for the host, then the bytes it sent (waiting up to wait_s for some)."""
        self._flush()
        readable, _, _ = select.select([self.endpoint.fileno()], [], [], max(0.0, wait_s))
        data = self.endpoint.recv() if readable else b""
        return data or b""

    def _receive(self, board: Lpc1768, data: bytes) -> None:
        if data:
            self.stats.bytes_from_host += len(data)
            board.dev.uart0.receive(data)

    def _flush(self) -> None:
        while self._out:
            chunk = self._out[0]
            sent = self.endpoint.send(chunk)
            self.stats.bytes_to_host += sent
            self._out_bytes -= sent
            if sent < len(chunk):
                self._out[0] = chunk[sent:]
                return
            self._out.popleft()
