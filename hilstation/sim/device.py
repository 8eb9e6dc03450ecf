"""A simulated board as a live device: firmware + link + a clock, safe to use from several threads.

This is the one place that reads a clock. In real time (speed N), simulated time is N times the
monotonic wall clock since power-on. At speed=max, simulated time advances only when the host reads
and has nothing left to read: an hour of samples goes as fast as the host takes them. With no stream
running it stands still, unless the board waits on time (booting, a reboot, an open transaction's
timeout): then each such read lets one sample period pass. So what a host receives depends on what it
asks, never on how fast it asks: the same requests give the same samples, however busy the machine.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path

from hilstation.filters.iir import compile_kernel, defer_kernel_load, kernel_due
from hilstation.sim import flash as flashlib
from hilstation.sim.firmware import Counters, Firmware
from hilstation.sim.identity import device_uid
from hilstation.sim.link import Link, LinkStats
from hilstation.sim.options import SimOptions

MAX_BLOCK_US = 1_000_000  # at speed=max, produce at most this much simulated time per empty read


@dataclass(frozen=True, slots=True)
class SimStats:
    """Ground truth from inside the simulator."""

    sim_time_s: float
    boots: int
    samples_produced: int  # since the last boot
    samples_dropped_by_device: int  # counted in STATUS (buffer full, device_drop fault, flash stall)
    link: LinkStats


class SimDevice:
    """One simulated board, powered on at construction."""

    def __init__(self, options: SimOptions, *, count_delivered: bool = False, served: bool = False) -> None:
        """count_delivered: count the samples the host reads even without faults (the served board's summary).
        served: a board on a port until it is stopped (hilstation sim), which runs long at any speed."""
        self.options = options
        self.lock = threading.RLock()
        # The filters' compiled recursion (numba, about 0.6 s of CPU to load) only where it pays (filters/iir.py).
        # A board that follows a clock must not stall on the load: loaded on first use, it stalled the first
        # samples and the board caught up on them in a burst. So its filters run interpreted, and a thread of its
        # own loads the kernel once they have run half the interpreter's budget (sync); a push, a probe or a
        # minute's capture never loads it. A served board at max speed is measured by its sustained rate, which a
        # load mid-run would dent: it loads the kernel now. A board in a command's own process at max speed has no
        # clock to keep: the process loads numba once it has run long enough to gain from it.
        self._load_kernel_when_due = options.realtime
        if options.realtime:
            defer_kernel_load()
        elif served:
            compile_kernel()
        self._t0 = time.monotonic()
        self._sim_us = 0
        self.flash: flashlib.FlashStore
        uid = device_uid(options.name, options.seed)
        if options.flash is None:
            self.flash = flashlib.FileFlash(flashlib.default_flash_path(uid))
        elif options.flash.lower() == "none":
            self.flash = flashlib.MemoryFlash()
        else:
            self.flash = flashlib.FileFlash(Path(options.flash).expanduser())
        # plugged in a while ago: the firmware has finished booting when the first port opens
        self.firmware = Firmware(options, self.flash, now_us=-int(options.boot_ms * 1000))
        self.link = Link(self.firmware, options, now_us=0, count_delivered=count_delivered)

    # -- clock --------------------------------------------------------------------------------------

    def now_us(self) -> int:
        if self.options.realtime:
            return int((time.monotonic() - self._t0) * self.options.speed * 1e6)
        return self._sim_us

    def sync(self) -> int:
        """Bring the simulation up to the present; returns the simulated time in us."""
        with self.lock:
            now = self.now_us()
            self.link.advance(now)
            if self._load_kernel_when_due and kernel_due():
                self._load_kernel_when_due = False
                threading.Thread(target=compile_kernel, name="hilstation-sim-kernel", daemon=True).start()
            return now

    def seconds_until_next_event(self) -> float:
        """Wall-clock seconds until more bytes may arrive (0 at speed=max)."""
        if not self.options.realtime:
            return 0.0
        with self.lock:
            ahead_us = self.link.next_event_us() - self.now_us()
        return max(0.0, ahead_us / 1e6 / self.options.speed)

    def skip_outage(self) -> None:
        """At speed=max nobody waits out an outage in real time: jump to its end."""
        with self.lock:
            end = self.link.outage_end_us()
            if end is not None and not self.options.realtime:
                self._sim_us = max(self._sim_us, end)
                self.link.advance(self._sim_us)

    # -- host side ----------------------------------------------------------------------------------

    def is_down(self) -> bool:
        with self.lock:
            self.sync()
            return self.link.is_down()

    def write(self, data: bytes) -> None:
        with self.lock:
            self.link.host_write(data, self.sync())

    def read_now(self, max_bytes: int) -> bytes:
        """What the host can read right now, at most max_bytes; never blocks.

        At speed=max an empty buffer makes simulated time run until there is something to read.
        """
        with self.lock:
            self.sync()
            idle = not self.firmware.streams
            if not self.options.realtime and idle and not self.link.host_buffer and not self.link.is_down():
                # nothing streams: time stands still (the host's pace must not decide what it later receives),
                # unless the board waits on time; then a read that finds nothing lets one sample period pass
                if self.firmware.waits_on_time():
                    self._sim_us += self.firmware.sensors.sample_period_us
                    self.link.advance(self._sim_us)
            elif not self.options.realtime and not self.link.host_buffer and not self.link.is_down():
                # enough simulated time for about max_bytes of samples, in one block through the filters
                period = self.firmware.sensors.sample_period_us
                want_us = min(MAX_BLOCK_US, max(period, max_bytes // 52 * period))
                start = self._sim_us
                while not self.link.host_buffer and self._sim_us - start < MAX_BLOCK_US:
                    if self.link.is_down():
                        break
                    # stop just short of an outage: what was sent before the unplug reaches the host
                    stop = self.link.next_outage_start_us(self._sim_us)
                    target = self._sim_us + want_us
                    self._sim_us = stop if self._sim_us >= stop - 1 else min(target, stop - 1)
                    self.link.advance(self._sim_us)
            return self.link.host_read(max_bytes)

    def discard_host_buffer(self) -> None:
        """The host port was (re)opened: the OS starts with an empty input buffer."""
        with self.lock:
            self.link.host_buffer.clear()

    @property
    def counters(self) -> Counters:
        return self.firmware.counters

    def stats(self) -> SimStats:
        with self.lock:
            c = self.firmware.counters
            return SimStats(
                sim_time_s=self.now_us() / 1e6,
                boots=self.firmware.boots,
                samples_produced=c.samples_produced,
                samples_dropped_by_device=c.samples_dropped,
                link=self.link.stats,
            )
