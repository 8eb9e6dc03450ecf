"""A small capture of the paper board and the damage tests do to it (tests/log/test_damaged.py)."""

from __future__ import annotations

import struct
from pathlib import Path

from hilstation.log import layout
from hilstation.log.reader import load_capture
from hilstation.log.writer import CaptureWriter
from tests.sample_logs import PAPER_10MIN

CHUNK_SAMPLES = 500  # a chunk every 5 s of samples


def small_capture(path: Path, n: int = 4000, *, data_crc: bool = True) -> Path:
    """The first n samples of sample_logs/paper-10min.mcap (still, +z up: calibrate takes 40 s of it) as a
    capture writes them: its metadata, a STATUS a second, a chunk every CHUNK_SAMPLES samples, the summary;
    without data_crc as files before the data section's CRC (and imports) are."""
    src = load_capture(PAPER_10MIN)
    rows, host_ns = src.samples[:n], src.host_time_ns[:n]
    with CaptureWriter(path, flush_interval_s=None, data_crc=data_crc) as w:
        for name in (layout.META_CAPTURE, layout.META_DEVICE, layout.META_PARAMETERS):
            w.metadata(name, src.meta(name))
        payloads = rows.view("u1").reshape(n, layout.SAMPLE_BYTES)
        for start in range(0, n, 100):
            stop = min(start + 100, n)
            w.samples(
                payloads[start:stop],
                host_time_ns=int(host_ns[stop - 1]),
                device_time_us=rows["device_time_us"][start:stop].astype("i8"),
                seq=rows["sample_seq"][start:stop].astype("i8"),
            )
            w.json(layout.STATUS_TOPIC, {"uptime_ms": int(rows["device_time_us"][stop - 1]) // 1000}, host_time_ns=0)
            if stop % CHUNK_SAMPLES == 0:
                w.flush()
        w.metadata(
            layout.META_SUMMARY,
            {"reason": "complete", "samples": n, "lost": 0, "gaps": 0, "device_s": n * src.sample_period_s},
        )
    return path


def records(data: bytes) -> list[tuple[int, int, int]]:
    """The data section's records: (opcode, offset, body length), up to the data end."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        out.append((op, pos, length))
        if op == 0x0F:
            break
        pos += 9 + length
    return out


def flip_in_chunk(data: bytes, k: int, bit: int = 4) -> bytes:
    """data with one bit flipped in the middle of the k-th chunk's compressed bytes."""
    chunks = [(pos, length) for op, pos, length in records(data) if op == 0x06]
    pos, length = chunks[k]
    raw = bytearray(data)
    raw[pos + 9 + length * 2 // 3] ^= 1 << bit
    return bytes(raw)
