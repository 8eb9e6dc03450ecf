"""Reading a capture a chunk at a time: what load_capture reads, in the memory of one chunk.

The stream (CaptureStream), the scan (scan_capture) and the counts the tuner reads (CaptureCounts) are
checked against load_capture on intact, cut, torn, wrapping and fuzz-damaged files: the same samples, the
same verdict, the same refusals.
"""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.writer import Writer

from hilstation.log import layout
from hilstation.log.counts import CaptureCounts, scan_capture
from hilstation.log.reader import Capture, CaptureFormatError, CaptureStream, load_capture
from hilstation.tune.counts_source import CountsInMemory
from tests.log.test_bad_captures import SCALES, _damaged, odd_capture
from tests.log.test_reader import N, write_capture


def streamed(path: Path) -> tuple[np.ndarray, np.ndarray, CaptureStream]:  # type: ignore[type-arg]
    stream = CaptureStream(path)
    parts = list(stream.chunks())
    samples = np.concatenate([p for p, _ in parts]) if parts else np.zeros(0, dtype=layout.SAMPLE_DTYPE)
    host = np.concatenate([h for _, h in parts]) if parts else np.zeros(0, dtype=np.int64)
    return samples, host, stream


def assert_same(path: Path, c: Capture) -> None:
    samples, host, stream = streamed(path)
    np.testing.assert_array_equal(samples, c.samples)
    np.testing.assert_array_equal(host, c.host_time_ns)
    assert stream.samples == c.samples.size
    assert stream.truncated == c.truncated
    assert stream.metadata == c.metadata
    scan = scan_capture(path)
    assert scan.samples == c.samples.size and scan.lost_samples == c.lost_samples
    assert scan.truncated == c.truncated
    np.testing.assert_array_equal(scan.gyro_sum_lsb, c.samples["gyro_raw_lsb"].sum(axis=0, dtype=np.int64))
    np.testing.assert_array_equal(scan.accel_sum_lsb, c.samples["accel_raw_lsb"].sum(axis=0, dtype=np.int64))
    assert scan.sample_period_s == c.sample_period_s and scan.device == c.device


def test_an_intact_capture_streams_as_it_loads(tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    write_capture(path)
    c = load_capture(path)
    assert c.samples.size == N and c.truncated is None
    assert_same(path, c)
    assert len(list(CaptureStream(path).chunks())) > 1  # more than one chunk, or this tests little


def test_every_cut_point_and_a_torn_chunk_stream_as_they_load(tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    write_capture(path)
    data = bytearray(path.read_bytes())
    for cut in np.linspace(100, len(data) - 1, 25).astype(int):
        part = tmp_path / f"cut{cut}.mcap"
        part.write_bytes(bytes(data[:cut]))
        assert_same(part, load_capture(part))
    data[len(data) // 3] ^= 0xFF
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(bytes(data))
    c = load_capture(torn)
    assert 0 < c.samples.size < N
    assert_same(torn, c)


@pytest.mark.parametrize("drop", [set(), {50, 150, 151, 199}, set(range(0, 400, 3))])
def test_loss_is_counted_across_chunks_as_in_one_array(drop: set[int], tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    write_capture(path, 4000, seq0=2**32 - 1000, drop=drop)  # wraps the counter
    c = load_capture(path)
    assert c.lost_samples == len(drop - {0})  # a first sample that is missing is not seen as lost
    assert_same(path, c)


def test_refusals_are_load_captures(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello")
    other = tmp_path / "bag.mcap"
    with other.open("wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        w.finish()
    odd = odd_capture(tmp_path / "odd.mcap", 20, SCALES, n=20_000)
    for path in (junk, other, odd, tmp_path / "missing.mcap"):
        with pytest.raises(CaptureFormatError) as loaded:
            load_capture(path)
        with pytest.raises(CaptureFormatError) as stream:
            list(CaptureStream(path).chunks())
        with pytest.raises(CaptureFormatError) as scanned:
            scan_capture(path)
        assert str(stream.value) == str(loaded.value) == str(scanned.value)


@pytest.fixture(scope="module")
def small_capture(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("small") / "c.mcap"
    write_capture(path, 1200)
    return path.read_bytes()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_damaged_captures_stream_as_they_load(
    data: st.DataObject, small_capture: bytes, tmp_path_factory: pytest.TempPathFactory
) -> None:
    path = tmp_path_factory.mktemp("fuzz") / "c.mcap"
    path.write_bytes(_damaged(data, small_capture))
    refused = None
    try:
        c = load_capture(path)
    except CaptureFormatError as exc:
        refused = str(exc)
    if refused is not None:
        with pytest.raises(CaptureFormatError) as raised:
            list(CaptureStream(path).chunks())
        assert str(raised.value) == refused
        return
    samples, host, stream = streamed(path)
    np.testing.assert_array_equal(samples, c.samples)
    np.testing.assert_array_equal(host, c.host_time_ns)
    assert stream.truncated == c.truncated


@pytest.mark.parametrize("size", [1, 7, 1000, 4096, N + 5])
def test_capture_counts_are_the_loaded_columns(size: int, tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    write_capture(path)
    c = load_capture(path)
    memory = CountsInMemory(c.samples["gyro_raw_lsb"], c.samples["accel_raw_lsb"])
    counts = CaptureCounts(scan_capture(path))
    assert counts.samples == memory.samples == N
    for (g1, a1), (g2, a2) in zip(counts.blocks(size), memory.blocks(size), strict=True):
        assert g1.dtype == a1.dtype == np.int64
        np.testing.assert_array_equal(g1, g2)
        np.testing.assert_array_equal(a1, a2)
    for n in (0, 5, size, N, N + 10):
        for got, want in zip(counts.head(n), memory.head(n), strict=True):
            np.testing.assert_array_equal(got, want)
    for got, want in zip(counts.mean_counts, memory.mean_counts, strict=True):
        np.testing.assert_array_equal(got, want)


def test_a_capture_that_changes_between_its_reads_is_refused_or_read_to_its_scanned_length(tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    write_capture(path)
    counts = CaptureCounts(scan_capture(path))
    before = [g.copy() for g, _ in counts.blocks(1000)]
    data = path.read_bytes()
    path.write_bytes(data + data[8:])  # more records after the end: still the same N samples are read
    assert sum(g.shape[0] for g, _ in counts.blocks(1000)) == N
    path.write_bytes(data[: len(data) // 2])  # cut short since the scan
    with pytest.raises(CaptureFormatError, match=f"changed while it was being read: it holds .* of the {N} samples"):
        for _ in counts.blocks(1000):
            pass
    assert sum(b.shape[0] for b in before) == N


def test_a_stream_holds_a_chunk_not_the_capture(tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    write_capture(path, 40_000)
    c = load_capture(path)
    whole = c.samples.nbytes + c.host_time_ns.nbytes
    scan_capture(path)  # imports and caches warm
    tracemalloc.start()
    try:
        scan = scan_capture(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert scan.samples == 40_000
    assert peak < 0.25 * whole, (peak, whole)
