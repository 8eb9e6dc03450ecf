"""The wire between the simulated firmware and the host: UART rate, the host's OS buffer, faults.

Pure logic in simulated time (microseconds since the simulation started): the caller says what time it
is. Device -> host bytes leave the firmware's transmit buffer at the UART rate into the host-side OS
buffer (a tty's 4 KiB at real time); when the host stops reading, that buffer fills, the UART stalls, the
firmware's buffer fills and the firmware drops and counts, never blocks. In max-speed mode the link is instant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hilstation.protocol import FrameDecoder
from hilstation.protocol.frame import Frame
from hilstation.protocol.messages import MsgType
from hilstation.protocol.sample_block import SampleBlock
from hilstation.sim.firmware import Firmware
from hilstation.sim.options import Outage, SimOptions

HOST_BUFFER_BYTES = 4096  # a Linux tty flip buffer's worth


@dataclass(frozen=True, slots=True)
class LinkStats:
    """What the link did, for tests and the simulator's own summary."""

    bytes_to_host: int
    bytes_corrupted: int
    bytes_dropped: int
    bytes_lost_in_outages: int
    bytes_from_host: int
    samples_delivered: int  # intact SAMPLE frames the host has read (counted when faults can destroy any, or asked)
    first_sample_seq: int | None
    last_sample_seq: int | None
    outages_started: int
    delivered_runs: tuple[tuple[int, int], ...]  # inclusive sample_seq ranges delivered intact (with faults)


class Link:
    """UART + USB bridge + host OS buffer, with the configured faults."""

    def __init__(
        self, firmware: Firmware, options: SimOptions, *, now_us: int = 0, count_delivered: bool = False
    ) -> None:
        self.firmware = firmware
        self.options = options
        self.instant = not options.realtime
        self.rate_bytes_per_us = options.baud / 10 / 1e6  # 8N1: 10 bits per byte
        self.host_buffer = bytearray()
        # The host's OS buffer is emptied by the host's scheduler, in wall time, so at speed N it holds N times
        # the bytes: a host that pauses for 150 ms (a busy machine) loses at 10x what a real board's host would
        # lose pausing as long, nothing, instead of the 1.5 s of device time such a pause is at 10x. The board's
        # own buffer is the board's and stays its size.
        self.host_buffer_bytes = HOST_BUFFER_BYTES * (max(1, math.ceil(options.speed)) if options.realtime else 1)
        self._credit = 0.0
        self._read_credit = 0.0
        self.now_us = now_us
        self._rng = np.random.default_rng([options.seed, 0x11AC])
        # The shadow decoder counts intact samples reaching the host: ground truth for loss accounting,
        # needed when something can destroy bytes, and for a served board's own summary (count_delivered).
        # Without it the in-process board saves a decode per frame.
        faults = options.corrupt or options.drop_bytes or options.outages or options.unplug_on is not None
        self._shadow = FrameDecoder() if (faults or count_delivered) else None
        self._outages = list(options.outages)
        self._counts = dict.fromkeys(
            (
                "bytes_to_host",
                "bytes_corrupted",
                "bytes_dropped",
                "bytes_lost_in_outages",
                "bytes_from_host",
                "samples_delivered",
                "outages_started",
            ),
            0,
        )
        self._first_seq: int | None = None
        self._runs: list[list[int]] = []
        self._last_seq: int | None = None
        self._in_outage: Outage | None = None
        self._unplugged = False

    # -- state --------------------------------------------------------------------------------------

    def outage_at(self, t_us: int) -> Outage | None:
        for o in self._outages:
            if o.at_s * 1e6 <= t_us < (o.at_s + o.duration_s) * 1e6:
                return o
        return None

    def is_down(self, t_us: int | None = None) -> bool:
        return self.outage_at(self.now_us if t_us is None else t_us) is not None

    def outage_end_us(self) -> int | None:
        o = self.outage_at(self.now_us)
        return None if o is None else math.ceil((o.at_s + o.duration_s) * 1e6)

    def next_outage_start_us(self, after_us: int) -> int:
        """The first outage start after after_us (a very large number if none)."""
        return min((math.ceil(o.at_s * 1e6) for o in self._outages if o.at_s * 1e6 > after_us), default=2**62)

    @property
    def stats(self) -> LinkStats:
        c = self._counts
        return LinkStats(
            bytes_to_host=c["bytes_to_host"],
            bytes_corrupted=c["bytes_corrupted"],
            bytes_dropped=c["bytes_dropped"],
            bytes_lost_in_outages=c["bytes_lost_in_outages"],
            bytes_from_host=c["bytes_from_host"],
            samples_delivered=c["samples_delivered"],
            first_sample_seq=self._first_seq,
            last_sample_seq=self._last_seq,
            outages_started=c["outages_started"],
            delivered_runs=tuple((a, b) for a, b in self._runs),
        )

    # -- time ---------------------------------------------------------------------------------------

    def next_event_us(self) -> int:
        """When bytes can next reach the host buffer (for a reader deciding how long to sleep)."""
        t = self.firmware.next_event_us()
        if len(self.firmware.tx) and not self.instant:
            t = min(t, self.now_us + max(1, math.ceil(1 / self.rate_bytes_per_us)))
        for o in self._outages:
            for edge in (o.at_s * 1e6, (o.at_s + o.duration_s) * 1e6):
                if edge > self.now_us:
                    t = min(t, math.ceil(edge))
        return max(t, self.now_us + 1)

    def advance(self, now_us: int) -> None:
        """Let simulated time run to now_us: firmware events and UART transfer, interleaved.

        Time goes in steps of a few sample periods, so the firmware's 2 KiB buffer sees the UART drain as it
        would: ten periods (about 500 bytes of samples) in real time, thirty at max speed where the UART
        empties the buffer completely after every step (1.5 KiB, still leaving the reply reserve free).
        """
        edges = sorted({math.ceil(e * 1e6) for o in self._outages for e in (o.at_s, o.at_s + o.duration_s)} | {now_us})
        for edge in (e for e in edges if self.now_us < e <= now_us):
            while True:
                # at speed=max an outage needs no steps: nothing crosses, and every frame the firmware makes
                # is counted lost as it is made (tx.sink) instead of framed, queued and thrown away
                unseen = self.instant and self.outage_at(self.now_us) is not None
                periods = (1 << 40) if unseen else 30 if self.instant else 10
                t_us = min(edge, self.now_us + periods * self.firmware.sensors.sample_period_us)
                if unseen:
                    self._transfer(self.now_us)  # what was queued before the cable went: lost with it
                    self.firmware.tx.sink = self._lost_in_outage
                try:
                    self.firmware.advance(t_us)
                finally:
                    self.firmware.tx.sink = None
                self._transfer(t_us)
                if t_us >= edge:
                    break
        if now_us <= self.now_us:
            self.firmware.advance(self.now_us)
            self._transfer(self.now_us)

    def _transfer(self, t_us: int) -> None:
        """Move bytes for the interval [now_us, t_us); the link's state over it is its state at now_us."""
        outage = self.outage_at(self.now_us)
        if outage is not None and outage is not self._in_outage:
            self._counts["outages_started"] += 1
            self.host_buffer.clear()  # the device node vanished with whatever the host had not read
        self._in_outage = outage
        if self.instant:
            n = len(self.firmware.tx)
        else:
            self._credit = min(self._credit + max(0, t_us - self.now_us) * self.rate_bytes_per_us, 1e9)
            n = min(int(self._credit), len(self.firmware.tx))
            if outage is None:
                n = min(n, self.host_buffer_bytes - len(self.host_buffer))
            self._credit -= n
            if not len(self.firmware.tx):
                self._credit = min(self._credit, 64.0)  # an idle UART does not bank bandwidth
        if self.options.slow_reader_bps and t_us > self.now_us:
            self._read_credit = min(
                self._read_credit + (t_us - self.now_us) * self.options.slow_reader_bps / 1e6, self.host_buffer_bytes
            )
        self.now_us = max(self.now_us, t_us)
        if n <= 0:
            return
        chunk = self.firmware.tx.take(n)
        if outage is not None:
            self._counts["bytes_lost_in_outages"] += len(chunk)
            return
        self.host_buffer += self._damage(chunk)

    def _lost_in_outage(self, n_bytes: int) -> None:
        self._counts["bytes_lost_in_outages"] += n_bytes

    def _damage(self, chunk: bytes) -> bytes:
        opts = self.options
        if not (opts.corrupt or opts.drop_bytes):
            self._counts["bytes_to_host"] += len(chunk)
            return chunk
        data = np.frombuffer(chunk, dtype=np.uint8).copy()
        if opts.corrupt:
            hit = self._rng.random(data.size) < opts.corrupt
            bits = self._rng.integers(0, 8, data.size, dtype=np.uint8)
            data[hit] ^= (np.uint8(1) << bits[hit]).astype(np.uint8)
            self._counts["bytes_corrupted"] += int(hit.sum())
        if opts.drop_bytes:
            keep = self._rng.random(data.size) >= opts.drop_bytes
            self._counts["bytes_dropped"] += int((~keep).sum())
            data = data[keep]
        self._counts["bytes_to_host"] += int(data.size)
        return data.tobytes()

    # -- the host's side ----------------------------------------------------------------------------

    def host_write(self, data: bytes, now_us: int) -> None:
        """Bytes the host wrote; they reach the firmware at once (a request is 20 bytes: < 2 ms at 115200)."""
        self.advance(now_us)
        if self.is_down(now_us):
            return
        self._counts["bytes_from_host"] += len(data)
        if self.options.corrupt_rx:
            raw = np.frombuffer(data, dtype=np.uint8).copy()
            hit = self._rng.random(raw.size) < self.options.corrupt_rx
            bits = self._rng.integers(0, 8, raw.size, dtype=np.uint8)
            raw[hit] ^= (np.uint8(1) << bits[hit]).astype(np.uint8)
            data = raw.tobytes()
        self.firmware.receive(data, now_us)
        self._maybe_unplug(now_us)

    def _maybe_unplug(self, now_us: int) -> None:
        """The unplug_on fault: the link drops right after the Nth request of a type (its reply is lost)."""
        trigger = self.options.unplug_on
        if trigger is None or self._unplugged or self.firmware.requests_seen.get(trigger.msg_type, 0) < trigger.count:
            return
        self._unplugged = True
        self._outages.append(Outage(at_s=(now_us - 1) / 1e6, duration_s=trigger.duration_s))
        self._outages.sort(key=lambda o: o.at_s)

    def host_read(self, max_bytes: int) -> bytes:
        """Up to max_bytes the host reads from its OS buffer now (limited by a slow-reader fault)."""
        n = min(max_bytes, len(self.host_buffer))
        if self.options.slow_reader_bps:
            n = min(n, int(self._read_credit))
            self._read_credit -= n
        out = bytes(self.host_buffer[:n])
        del self.host_buffer[:n]
        if out and self._shadow is not None:
            self._watch(out, self._shadow)
        return out

    def undeliver(self, tail: bytes) -> int:
        """Bytes counted as delivered were lost after all (a pty closed before the host read them).

        `tail` is what was written but not read, extended back to a delimiter; every sample frame in it is
        removed from the delivered count. Returns how many.
        """
        removed = 0
        for item in FrameDecoder().feed(tail):
            if not (isinstance(item, Frame) and item.header.msg_type == MsgType.SAMPLE and len(item.payload) >= 4):
                continue
            if self._remove_delivered(int.from_bytes(item.payload[:4], "little")):
                removed += 1
        self._counts["samples_delivered"] -= removed
        return removed

    def _remove_delivered(self, seq: int) -> bool:
        for i in range(len(self._runs) - 1, -1, -1):
            a, b = self._runs[i]
            if a <= seq <= b:
                pieces = [[a, seq - 1]] if seq > a else []
                pieces += [[seq + 1, b]] if seq < b else []
                self._runs[i : i + 1] = pieces
                return True
        return False

    def _watch(self, data: bytes, shadow: FrameDecoder) -> None:
        """Count the intact samples the host receives: the ground truth for loss accounting tests."""
        for item in shadow.feed_blocks(data):
            if isinstance(item, SampleBlock):
                for seq in item.rows["sample_seq"].tolist():
                    self._delivered(seq)
            elif isinstance(item, Frame) and item.header.msg_type == MsgType.SAMPLE and len(item.payload) >= 4:
                self._delivered(int.from_bytes(item.payload[:4], "little"))

    def _delivered(self, seq: int) -> None:
        self._counts["samples_delivered"] += 1
        if self._first_seq is None:
            self._first_seq = seq
        self._last_seq = seq
        if self._runs and self._runs[-1][1] + 1 == seq:
            self._runs[-1][1] = seq
        else:
            self._runs.append([seq, seq])
