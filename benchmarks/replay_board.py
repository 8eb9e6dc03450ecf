#!/usr/bin/env python3
"""A board on a pty that sends a prepared sample stream as fast as the pty takes it (benchmarks only).

The simulated board answers every request (the handshake, parameters, STREAM_START and STOP); while
its SAMPLE stream runs, what the host reads is the next piece of a prepared stream (SAMPLE frames at
100 Hz with a STATUS every 100, benchmarks/bench_decode.wire) instead of the simulation's. Simulating
the sensors and the filter chain costs the board about 30 us a sample, so on this 2-core machine the
simulated board, not the capture, would set the pace; this one measures what the capture takes.

    python benchmarks/replay_board.py --link PATH --samples N
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from pathlib import Path
from types import FrameType

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_decode import wire
from hilstation.protocol.messages import StreamMask
from hilstation.sim.device import SimDevice
from hilstation.sim.options import SimOptions
from hilstation.sim.serve import Endpoint, PtyEndpoint, serve


class ReplayDevice(SimDevice):
    """SimDevice whose samples, while the stream runs, come from `stream` (whole frames)."""

    def __init__(self, stream: bytes) -> None:
        super().__init__(SimOptions(flash="none", speed=math.inf))  # speed=max: time moves only when read
        self._stream = stream
        self._pos = 0

    def read_now(self, max_bytes: int) -> bytes:
        with self.lock:
            if not self.firmware.streams & StreamMask.SAMPLE or self._pos >= len(self._stream):
                return super().read_now(max_bytes)
            replies = self.link.host_read(max_bytes)  # answers to requests made while streaming
            if replies:
                return replies
            end = self._stream.rfind(b"\x00", self._pos, self._pos + max_bytes) + 1
            piece = self._stream[self._pos : end]
            self._pos = end
            return piece


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--link", type=Path, required=True)
    parser.add_argument("--samples", type=int, required=True)
    args = parser.parse_args()
    stream, _ = wire(args.samples)
    device = ReplayDevice(stream)
    stop = {"flag": False}

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop["flag"] = True

    signal.signal(signal.SIGTERM, on_signal)

    def announce(endpoint: Endpoint) -> None:
        print(f"replay board on {endpoint.path} (link {args.link})", flush=True)

    serve(device, lambda: PtyEndpoint(args.link), on_endpoint=announce, should_stop=lambda: stop["flag"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
