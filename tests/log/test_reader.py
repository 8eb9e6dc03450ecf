"""The capture loader against the mcap library (an independent decoder) and against damaged files."""

from __future__ import annotations

import json
import struct
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import Writer

from hilstation.log import layout
from hilstation.log.capture_events import UnknownEvent
from hilstation.log.reader import CaptureFormatError, load_capture
from hilstation.log.writer import CaptureWriter

N = 5000


def write_capture(path: Path, n: int = N, *, seq0: int = 0, drop: set[int] | None = None) -> None:
    rng = np.random.default_rng(5)
    with CaptureWriter(path) as w:
        w.metadata(layout.META_CAPTURE, {"format_version": "1", "label": "test"})
        w.metadata(
            layout.META_DEVICE,
            {
                "gyro_lsb_per_dps": 14.375,
                "accel_lsb_per_g": 256.0,
                "temp_lsb_per_degc": 280.0,
                "temp_offset_degc": 82.142857,
                "sample_period_us": 10000,
            },
        )
        for i in range(n):
            if drop and i in drop:
                continue
            g = tuple(int(x) for x in rng.integers(-300, 300, 3))
            a = tuple(int(x) for x in rng.integers(-300, 300, 3))
            payload = layout.pack_sample_cdr(
                i * 10_000,
                (seq0 + i) % 2**32,
                3,
                16,
                g,
                a,
                -13000 + i % 7,
                0,
                float(np.float32(i / 1000)),
                float(np.float32(-i / 2000)),
            )
            w.sample(
                payload,
                host_time_ns=1_700_000_000_000_000_000 + i * 10_000_123,
                device_time_us=i * 10_000,
                seq=seq0 + i,
            )
            if i % 97 == 0:
                w.json(layout.STATUS_TOPIC, {"uptime_ms": i * 10}, host_time_ns=1_700_000_000_000_000_000 + i)
            if i % 500 == 499:
                w.flush()


def test_matches_the_mcap_library(tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    write_capture(path)
    c = load_capture(path)
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        schema = next(s for s in summary.schemas.values() if s.name == layout.SAMPLE_SCHEMA_NAME)
        assert schema.encoding == "ros2msg"
        msgs = [
            (m.log_time, m.data)
            for _, ch, m in reader.iter_messages(topics=[layout.SAMPLE_TOPIC])
            if ch.message_encoding == "cdr"
        ]
    assert len(msgs) == c.samples.size == N
    fmt = struct.Struct("<4sQIHH3h3hhHff")
    for i in (0, 1, 777, N - 1):
        log_time, data = msgs[i]
        fields = fmt.unpack(data)
        row = c.samples[i]
        assert fields[0] == b"\x00\x01\x00\x00"
        assert (row["device_time_us"], row["sample_seq"], row["param_generation"], row["sample_flags"]) == fields[1:5]
        assert tuple(row["gyro_raw_lsb"]) == fields[5:8] and tuple(row["accel_raw_lsb"]) == fields[8:11]
        assert (row["temp_raw_lsb"], row["host_flags"]) == fields[11:13]
        assert (float(row["pitch_deg"]), float(row["roll_deg"])) == fields[13:15]
        assert c.host_time_ns[i] == log_time
    assert len(c.statuses) == (N - 1) // 97 + 1
    assert c.truncated is None
    assert c.meta(layout.META_CAPTURE)["label"] == "test"
    assert c.gyro_dps[10, 0] == c.samples["gyro_raw_lsb"][10, 0] / 14.375


def test_every_cut_point_reads_what_is_complete(tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    write_capture(path)
    data = path.read_bytes()
    counts = []
    for cut in np.linspace(100, len(data) - 1, 25).astype(int):
        part = tmp_path / f"cut{cut}.mcap"
        part.write_bytes(data[:cut])
        c = load_capture(part)
        assert c.truncated is not None
        # the generic non-seeking reader agrees on what survived
        with part.open("rb") as f:
            expected = 0
            try:
                for _record in NonSeekingReader(f).iter_messages(topics=[layout.SAMPLE_TOPIC], log_time_order=False):
                    expected += 1
            except Exception:
                pass
        assert c.samples.size == expected
        counts.append(c.samples.size)
    assert counts == sorted(counts) and counts[-1] >= N - 500  # one unflushed chunk at most


def test_a_torn_chunk_is_skipped_not_fatal(tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    write_capture(path)
    data = bytearray(path.read_bytes())
    data[len(data) // 3] ^= 0xFF  # inside some chunk's compressed bytes
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(bytes(data))
    c = load_capture(torn)
    assert c.samples.size == N - 500  # the chunk of 500 samples it was in, no more
    assert c.truncated is not None and c.truncated.startswith("1 damaged chunk(s)")
    # two damaged chunks among the ones decompressed together: each costs itself only
    data[len(data) // 2] ^= 0xFF
    torn.write_bytes(bytes(data))
    c = load_capture(torn)
    assert c.samples.size == N - 1000
    assert c.truncated is not None and c.truncated.startswith("2 damaged chunk(s)")


def test_loss_counting_handles_wrap_and_restart(tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    write_capture(path, 400, seq0=2**32 - 100, drop={50, 150, 151})  # wraps at i = 100
    c = load_capture(path)
    assert c.lost_samples == 3
    assert list(np.flatnonzero(c.lost_before)) == [50 - 0, 150 - 1]


def test_refuses_what_is_not_a_capture(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello")
    with pytest.raises(CaptureFormatError, match="is not an MCAP file"):
        load_capture(junk)
    other = tmp_path / "bag.mcap"
    with other.open("wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        w.finish()
    with pytest.raises(CaptureFormatError, match=r"not a hilstation capture \(profile 'ros2'\)"):
        load_capture(other)
    with pytest.raises(CaptureFormatError, match="cannot read"):
        load_capture(tmp_path / "missing.mcap")


def test_loss_counting_does_not_depend_on_the_block_the_samples_fall_in(tmp_path: Path) -> None:
    # the loss is counted in blocks (a day's whole-length temporaries would be 69 MB each): a wrap, a drop
    # or a restart on a block boundary counts as it does inside one
    path = tmp_path / "c.mcap"
    write_capture(path, 400, seq0=2**32 - 100, drop={50, 150, 151, 199})
    c = load_capture(path)
    whole = c.lost_before
    for size in (1, 2, 7, 49, 50, 51, 99, 100, 1000):
        assert np.array_equal(np.concatenate([[0], *c._lost_blocks(size)]), whole), size
    assert c.lost_samples == 4


def test_loading_holds_the_samples_not_the_file(tmp_path: Path) -> None:
    # records are read a block at a time and each group of chunks copied out once decompressed: the peak is the
    # result's arrays and the groups in flight, whatever the file's length (reading the whole file and keeping
    # every decompressed chunk, then joining them, peaked at three times the result)
    path = tmp_path / "c.mcap"
    write_capture(path, 250_000)
    load_capture(path)  # imports and caches warm
    tracemalloc.start()
    try:
        c = load_capture(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    arrays = c.samples.nbytes + c.host_time_ns.nbytes
    assert c.samples.size == 250_000
    # a few groups of chunks, compressed and decompressed, beside the arrays: a small part of the file
    assert peak - arrays < 0.25 * path.stat().st_size, (peak, arrays, path.stat().st_size)


def _statistics_count_at(data: bytes) -> int:
    """Where a complete file's Statistics record keeps its message count (footer -> summary offsets)."""
    _start, offsets, _crc = struct.unpack_from("<QQI", data, len(data) - 8 - 20)
    pos = offsets
    while data[pos] == 0x0E:
        group, start, _length = struct.unpack_from("<BQQ", data, pos + 9)
        if group == 0x0B:
            return int(start) + 9
        pos += 9 + 17
    raise AssertionError("no statistics group")


@pytest.mark.parametrize("count", [0, 1, N // 2, N + 97, 2**40, 2**64 - 1])
def test_a_wrong_message_count_in_the_summary_changes_nothing_loaded(tmp_path: Path, count: int) -> None:
    """The loader sizes its arrays from the summary's message count when the file has one: a count too small
    (the arrays grow), too large, or larger than the file could hold (refused) gives the same samples."""
    path = tmp_path / "c.mcap"
    write_capture(path)
    good = load_capture(path)
    data = bytearray(path.read_bytes())
    at = _statistics_count_at(bytes(data))
    assert struct.unpack_from("<Q", data, at)[0] == N + len(good.statuses)
    struct.pack_into("<Q", data, at, count)
    wrong = tmp_path / "wrong.mcap"
    wrong.write_bytes(bytes(data))
    c = load_capture(wrong)
    assert c.truncated is None
    np.testing.assert_array_equal(c.samples, good.samples)
    np.testing.assert_array_equal(c.host_time_ns, good.host_time_ns)
    assert c.samples.base is None or c.samples.base.nbytes < 2 * good.samples.nbytes  # not kept oversized


def test_chunks_written_a_second_at_a_time_load_as_the_mcap_library_reads_them(tmp_path: Path) -> None:
    """A capture in real time closes a chunk every second: ~100 samples and a STATUS. The loader finds such
    chunks a group at a time (the run as long as the last one, then the STATUS ending the chunk) and reads any
    other chunk by walking it: runs that change length, an event among the samples, a STATUS that does not end its
    chunk, two in one, must all come out as the mcap library reads them."""
    rng = np.random.default_rng(9)
    path = tmp_path / "seconds.mcap"
    # enough seconds for several groups of chunks decompressed together, the odd ones inside the second
    odd = 100
    sizes = [100] * 104 + [99, 101, 100, 100, 37, 100, 100, 250, 100, 100, 1, 100, 100] + [100] * 150
    i = 0
    with CaptureWriter(path) as w:
        w.metadata(layout.META_CAPTURE, {"format_version": "1", "label": "seconds"})
        for k, size in enumerate(sizes):
            for j in range(size):
                payload = layout.pack_sample_cdr(i * 10_000, i, 0, 0, (j, -j, k), (1, 2, 256), -13000, 0, 0.0, 0.0)
                w.sample(payload, host_time_ns=10**18 + i * 10**7, device_time_us=i * 10_000, seq=i)
                i += 1
                if k == odd + 8 and j == 10:
                    w.json(layout.EVENT_TOPIC, {"kind": "note", "text": "mid-run"}, host_time_ns=10**18 + i)
            if k != odd + 12:  # one chunk without its STATUS, and one before it whose run is not the last one's
                w.json(layout.STATUS_TOPIC, {"uptime_ms": i * 10}, host_time_ns=10**18 + i * 10**7)
            if k == odd + 14:
                w.json(layout.STATUS_TOPIC, {"uptime_ms": i * 10 + 1}, host_time_ns=10**18 + i * 10**7 + 1)
            if rng.random() < 0.9 or not odd < k < odd + 30:
                w.flush()
    c = load_capture(path)
    with path.open("rb") as f:
        reader = make_reader(f)
        samples = [(m.log_time, m.data) for _, _, m in reader.iter_messages(topics=[layout.SAMPLE_TOPIC])]
        f.seek(0)
        status_messages = [m for _, _, m in make_reader(f).iter_messages(topics=[layout.STATUS_TOPIC])]
    statuses = [m.data for m in status_messages]
    # each STATUS's log time as kept for the files whose payloads do not carry their own (JsonRecords)
    assert [t for _, t in c.statuses._raw] == [m.log_time for m in status_messages]
    assert c.samples.size == len(samples) == sum(sizes)
    assert [int(t) for t in c.host_time_ns] == [t for t, _ in samples]
    assert c.samples.tobytes() == b"".join(d for _, d in samples)
    assert len(c.statuses) == len(statuses) == len(sizes)
    assert [s["uptime_ms"] for s in c.statuses] == [json.loads(d)["uptime_ms"] for d in statuses]
    assert [(e.kind, e.fields["text"]) for e in c.events if isinstance(e, UnknownEvent)] == [("note", "mid-run")]
    assert len(c.events) == 1  # a kind this version does not know is kept, not dropped
    assert c.truncated is None
    # a chunk whose bytes decompress but do not match its CRC (the seconds are read a group at a time, each
    # chunk still checked on its own): that chunk's 100 samples and STATUS are lost, no more
    data = bytearray(path.read_bytes())
    chunks, pos = [], 8
    while data[pos] != 0x0F:  # to the data end record
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 0x06:
            chunks.append(pos)
        pos += 9 + length
    data[chunks[80] + 9 + 24] ^= 0x01  # the uncompressed CRC of chunk 80 (a second of the second group)
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(bytes(data))
    t = load_capture(torn)
    assert t.samples.size == sum(sizes) - 100 and len(t.statuses) == len(sizes) - 1
    assert t.truncated is not None and t.truncated.startswith("1 damaged chunk(s)")
    kept = np.ones(sum(sizes), dtype=bool)
    kept[8000:8100] = False
    assert t.samples.tobytes() == c.samples[kept].tobytes()
