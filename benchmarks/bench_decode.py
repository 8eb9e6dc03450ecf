#!/usr/bin/env python3
"""The capture's hot path on one core, in process: decoding the wire and writing the MCAP file.

Each figure is ours against the peer measured in the same run (medians of --repeats):
1. decode: 100,000 SAMPLE frames with a STATUS frame every 100, fed in 4 KiB reads (what a pty read
   gives): MessageDecoder.feed_blocks against feed, the frame-by-frame decoder it replaced;
2. write: the same samples into an MCAP file in runs of 50 (a read's worth): McapWriter.add_messages
   against the mcap library's Writer.add_message, one call a sample, as the capture wrote before;
3. both together: samples per second of one core, decoded, packed for the file and written.

    .venv/bin/python benchmarks/bench_decode.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.timing import median
from hilstation.log import layout
from hilstation.log.mcap_writer import McapWriter
from hilstation.protocol.frame import encode_message
from hilstation.protocol.messages import Status
from hilstation.protocol.sample_block import SAMPLE_ROW, SampleBlock, encode_sample_frames
from hilstation.protocol.stream import MessageDecoder

READ_BYTES = 4096
RUN = 50


def wire(n: int) -> tuple[bytes, np.ndarray]:
    """n samples as the board sends them at 100 Hz, a STATUS every 100; and their rows."""
    rng = np.random.default_rng(1)
    rows = np.zeros(n, dtype=SAMPLE_ROW)
    rows["frame_seq"] = (np.arange(n) + np.arange(n) // 100) & 0xFFFF
    rows["sample_seq"] = np.arange(n)
    rows["device_time_us"] = np.arange(n) * 10_000
    rows["gyro_raw_lsb"] = rng.integers(-40, 40, (n, 3))
    rows["accel_raw_lsb"] = np.add(rng.integers(-8, 9, (n, 3)), (0, 0, 256))
    rows["temp_raw_lsb"] = -13200
    rows["pitch_deg"] = rng.normal(0, 0.2, n)
    rows["roll_deg"] = rng.normal(0, 0.2, n)
    out = bytearray()
    for start in range(0, n, 100):
        out += encode_sample_frames(rows[start : start + 100])
        out += encode_message(Status(uptime_ms=start * 10), seq=int(rows["frame_seq"][start]) + 100 & 0xFFFF)
    return bytes(out), rows


def decode(data: bytes, *, blocks: bool) -> int:
    d = MessageDecoder()
    feed = d.feed_blocks if blocks else d.feed
    count = 0
    for k in range(0, len(data), READ_BYTES):
        for item in feed(data[k : k + READ_BYTES]):
            count += len(item) if isinstance(item, SampleBlock) else 1
    return count


def write_ours(rows: np.ndarray) -> int:
    out = io.BytesIO()
    w = McapWriter(out, chunk_size=64 << 20)
    w.start("hilstation", "bench")
    channel = w.register_channel("/imu/sample", "cdr", w.register_schema("s", "ros2msg", b""))
    for start in range(0, len(rows), RUN):
        run = rows[start : start + RUN]
        t_us = run["device_time_us"].astype(np.int64)
        host = np.full(len(run), start, dtype=np.int64)
        w.add_messages(channel, host, t_us * 1000, run["sample_seq"].astype(np.int64), layout.pack_samples_cdr(run))
        if start % 100 == 0:
            w.flush()  # one chunk a second, as a capture in real time writes
    w.finish()
    return len(out.getvalue())


def write_library(rows: np.ndarray) -> int:
    out = io.BytesIO()
    w = Writer(out, chunk_size=64 << 20, compression=CompressionType.ZSTD)
    w.start("hilstation", "bench")
    channel = w.register_channel("/imu/sample", "cdr", w.register_schema("s", "ros2msg", b""))
    for i, r in enumerate(rows.tolist()):
        _, seq, t_us, g, a, temp, flags, gen, pitch, roll = r
        payload = layout.pack_sample_cdr(t_us, seq, gen, flags, tuple(g), tuple(a), temp, 0, pitch, roll)
        w.add_message(channel, i, payload, t_us * 1000, seq)
        if i % 100 == 99:
            w.flush()  # type: ignore[no-untyped-call]
    w.finish()  # type: ignore[no-untyped-call]
    return len(out.getvalue())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="20,000 samples")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    n = 20_000 if args.quick else 100_000
    data, rows = wire(n)
    assert decode(data, blocks=True) == decode(data, blocks=False) == n + n // 100
    frames = n + n // 100
    t_blocks = median(lambda: decode(data, blocks=True), args.repeats)
    t_frames = median(lambda: decode(data, blocks=False), args.repeats)
    t_ours = median(lambda: write_ours(rows), args.repeats)
    t_lib = median(lambda: write_library(rows), args.repeats)
    print(f"{n:,} samples, {len(data):,} wire bytes in {READ_BYTES}-byte reads; medians of {args.repeats}")
    print(
        f"decode: feed_blocks {t_blocks / frames * 1e6:.2f} us a frame; feed (frame by frame) "
        f"{t_frames / frames * 1e6:.2f} us; ratio {t_frames / t_blocks:.1f}x"
    )
    print(
        f"write: McapWriter.add_messages in runs of {RUN} {t_ours / n * 1e6:.2f} us a sample; mcap Writer.add_message "
        f"{t_lib / n * 1e6:.2f} us; ratio {t_lib / t_ours:.1f}x"
    )
    both = t_blocks + t_ours
    print(
        f"decode + write on one core: {n / both:,.0f} samples/s (required: 100,000); before "
        f"{n / (t_frames + t_lib):,.0f} samples/s; ratio {(t_frames + t_lib) / both:.1f}x"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
