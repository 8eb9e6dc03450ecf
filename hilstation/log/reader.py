"""Loading a capture into numpy, fast, including files cut short by a crash or a full disk.

The reader walks the MCAP records itself: chunks are decompressed a group at a time on a second thread
while the first reads the ones before them, and the fixed-size sample messages are copied into one structured
array a chunk at a time, instead of building a Python object per message. A file that ends mid-record (a
killed capture) gives every complete chunk and says what was cut; a file that is not a hilstation capture is
refused with the reason.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import stat
import struct
import zlib
from collections import deque
from collections.abc import Generator, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO, NamedTuple, Protocol, cast, overload

import lz4.frame  # type: ignore[import-untyped]
import numpy as np
import numpy.typing as npt
import zstandard

from hilstation.errors import HilstationError
from hilstation.log import layout
from hilstation.log.capture_events import CaptureEvent, parse_events

if TYPE_CHECKING:
    from concurrent.futures import Future

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_STATISTICS, OP_METADATA, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0B, 0x0C, 0x0E, 0x0F
_REC = struct.Struct("<BQ")
_MSG_HEAD = struct.Struct("<HIQQ")  # channel_id, sequence, log_time, publish_time
_CHUNK_HEAD = struct.Struct("<QQQI")  # start, end, uncompressed_size, uncompressed_crc
_SAMPLE_RECORD_LEN = _MSG_HEAD.size + layout.SAMPLE_BYTES
_SAMPLE_RECORD_STEP = _REC.size + _SAMPLE_RECORD_LEN  # one whole sample record: opcode, length, body
_PREFIX_BYTES = _REC.size + 2  # opcode, length and channel id: the same bytes in every sample record
_PREFIX_VOID = np.dtype((np.void, _PREFIX_BYTES))
_PAYLOAD_VOID = np.dtype((np.void, layout.SAMPLE_BYTES))
_ZSTD = zstandard.ZstdDecompressor()


class CaptureFormatError(HilstationError):
    """A file that is not a (readable) hilstation capture.

    Example: a ROS 2 bag passed to `hilstation info`, or a file that is not MCAP at all.
    """

    exit_code = 2


class DamagedCaptureError(HilstationError):
    """A capture some of whose data could not be read (a damaged chunk, a malformed record, a record cut by the
    file's end), read by a command the user did not allow to go on without it (--allow-damaged).

    Example: `hilstation convert run.mcap ...` on a file with one flipped bit in a chunk.
    """

    exit_code = 3


@dataclass(frozen=True)
class Damage:
    """What a pass over a capture could not read, counted: damaged_chunks (a CRC or decompression failed, or a
    header no writer makes), malformed_records (inner lengths that do not fit), torn_tail_bytes (a record cut by
    the end of the file that may have held data: a write failed or the disk filled; 0 when the file ends on a
    record boundary or in an index record), and what was read: samples_read in chunks_read chunks. finished:
    the data end record was met (False: the capture did not finish, killed or cut)."""

    damaged_chunks: int = 0
    malformed_records: int = 0
    torn_tail_bytes: int = 0
    samples_read: int = 0
    chunks_read: int = 0
    finished: bool = True
    data_crc_failed: bool = False  # the data section fails its CRC (checked when asked: data_crc=True)
    messages_unread: int = 0  # the summary's message count less the messages read (load_capture of a whole file)

    @property
    def skipped(self) -> bool:
        """Some of the file's data was not read, or cannot be trusted: what a command must say, and refuse
        unless allowed."""
        return bool(
            self.damaged_chunks
            or self.malformed_records
            or self.torn_tail_bytes
            or self.data_crc_failed
            or self.messages_unread
        )

    def describe(self) -> str:
        """One phrase: what was skipped and what was read ('' when nothing was skipped)."""
        if not self.skipped:
            return ""
        parts = []
        if self.damaged_chunks:
            parts.append(f"{self.damaged_chunks} damaged chunk(s)")
        if self.malformed_records:
            parts.append(f"{self.malformed_records} malformed record(s)")
        if self.torn_tail_bytes:
            parts.append(f"the file's last {self.torn_tail_bytes} bytes (a record cut short or its length damaged)")
        if self.messages_unread and not parts:  # a record read as another kind: its messages are what is missing
            parts.append(f"{self.messages_unread} of the messages the summary counts (a record's opcode damaged)")
        read = f"{self.samples_read} samples read from {self.chunks_read} chunk(s)"
        crc = (
            "the data section fails its CRC outside the chunks (a metadata, schema or channel record: what the "
            "file says of the device and its scales cannot be trusted)"
        )
        if not parts:
            return f"{crc}; {read}"
        return f"{' and '.join(parts)} skipped; {read}" + (f"; {crc}" if self.data_crc_failed else "")


def accept_damage(path: Path | str, damage: Damage | None, *, allow_damaged: bool) -> None:
    """DamagedCaptureError when the pass skipped data (damage.skipped) and the user did not allow it; the one
    check every command that reads samples makes before it uses them."""
    if damage is not None and damage.skipped and not allow_damaged:
        raise DamagedCaptureError(f"{path}: {damage.describe()}; pass --allow-damaged to go on with what was read")


def open_capture(path: Path) -> BinaryIO:
    """The file at path opened for reading, or CaptureFormatError for a path that is not a regular file (a FIFO,
    a directory, a device: reading one would block or mean nothing). Opened without blocking, so that a FIFO
    with no writer is refused at once rather than waited on."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise CaptureFormatError(f"cannot read {path}: {exc.strerror}") from exc
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        if stat.S_ISDIR(mode) and (path / "metadata.yaml").exists():
            raise CaptureFormatError(f"{path} is a directory, not a capture file: a ROS 2 bag; {_IMPORT_HINT}")
        kind = "a FIFO" if stat.S_ISFIFO(mode) else "a directory" if stat.S_ISDIR(mode) else "not a regular file"
        raise CaptureFormatError(f"{path} is {kind}, not a capture file: give the capture's own file")
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


class Described:
    """What a capture's metadata records say: the device, its parameters, its scales and sample period.
    Needs `path` and `metadata` (record name -> its string values)."""

    path: Path
    metadata: dict[str, dict[str, str]]

    def meta(self, name: str) -> dict[str, Any]:
        """A metadata record with JSON values decoded where they are JSON."""
        return decode_meta(self.metadata.get(name, {}))

    @property
    def device(self) -> dict[str, Any]:
        return self.meta(layout.META_DEVICE)

    @property
    def parameters(self) -> dict[str, Any]:
        return self.meta(layout.META_PARAMETERS)

    def scale(self, key: str) -> float:
        """A scale of the device record (gyro_lsb_per_dps, accel_lsb_per_g, temp_lsb_per_degc): a finite
        number above 0, or CaptureFormatError saying which is missing or wrong."""
        value = self.device.get(key)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise CaptureFormatError(f"{self.path}: the device record has no {key}")
        if not math.isfinite(value) or value <= 0:
            raise CaptureFormatError(f"{self.path}: the device record's {key} is {value!r}, not a number above 0")
        return float(value)

    @property
    def sample_period_s(self) -> float:
        """The device record's sample_period_us in seconds (10 ms when it has none)."""
        value = self.device.get("sample_period_us", 10_000)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
            raise CaptureFormatError(f"{self.path}: the device record's sample_period_us is {value!r}, not above 0")
        return float(value) / 1e6


@dataclass(frozen=True)
class Capture(Described):
    """A capture in memory. Sample arrays have one row per received sample, in arrival order."""

    path: Path
    samples: npt.NDArray[Any]  # SAMPLE_DTYPE rows (raw counts, device time, flags, the board's pitch/roll)
    host_time_ns: npt.NDArray[np.int64]  # when the host received each sample (ns since the Unix epoch)
    metadata: dict[str, dict[str, str]]
    statuses: Sequence[dict[str, Any]] = field(default_factory=list)  # STATUS records, parsed when first read
    events: list[CaptureEvent] = field(default_factory=list)  # log/capture_events.py
    logs: list[dict[str, Any]] = field(default_factory=list)
    channels: dict[str, int] = field(default_factory=dict)  # topic -> message count
    truncated: str | None = None  # what was cut, for a file that did not end properly
    damage: Damage = field(default_factory=Damage)  # what was skipped, counted

    # -- arrays in units ----------------------------------------------------------------------------

    @property
    def device_span_s(self) -> float:
        """Device time covered, in seconds: the sum of forward steps (a board restart starts a new clock)."""
        t = self.samples["device_time_us"].astype(np.int64)
        if t.size < 2:
            return 0.0
        steps = np.diff(t)
        steps[self._new_boot[1:]] = 0  # the step into a new boot's first sample is no device time
        return float(steps[steps > 0].sum()) / 1e6

    @property
    def _new_boot(self) -> npt.NDArray[np.bool_]:
        """Samples the capture marked as the first of a new boot (HOST_NEW_BOOT)."""
        return np.asarray((self.samples["host_flags"] & layout.HOST_NEW_BOOT) != 0, dtype=np.bool_)

    @property
    def time_s(self) -> npt.NDArray[np.float64]:
        """Device time of each sample, seconds since the first sample."""
        t = self.samples["device_time_us"].astype(np.float64)
        return (t - t[0]) / 1e6 if t.size else t

    # in units: computed in place on one new array (a second whole-length temporary is 69 MB a day per axis)

    @property
    def gyro_dps(self) -> npt.NDArray[np.float64]:
        """Gyro rate in deg/s, shape (N, 3)."""
        out = self.samples["gyro_raw_lsb"].astype(np.float64)
        out /= self.scale("gyro_lsb_per_dps")
        return out

    @property
    def accel_g(self) -> npt.NDArray[np.float64]:
        """Specific force in g, shape (N, 3)."""
        out = self.samples["accel_raw_lsb"].astype(np.float64)
        out /= self.scale("accel_lsb_per_g")
        return out

    @property
    def temp_degc(self) -> npt.NDArray[np.float64]:
        """Die temperature in degC, shape (N,)."""
        offset = self.device.get("temp_offset_degc", 0.0)
        if isinstance(offset, bool) or not isinstance(offset, int | float) or not math.isfinite(offset):
            raise CaptureFormatError(f"{self.path}: the device record's temp_offset_degc is {offset!r}, not a number")
        out = self.samples["temp_raw_lsb"].astype(np.float64)
        out /= self.scale("temp_lsb_per_degc")
        out += offset
        return out

    @property
    def lost_before(self) -> npt.NDArray[np.int64]:
        """Samples lost just before each received one (0 mostly), from the sequence numbers."""
        if self.samples.size == 0:
            return np.zeros(0, dtype=np.int64)
        return np.concatenate([np.zeros(1, dtype=np.int64), *self._lost_blocks()])

    @property
    def lost_samples(self) -> int:
        return sum(int(block.sum()) for block in self._lost_blocks())

    def _lost_blocks(self, size: int = 1 << 20) -> Iterator[npt.NDArray[np.int64]]:
        """lost_before of samples 1.. in blocks of `size`: a day of samples is 8.6 million, and each whole-length
        temporary of the computation would be 69 MB."""
        seq, boot = self.samples["sample_seq"], self.samples["host_flags"]
        for start in range(1, self.samples.size, size):
            stop = min(start + size, self.samples.size)
            yield lost_steps(seq[start - 1 : stop - 1], seq[start:stop], boot[start:stop])


def lost_steps(
    before_seq: npt.NDArray[np.integer], seq: npt.NDArray[np.integer], host_flags: npt.NDArray[np.integer]
) -> npt.NDArray[np.int64]:
    """Samples lost just before each sample of seq (B,), given the sequence number of the sample received
    before each (B,) and each one's host flags (B,)."""
    here = seq.astype(np.int64)
    before = before_seq.astype(np.int64)
    diff = here - before
    # the u32 counter wrapping (from near 2^32 to near 0) is loss-counted; any other step back is a restart
    wrap = (diff < 0) & (before > (1 << 32) - (1 << 20)) & (here < (1 << 20))
    step = np.where(wrap, diff + (1 << 32), diff)
    new_boot = (host_flags & layout.HOST_NEW_BOOT) != 0  # a new boot's counter is not loss
    return np.asarray(np.where((step > 0) & ~new_boot, step - 1, 0), dtype=np.int64)


def decode_meta(values: dict[str, str]) -> dict[str, Any]:
    """A metadata record's values, JSON decoded where they are JSON (the writer stores non-strings as JSON)."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        try:
            out[key] = json.loads(value)
        except (ValueError, RecursionError):  # nested past the parser's depth: a damaged or hostile record
            out[key] = value
    return out


def _string(buf: memoryview, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    if pos + 4 + n > len(buf):
        raise ValueError("a string runs past its record")
    return bytes(buf[pos + 4 : pos + 4 + n]).decode("utf-8", "replace"), pos + 4 + n


def _decompress(kind: str, data: memoryview, size: int) -> bytes:
    if kind == "":
        return bytes(data)
    if kind == "zstd":
        return _ZSTD.decompress(bytes(data), max_output_size=size)
    if kind == "lz4":
        return bytes(lz4.frame.decompress(bytes(data)))
    raise CaptureFormatError(f"unsupported chunk compression {kind!r}")


class JsonRecords(Sequence[dict[str, Any]]):
    """JSON message payloads parsed on first access, each into a dict with host_time_ns (its log time) when it
    has none; a payload that is not a JSON object is left out, as the eager reader left it out."""

    def __init__(self, raw: list[tuple[bytes, int]]) -> None:
        self._raw = raw
        self._parsed: list[dict[str, Any]] | None = None

    def _records(self) -> list[dict[str, Any]]:
        if self._parsed is None:
            out = []
            for payload, log_time in self._raw:
                try:
                    record = json.loads(payload)
                except (ValueError, RecursionError):
                    continue
                if isinstance(record, dict):
                    record.setdefault("host_time_ns", log_time)
                    out.append(record)
            self._parsed, self._raw = out, []
        return self._parsed

    @overload
    def __getitem__(self, index: int) -> dict[str, Any]: ...
    @overload
    def __getitem__(self, index: slice) -> Sequence[dict[str, Any]]: ...
    def __getitem__(self, index: int | slice) -> dict[str, Any] | Sequence[dict[str, Any]]:
        return self._records()[index]

    def __len__(self) -> int:
        return len(self._records())


@dataclass
class _State:
    channels: dict[int, str] = field(default_factory=dict)
    sample_channel: int | None = None
    rows: _Sink = field(default_factory=lambda: _Rows(0))  # where each complete chunk's samples go
    chunks: int = 0  # complete chunks that held samples
    json: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    status_raw: list[tuple[bytes, int]] = field(default_factory=list)  # STATUS payloads and log times, unparsed
    sample_prefix: tuple[int, bytes] = (-1, b"")  # (channel, the bytes every sample record of it starts with)
    last_run: int = 0  # the length of the last run of samples met: the guess for the next (_chunk_runs)
    prefix_array: npt.NDArray[np.uint8] = field(default_factory=lambda: np.zeros(0, dtype=np.uint8))
    counts: dict[str, int] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    bad_chunks: int = 0
    bad_records: int = 0  # records whose inner lengths do not fit them (damaged bytes): skipped
    odd_samples: dict[int, int] = field(default_factory=dict)  # payload length -> sample messages not of the layout
    data_crc: int = 0  # the data end record's CRC of the data section (0: none written)
    last_chunk_bytes: int = 0  # the last chunk's uncompressed size: what bounds the message index after it


def _channel(state: _State, body: memoryview) -> None:
    channel_id, _schema_id = struct.unpack_from("<HH", body)
    topic, _ = _string(body, 4)
    state.channels[channel_id] = topic
    if topic == layout.SAMPLE_TOPIC:
        state.sample_channel = channel_id


def _message(state: _State, body: memoryview) -> None:
    """Handle one message record that is not a sample of the layout's length."""
    if len(body) < _MSG_HEAD.size:
        state.odd_samples[-1] = state.odd_samples.get(-1, 0) + 1  # not even a message header
        return
    channel_id, _seq, log_time, _pub = _MSG_HEAD.unpack_from(body)
    topic = state.channels.get(channel_id)
    if topic is None:  # a channel no record defined: the chunk that defined it was lost (damage), counted so
        state.bad_records += 1
        return
    state.counts[topic] = state.counts.get(topic, 0) + 1
    if channel_id == state.sample_channel:
        # a sample of another length is not this layout: reading 44 bytes from it would take the next record's
        size = len(body) - _MSG_HEAD.size
        state.odd_samples[size] = state.odd_samples.get(size, 0) + 1
        return
    if topic == layout.STATUS_TOPIC:
        # one a second of the run (3,600 an hour): kept as bytes and parsed only if asked for (JsonRecords)
        state.status_raw.append((bytes(body[_MSG_HEAD.size :]), log_time))
        return
    if topic in (layout.EVENT_TOPIC, layout.LOG_TOPIC):
        try:
            record = json.loads(bytes(body[_MSG_HEAD.size :]))
        except (ValueError, RecursionError):
            return
        if isinstance(record, dict):
            record.setdefault("host_time_ns", log_time)  # files written before every JSON message carried it
            state.json.setdefault(topic, []).append(record)


def _sample_run(data: npt.NDArray[np.uint8], pos: int, end: int, prefix: npt.NDArray[np.uint8]) -> int:
    """How many sample records follow one another from pos (the one at pos is one): they all have the same
    length, so a run is found with a few vector comparisons instead of a Python step per record."""
    run, look = 0, 128  # a capture writes a STATUS among every 100 samples
    while True:
        n = min(look, (end - pos) // _SAMPLE_RECORD_STEP)
        if n == 0:
            return run
        records = data[pos : pos + n * _SAMPLE_RECORD_STEP].reshape(n, _SAMPLE_RECORD_STEP)
        same = (records[:, :_PREFIX_BYTES] == prefix).all(axis=1)
        if not same.all():
            return run + int(np.argmin(same))
        run, pos, look = run + n, pos + n * _SAMPLE_RECORD_STEP, min(look * 4, 1 << 16)


def _chunk_runs(state: _State, data: bytes) -> tuple[int, npt.NDArray[np.uint8]] | None:
    """A chunk's records walked by guessing: a capture writes its samples in runs of the same length between
    STATUS records, so a run is taken to be as long as the last one when the record at its last place is a
    sample and the one after it is not, and every guessed run is then checked in one vectorised comparison.
    Returns what _records returns, or None where the guess cannot be made or was wrong (a record opening a
    channel inside the chunk, a guessed run with another record in it): the exact walk then reads the chunk.
    The other records are handled only after the check, so a wrong guess leaves no trace."""
    channel = state.sample_channel
    if channel is None:
        return None
    if state.sample_prefix[0] != channel:
        state.sample_prefix = (channel, _REC.pack(OP_MESSAGE, _SAMPLE_RECORD_LEN) + struct.pack("<H", channel))
        state.prefix_array = np.frombuffer(state.sample_prefix[1], dtype=np.uint8)
    prefix = state.sample_prefix[1]
    step = _SAMPLE_RECORD_STEP
    end = len(data)
    runs: list[tuple[int, int]] = []
    guessed = False
    others: list[tuple[int, int, int]] = []
    pos = 0
    last = state.last_run  # a capture in real time writes a chunk a second: one run of ~100 samples and a STATUS
    starts = data.startswith
    while pos + 9 <= end:
        if starts(prefix, pos):
            if pos + step > end:
                break  # a sample record cut by the chunk's end: the exact walk stops there too
            guess = pos + last * step
            if last and guess <= end and starts(prefix, guess - step) and not starts(prefix, guess):
                run = last
                guessed = True
            else:
                run = _sample_run(np.frombuffer(data, dtype=np.uint8), pos, end, state.prefix_array)
            runs.append((pos, run))
            pos += run * step
            last = run
            continue
        op, length = _REC.unpack_from(data, pos)
        if pos + 9 + length > end:
            break
        if op == OP_CHANNEL:
            return None
        others.append((pos, op, length))
        pos += 9 + length
    records = _run_records(data, runs)
    if guessed and not (records[:, :_PREFIX_BYTES] == state.prefix_array).all():
        return None
    state.last_run = last
    view = memoryview(data)
    for p, op, length in others:
        try:
            _record(state, op, view[p + 9 : p + 9 + length], in_chunk=True)
        except (struct.error, ValueError, IndexError):
            state.bad_records += 1
    return pos, records


def _run_records(data: bytes, runs: list[tuple[int, int]]) -> npt.NDArray[np.uint8]:
    """Every sample record of the runs ((first record's offset, count)) as a row of its bytes, (records,
    _SAMPLE_RECORD_STEP): a view of one run, a copy of a few, one gather of many (a capture writes a STATUS
    among every 100 samples: a chunk of a capture at speed=max holds 30 runs and more)."""
    if len(runs) <= _FEW_RUNS:
        array = np.frombuffer(data, dtype=np.uint8)
        blocks = [array[p : p + n * _SAMPLE_RECORD_STEP].reshape(n, _SAMPLE_RECORD_STEP) for p, n in runs]
        if len(blocks) <= 1:
            return blocks[0] if blocks else np.empty((0, _SAMPLE_RECORD_STEP), dtype=np.uint8)
        return np.concatenate(blocks)
    first = np.fromiter((p for p, _ in runs), dtype=np.int64, count=len(runs))
    counts = np.fromiter((n for _, n in runs), dtype=np.int64, count=len(runs))
    within = np.arange(int(counts.sum()), dtype=np.int64) - np.repeat(np.cumsum(counts) - counts, counts)
    at = np.repeat(first, counts) + within * _SAMPLE_RECORD_STEP
    # every record-long window of the chunk as one element (a view, no copy): taking elements copies each
    # record with one memcpy, where rows of a 2-D byte view are copied byte by byte
    step = np.dtype((np.void, _SAMPLE_RECORD_STEP))
    windows = np.ndarray((len(data) - _SAMPLE_RECORD_STEP + 1,), dtype=step, buffer=data, strides=(1,))
    return np.asarray(windows[at].view(np.uint8).reshape(-1, _SAMPLE_RECORD_STEP), dtype=np.uint8)


_FEW_RUNS = 4  # up to this many runs a chunk's records are sliced and joined, beyond it gathered


def _records(state: _State, data: bytes, *, in_chunk: bool) -> tuple[int, npt.NDArray[np.uint8]]:
    """Walk records; returns (bytes consumed, the sample records met, a row of bytes each)."""
    if in_chunk:
        guessed = _chunk_runs(state, data)
        if guessed is not None:
            return guessed
    view = memoryview(data)
    array = np.frombuffer(data, dtype=np.uint8) if in_chunk else None
    prefix: npt.NDArray[np.uint8] | None = None
    pos = 0
    end = len(data)
    samples: list[tuple[int, int]] = []
    sample_channel = state.sample_channel
    while pos + 9 <= end:
        op, length = _REC.unpack_from(view, pos)
        body_start = pos + 9
        if body_start + length > end:
            break
        if (
            array is not None
            and op == OP_MESSAGE
            and length == _SAMPLE_RECORD_LEN
            and sample_channel is not None
            and view[body_start] | view[body_start + 1] << 8 == sample_channel
        ):
            # the hot path: a run of samples (remember where the first payload starts and how many follow)
            if prefix is None:
                prefix = array[pos : pos + _PREFIX_BYTES].copy()
            run = _sample_run(array, pos, end, prefix)
            samples.append((pos, run))
            pos += run * _SAMPLE_RECORD_STEP
            continue
        body = view[body_start : body_start + length]
        try:
            done = _record(state, op, body, in_chunk=in_chunk)
        except (struct.error, ValueError, IndexError):
            state.bad_records += 1
            done = False
        if op == OP_CHANNEL:
            sample_channel = state.sample_channel
        if done:
            return -1, _run_records(data, samples)
        pos = body_start + length
    return pos, _run_records(data, samples)


def _record(state: _State, op: int, body: memoryview, *, in_chunk: bool) -> bool:
    """Handle one record that is not a run of samples; True at the data end record. Raises struct.error or
    ValueError for a record whose inner lengths do not fit it."""
    if op == OP_CHANNEL:
        _channel(state, body)
    elif op == OP_MESSAGE:
        _message(state, body)
    elif op == OP_METADATA:
        name, p = _string(body, 0)
        (map_len,) = struct.unpack_from("<I", body, p)
        p += 4
        stop = p + map_len
        values: dict[str, str] = {}
        while p < stop:
            key, p = _string(body, p)
            value, p = _string(body, p)
            values[key] = value
        state.metadata[name] = values
    elif op == OP_CHUNK and not in_chunk:
        _chunk(state, body)
    if op == OP_DATA_END and not in_chunk:
        if len(body) != 4:  # its CRC alone: a record of another length is another record's damaged opcode
            raise ValueError(f"a data end record of {len(body)} bytes")
        (state.data_crc,) = struct.unpack_from("<I", body)
        return True
    if not in_chunk and op not in _READ_OPS:
        raise ValueError(f"a record of opcode {op:#04x} in the data section")
    return False


class _ChunkBody(NamedTuple):
    """A chunk record's header fields and its compressed bytes (a view of the record). A named tuple, not a
    frozen dataclass: one is made for every chunk, 86,400 a day, and a frozen dataclass takes 3x as long."""

    kind: str  # compression: "zstd", "lz4" or "" (none)
    data: memoryview
    size: int  # uncompressed
    crc: int  # of the uncompressed bytes; 0: none written


_ZSTD_NAME = struct.pack("<I", 4) + b"zstd"  # the compression field of every chunk hilstation writes


def _chunk_body(body: memoryview) -> _ChunkBody | None:
    """The chunk's fields, or None for a header no capture writes (a chunk claiming more than MAX_CHUNK_BYTES:
    damaged, and it would be allocated). Raises struct.error or ValueError for one whose lengths do not fit."""
    _start, _end, size, crc = _CHUNK_HEAD.unpack_from(body)
    at = _CHUNK_HEAD.size
    if body[at : at + len(_ZSTD_NAME)] == _ZSTD_NAME:
        kind, p = "zstd", at + len(_ZSTD_NAME)
    else:
        kind, p = _string(body, at)
    (n,) = struct.unpack_from("<Q", body, p)
    if size > MAX_CHUNK_BYTES:
        return None
    return _ChunkBody(kind, body[p + 8 : p + 8 + n], size, crc)


def _chunk(state: _State, body: memoryview) -> None:
    chunk = _chunk_body(body)
    if chunk is None:
        state.bad_chunks += 1
        return
    state.last_chunk_bytes = chunk.size
    try:
        raw = _decompress(chunk.kind, chunk.data, chunk.size)
    except (zstandard.ZstdError, RuntimeError, ValueError, MemoryError):
        state.bad_chunks += 1  # compressed bytes damaged: nothing in this chunk can be trusted
        return
    _chunk_contents(state, raw, chunk.crc)


def _chunk_contents(state: _State, raw: bytes, crc: int) -> None:
    """A decompressed chunk: checked against its CRC, its records read, its samples copied out."""
    if crc and zlib.crc32(raw) != crc:
        state.bad_chunks += 1  # a chunk torn by a crash: its CRC tells, skip it
        return
    _, records = _records(state, raw, in_chunk=True)
    if records.size:
        # the chunk's bytes are let go right after
        state.rows.add(records, receive_time_in_publish=_device_clock(state))
        state.chunks += 1


def _device_clock(state: _State) -> bool:
    """A capture on the device's clock keeps each sample's receive time in publish_time (docs/log-format.md)."""
    return state.metadata.get(layout.META_CAPTURE, {}).get("log_time") == "device"


# the writer closes a chunk at 64 MiB (log/writer.py); a header claiming more than this is damaged
MAX_CHUNK_BYTES = 256 << 20
_HEAD_BYTES = 4096  # enough for the magic and the header record (profile and library strings)
_MAX_CHUNK_RATIO = 64  # a bound on a chunk's compression ratio, for a damaged header's uncompressed size


def load_capture(path: Path | str, *, data_crc: bool = False) -> Capture:
    """Load a hilstation capture. Raises CaptureFormatError for anything else. Every chunk is checked against
    its CRC; with data_crc the data section against the data end record's too (its metadata: a few ms an hour),
    what the commands ask for before they use the file's scales. What was skipped is in damage.

    The file is read record by record and each chunk's samples are copied out as it is decompressed: memory
    holds the samples (52 bytes each with their receive time) and the few groups of chunks being decompressed
    (_Unpacker), not the file or its decompressed chunks."""
    path = Path(path)
    try:
        with open_capture(path) as f:
            return _load(path, f, os.fstat(f.fileno()).st_size, data_crc=data_crc)
    except OSError as exc:
        raise CaptureFormatError(f"cannot read {path}: {exc.strerror}") from exc


def _load(path: Path, f: BinaryIO, size: int, *, data_crc: bool) -> Capture:
    pos = _data_start(path, f)
    counted = _summary_message_count(f, size)
    rows = _Rows(_sample_bound(f, pos, size) if counted is None else counted)
    state = _State(rows=rows)
    end, ended = _walk(state, f, pos, size)
    samples, host_ns = rows.result()
    truncated = _verdict(path, state, f, size, (end, ended), samples.size)
    damage = _damage(state, f, size, (end, ended), int(samples.size), data_crc=data_crc)
    if counted is not None and ended:  # the summary's count against what was read: a chunk read as another record
        unread = counted - int(samples.size) - sum(state.counts.values())
        damage = dataclasses.replace(damage, messages_unread=abs(unread))
    return Capture(
        path=path,
        samples=samples,
        host_time_ns=host_ns,
        metadata=state.metadata,
        statuses=JsonRecords(state.status_raw),
        events=parse_events(state.json.get(layout.EVENT_TOPIC, [])),
        logs=state.json.get(layout.LOG_TOPIC, []),
        channels={**state.counts, layout.SAMPLE_TOPIC: int(samples.size)},
        truncated=truncated,
        damage=damage,
    )


def _data_start(path: Path, f: BinaryIO) -> int:
    """Where the data records start, after the magic and a hilstation header; CaptureFormatError if not."""
    head = f.read(_HEAD_BYTES)
    if head.startswith(_ROSBAG1_MAGIC):
        raise CaptureFormatError(f"{path} is a ROS 1 bag, not a capture: {_IMPORT_HINT}")
    if not head.startswith(MAGIC):
        raise CaptureFormatError(f"{path} is not an MCAP file (it does not start with the MCAP magic)")
    pos = len(MAGIC)
    if len(head) < pos + 9 or head[pos] != OP_HEADER:
        raise CaptureFormatError(f"{path} is an MCAP file without a header record")
    try:
        profile, _ = _string(memoryview(head), pos + 9)
    except (struct.error, ValueError):
        raise CaptureFormatError(f"{path} is an MCAP file with a damaged header record") from None
    if profile != layout.PROFILE:
        hint = f": a ROS 2 bag; {_IMPORT_HINT}" if profile == "ros2" else ""
        raise CaptureFormatError(f"{path} is an MCAP file but not a hilstation capture (profile {profile!r}){hint}")
    return pos


_ROSBAG1_MAGIC = b"#ROSBAG V2.0"
_IMPORT_HINT = "`hilstation import FILE --preset ... --out capture.mcap` converts a bag's sensor_msgs/Imu into one"


def _check_samples(path: Path, state: _State) -> None:
    """CaptureFormatError if sample messages not of the layout were met."""
    if state.odd_samples:
        sizes = ", ".join(
            f"{n} of {size} bytes" if size >= 0 else f"{n} shorter than a message header"
            for size, n in sorted(state.odd_samples.items())
        )
        raise CaptureFormatError(
            f"{path}: {sum(state.odd_samples.values())} {layout.SAMPLE_TOPIC} messages are not the layout's "
            f"{layout.SAMPLE_BYTES}-byte sample ({sizes}): not a capture this hilstation can read"
        )


def _damage(state: _State, f: BinaryIO, size: int, walked: tuple[int, bool], samples: int, *, data_crc: bool) -> Damage:
    """The walk's skips, counted (where it stopped, whether it met the data end); with data_crc the data
    section is checked against the data end record's CRC too, when it has one (a read of the file again:
    about 5 ms an hour, which the loader itself does not spend; the commands do)."""
    end, ended = walked
    torn = size - end if not ended and end < size and not _cut_index(f, end, size, state.last_chunk_bytes) else 0
    failed = False
    if data_crc and ended and state.data_crc and not (state.bad_chunks or state.bad_records):  # else it fails anyway
        failed = _crc_of(f, end - _REC.size - 4) != state.data_crc  # up to the data end record (opcode, length, CRC)
    return Damage(state.bad_chunks, state.bad_records, torn, samples, state.chunks, ended, failed)


def _cut_index(f: BinaryIO, end: int, size: int, chunk_bytes: int) -> bool:
    """Whether the record the walk stopped at (at end, cut by the end of the file) is one that holds no sample:
    a message index the writer puts after each chunk (a write that failed between the two), of a length the
    index of the chunk before it can have (16 bytes a message, a message at least 31 bytes of the chunk), or the
    data end record itself. Any other record, or a length no such index has (a chunk whose opcode and length
    were damaged), lost what it held."""
    f.seek(end)
    head = f.read(9)
    if len(head) < 9:
        return False  # not even the record's length: what it was cannot be told
    op, length = _REC.unpack(head)
    index_bound = 6 + 16 * (chunk_bytes // (_REC.size + _MSG_HEAD.size) + 1)
    return (op == 0x07 and length <= index_bound) or (op == OP_DATA_END and size - end < 9 + 4)


def _verdict(path: Path, state: _State, f: BinaryIO, size: int, walked: tuple[int, bool], samples: int) -> str | None:  # noqa: PLR0917
    """After the walk (where it stopped, whether it met the data end): CaptureFormatError for what is not a
    capture, else what was cut or skipped (None: nothing)."""
    end, ended = walked
    _check_samples(path, state)
    if layout.META_CAPTURE not in state.metadata and ended:
        raise CaptureFormatError(f"{path} has no {layout.META_CAPTURE} record: not a hilstation capture")
    truncated = None
    if not ended:
        truncated = (
            f"the file ends at byte {size} without its index: the capture did not finish (killed, power cut "
            f"or disk full); {samples} samples in {state.chunks} complete chunks were recovered"
        )
        if state.bad_chunks:
            truncated += f", {state.bad_chunks} torn chunk(s) skipped"
        if state.bad_records:
            truncated += f", {state.bad_records} malformed record(s) skipped"
    elif not _ends_with_magic(f, size, end):
        truncated = "the summary section at the end of the file is cut; every data record was complete and read"
    elif state.bad_chunks or state.bad_records:
        truncated = (
            f"{state.bad_chunks} damaged chunk(s) and {state.bad_records} malformed record(s) skipped; "
            f"{samples} samples read from the rest"
        )
    return truncated


class CaptureStream(Described):
    """One pass over a capture's samples, a chunk at a time, with load_capture's checks: memory holds one
    chunk's samples whatever the capture's length (a day-long capture is 518 MB loaded whole).

    Iterate chunks() once. The metadata fills in as its records are read (a capture writes them first);
    after the pass, samples is the number of samples read and truncated says what load_capture would."""

    def __init__(self, path: Path | str, *, data_crc: bool = False) -> None:
        self.path = Path(path)
        self.data_crc = data_crc  # check the data section's CRC at the end of the pass (load_capture's data_crc)
        self.metadata: dict[str, dict[str, str]] = {}
        self.samples = 0
        self.truncated: str | None = None
        self.damage = Damage()

    def chunks(self) -> Iterator[tuple[npt.NDArray[Any], npt.NDArray[np.int64]]]:
        """Each complete chunk's samples (SAMPLE_DTYPE rows) and receive times (ns), in file order. Raises
        CaptureFormatError as load_capture would: before the first chunk for a file that is not a capture, and
        at the end for a missing capture record or for sample messages not of the layout (no chunk is handed
        on after the first of those is met)."""
        try:
            with open_capture(self.path) as f:
                yield from self._chunks(f, os.fstat(f.fileno()).st_size)
        except OSError as exc:
            raise CaptureFormatError(f"cannot read {self.path}: {exc.strerror}") from exc

    def _chunks(self, f: BinaryIO, size: int) -> Iterator[tuple[npt.NDArray[Any], npt.NDArray[np.int64]]]:
        pos = _data_start(self.path, f)
        pending = _Pending()
        state = _State(rows=pending, metadata=self.metadata)
        steps = _walk_steps(state, f, pos, size)
        while True:
            try:
                next(steps)
                done = None
            except StopIteration as stop:
                done = cast(tuple[int, bool], stop.value)
            if state.odd_samples:  # not this layout: read on to count them all (load_capture's message), then refuse
                pending.chunks.clear()
                if done is None:
                    continue
                _check_samples(self.path, state)
            while pending.chunks:
                samples, host_ns = pending.chunks.pop(0)
                self.samples += samples.size
                yield samples, host_ns
            if done is not None:
                self.truncated = _verdict(self.path, state, f, size, done, self.samples)
                self.damage = _damage(state, f, size, done, self.samples, data_crc=self.data_crc)
                counted = _summary_message_count(f, size) if done[1] else None
                if counted is not None:  # as load_capture checks it: a chunk read as another record
                    unread = counted - self.samples - sum(state.counts.values())
                    self.damage = dataclasses.replace(self.damage, messages_unread=abs(unread))
                return


class _Counted:
    """A sink that only counts the samples handed to it (verify_capture: every chunk read, nothing kept)."""

    def __init__(self) -> None:
        self.n = 0

    def add(self, records: npt.NDArray[np.uint8], *, receive_time_in_publish: bool = False) -> None:
        self.n += records.shape[0]

    def add_at(self, data: bytes, at: npt.NDArray[np.int64], *, receive_time_in_publish: bool = False) -> None:
        self.n += at.size


def _crc_of(f: BinaryIO, stop: int, block: int = 64 << 10) -> int:
    """The CRC-32 of the file's bytes [0, stop), read a block at a time (memory: a block, not the file)."""
    f.seek(0)
    crc, pos = 0, 0
    while pos < stop:
        data = f.read(min(block, stop - pos))
        if not data:
            break
        crc, pos = zlib.crc32(data, crc), pos + len(data)
    return crc


def verify_capture(path: Path | str) -> Damage:
    """Every chunk of the capture decompressed and checked against its CRC, every record walked, as load_capture
    does, without keeping a sample (memory: the groups of chunks in flight). What `info` checks a file with."""
    path = Path(path)
    try:
        with open_capture(path) as f:
            size = os.fstat(f.fileno()).st_size
            sink = _Counted()
            state = _State(rows=sink)
            end, ended = _walk(state, f, _data_start(path, f), size)
            return _damage(state, f, size, (end, ended), sink.n, data_crc=True)
    except OSError as exc:
        raise CaptureFormatError(f"cannot read {path}: {exc.strerror}") from exc


def _summary_message_count(f: BinaryIO, size: int) -> int | None:
    """The number of messages a complete file's Statistics record gives (its summary, found from the footer
    through the summary offsets), or None where the file has none or it does not parse. Only what the rows are
    allocated for, so it is not trusted beyond that: a count too small grows them, one larger than the file
    could hold is refused."""
    footer = size - len(MAGIC) - _REC.size - _FOOTER.size
    if footer <= 0:
        return None
    f.seek(footer)
    tail = f.read(_REC.size + _FOOTER.size + len(MAGIC))
    if len(tail) != size - footer or not tail.endswith(MAGIC) or _REC.unpack_from(tail) != (OP_FOOTER, _FOOTER.size):
        return None
    _summary_start, offsets_start, _crc = _FOOTER.unpack_from(tail, _REC.size)
    if not 0 < offsets_start < footer:
        return None
    f.seek(offsets_start)
    offsets = f.read(footer - offsets_start)
    pos = 0
    while pos + _REC.size + _SUMMARY_OFFSET.size <= len(offsets):
        op, length = _REC.unpack_from(offsets, pos)
        if op != OP_SUMMARY_OFFSET or length != _SUMMARY_OFFSET.size:
            return None
        group, start, group_length = _SUMMARY_OFFSET.unpack_from(offsets, pos + _REC.size)
        if group == OP_STATISTICS and start > 0 and start + _REC.size + 8 <= footer:
            f.seek(start)
            head = f.read(_REC.size + 8)
            op, length = _REC.unpack_from(head)
            (count,) = struct.unpack_from("<Q", head, _REC.size)
            plausible = count <= size * _MAX_CHUNK_RATIO // _SAMPLE_RECORD_STEP
            return int(count) if op == OP_STATISTICS and length >= 8 and length <= group_length and plausible else None
        pos += _REC.size + length
    return None


_FOOTER = struct.Struct("<QQI")  # summary_start, summary_offset_start, summary_crc
_SUMMARY_OFFSET = struct.Struct("<BQQ")  # group_opcode, group_start, group_length


def _sample_bound(f: BinaryIO, pos: int, size: int) -> int:
    """At most how many sample records the file's chunks hold, from their headers alone (a seek per
    record): what the rows are allocated for, so that they are not grown and copied."""
    bound = 0
    f.seek(pos)
    while pos + 9 <= size:
        head = f.read(9 + _CHUNK_HEAD.size)
        if len(head) < 9:
            break
        op, length = _REC.unpack_from(head)
        if pos + 9 + length > size:
            break
        if op == OP_CHUNK and len(head) == 9 + _CHUNK_HEAD.size:
            _start, _end, uncompressed, _crc = _CHUNK_HEAD.unpack_from(head, 9)
            bound += min(uncompressed, _MAX_CHUNK_RATIO * length) // _SAMPLE_RECORD_STEP
        pos += 9 + length
        f.seek(pos)
    return bound


_READ_OPS = frozenset((OP_CHANNEL, OP_MESSAGE, OP_METADATA, OP_CHUNK, OP_DATA_END))  # other records are skipped
# what else a data section holds (schemas, message indexes, attachments): skipped unread. A record of any other
# opcode here is damage (a chunk whose opcode byte flipped): handed on so that the walk counts it malformed
_SKIPPED_OPS = frozenset((OP_HEADER, OP_SCHEMA, 0x07, 0x09))  # the walk starts at the header


def _walk(state: _State, f: BinaryIO, pos: int, size: int) -> tuple[int, bool]:
    """Read the data section's records from pos; returns (where reading stopped, whether the data end record
    was reached). A record cut by the end of the file ends the walk: a crash leaves the file so.

    Chunks are decompressed a group at a time on a second thread while this one reads the chunks before them
    (_Unpacker): on two cores the load takes about as long as the decompression alone. Everything else is done
    here, in file order."""
    records = _DataRecords(f, pos, size)
    with _Unpacker(state) as unpacker:
        for op, body in records:
            if op == OP_CHUNK:
                try:
                    chunk = _chunk_body(body)
                except (struct.error, ValueError, IndexError):
                    state.bad_records += 1
                    continue
                if chunk is not None:
                    state.last_chunk_bytes = chunk.size
                unpacker.add(chunk)
                continue
            unpacker.finish()  # a record between chunks is read after the chunks before it
            try:
                done = _record(state, op, body, in_chunk=False)
            except (struct.error, ValueError, IndexError):
                state.bad_records += 1
                done = False
            if done:
                return records.pos, True
        unpacker.finish()  # the file ends without its data end record: every complete chunk still counts
    return records.pos, False


class _DataRecords:
    """The data section's records from pos on that the reader reads (_READ_OPS, and any of an opcode a data section
    never holds, for the walk to count), as (opcode, body): the body a
    view of a block of the file (a chunk of a real-time capture is ~4 KiB: a read and
    a seek a record cost more than the record). The others are skipped unread. Iteration ends at the first
    record cut by the end of the file (a crash leaves the file so); pos is then where reading stopped, and
    after each record the position past it. block: the bytes read at a time (at least a whole record)."""

    def __init__(self, f: BinaryIO, pos: int, size: int, block: int = 256 << 10) -> None:
        self.f, self.pos, self.size, self.block_bytes = f, pos, size, block
        self.block, self.base = memoryview(b""), pos  # the file's bytes [base, base + len(block))
        f.seek(pos)

    def __iter__(self) -> Iterator[tuple[int, memoryview]]:
        while self.pos + 9 <= self.size:
            if not self._have(9):
                return
            op, length = _REC.unpack_from(self.block, self.pos - self.base)
            end = self.pos + 9 + length
            if end > self.size:
                return
            if op not in _READ_OPS and op in _SKIPPED_OPS:
                self.pos = end
                continue
            if not self._have(9 + length):
                return
            body = self.block[self.pos - self.base + 9 : end - self.base]
            self.pos = end
            yield op, body

    def _have(self, need: int) -> bool:
        """Whether the block holds `need` bytes from pos, reading a block from pos when it does not (the tail of
        the last one is read again rather than joined)."""
        if self.pos + need <= self.base + len(self.block):
            return True
        if self.pos != self.base + len(self.block):
            self.f.seek(self.pos)
        self.block, self.base = memoryview(self.f.read(max(self.block_bytes, need))), self.pos
        return len(self.block) >= need


class _Unpacker:
    """Decompresses chunks GROUP_BYTES of compressed bytes at a time on one worker thread, at most IN_FLIGHT
    groups ahead of the reading, and hands each chunk to _chunk_contents in file order on the reading thread.

    A group of zstd chunks is one call of zstandard's multi_decompress_to_buffer, which releases the GIL for the
    whole group: one decompress call a chunk would take the GIL back 3,600 times an hour against the reading
    thread (10x slower than alone, measured). A group with a damaged chunk in it is decompressed again chunk
    by chunk here, so that the damage costs that chunk only. Memory: the groups in flight (at most IN_FLIGHT + 2
    of GROUP_BYTES compressed, and their chunks decompressed), not the file."""

    GROUP_BYTES = 256 << 10
    IN_FLIGHT = 1

    def __init__(self, state: _State) -> None:
        self.state = state
        self.group: list[_ChunkBody] = []
        self.group_bytes = 0
        self.pending: deque[tuple[list[_ChunkBody], Future[_Unpacked] | None]] = deque()  # None: not zstd
        # imported here: concurrent.futures takes 6 ms to import (logging with it), and only a load needs it
        from concurrent.futures import ThreadPoolExecutor  # noqa: PLC0415

        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="hilstation-chunks")

    def __enter__(self) -> _Unpacker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)

    def add(self, chunk: _ChunkBody | None) -> None:
        if chunk is None:
            self.state.bad_chunks += 1
            return
        self.group.append(chunk)
        self.group_bytes += len(chunk.data)
        if self.group_bytes >= self.GROUP_BYTES:
            self._submit()
            while len(self.pending) > self.IN_FLIGHT:
                self._hand_on(*self.pending.popleft())

    def finish(self) -> None:
        """Hand on every chunk added so far."""
        self._submit()
        while self.pending:
            self._hand_on(*self.pending.popleft())

    def _submit(self) -> None:
        if not self.group:
            return
        group = self.group
        self.group, self.group_bytes = [], 0
        zstd = all(c.kind == "zstd" for c in group)
        self.pending.append((group, self.pool.submit(_decompress_group, group) if zstd else None))

    def _hand_on(self, group: list[_ChunkBody], future: Future[_Unpacked] | None) -> None:
        try:
            segments = None if future is None else future.result()
        except (zstandard.ZstdError, ValueError, MemoryError):
            segments = None  # a damaged chunk in the group: each chunk on its own, below
        if segments is not None and segments.joined is not None:
            _group_contents(self.state, group, segments.joined, segments.sizes)
            return
        if segments is not None:
            for chunk, raw in zip(group, segments.chunks, strict=True):
                _checked_contents(self.state, raw, chunk.crc)
            return
        for chunk in group:
            try:
                raw = _decompress(chunk.kind, chunk.data, chunk.size)
            except (zstandard.ZstdError, RuntimeError, ValueError, MemoryError):
                self.state.bad_chunks += 1  # compressed bytes damaged: nothing in this chunk can be trusted
                continue
            _checked_contents(self.state, raw, chunk.crc)


def _checked_contents(state: _State, raw: bytes, crc: int) -> None:
    try:
        _chunk_contents(state, raw, crc)
    except (struct.error, ValueError, IndexError):
        state.bad_records += 1  # as the walk counts a chunk record it cannot read


def _group_contents(state: _State, group: list[_ChunkBody], joined: bytes, sizes: list[int]) -> None:
    """A decompressed group's chunks, in order, as _chunk_contents would take them one by one. The chunks of a
    capture in real time (the last run's number of samples, then one STATUS ending the chunk) are found for the
    whole group at once and their samples copied out in one go (_seconds); a chunk of any other shape, and every
    chunk after it in the group, goes through _chunk_contents."""
    ends = np.cumsum(sizes, dtype=np.int64)
    starts = ends - np.diff(ends, prepend=0)
    seconds = _Seconds(state, joined, starts, ends)
    view = memoryview(joined)
    for i, chunk in enumerate(group):
        start, end = int(starts[i]), int(ends[i])
        if chunk.crc and zlib.crc32(view[start:end]) != chunk.crc:
            state.bad_chunks += 1  # a chunk torn by a crash: its CRC tells, skip it
            continue
        if seconds.take(i):
            continue
        seconds.flush()
        seconds.stop()  # a chunk of another shape may open a channel or change the run: the rest one by one
        _checked_contents(state, joined[start:end], 0)
    seconds.flush()


class _Seconds:
    """The chunks of a group that are one second of a capture in real time: a run of state.last_run samples,
    then one STATUS message that ends the chunk, every record of the run checked to be a sample (one vector
    comparison for the group). take(i) keeps chunk i's STATUS and marks its samples; flush() copies the marked
    samples out in one gather."""

    def __init__(self, state: _State, joined: bytes, starts: npt.NDArray[np.int64], ends: npt.NDArray[np.int64]):
        self.state, self.joined = state, joined
        self.run = state.last_run
        self.starts, self.ends = starts, ends
        self.fit = np.zeros(starts.size, dtype=np.bool_)
        self.log_ns = np.zeros(starts.size, dtype=np.int64)
        self.marked: list[int] = []
        status = [cid for cid, topic in state.channels.items() if topic == layout.STATUS_TOPIC]
        known = self.run and state.sample_channel is not None and state.sample_prefix[0] == state.sample_channel
        if known and len(status) == 1 and status[0] != state.sample_channel:
            self._find(status[0])

    def _find(self, status_channel: int) -> None:
        data, run, step = self.joined, self.run, _SAMPLE_RECORD_STEP
        at = self.starts + run * step  # where each chunk's STATUS would start
        room = np.flatnonzero(self.ends - at >= _REC.size + _MSG_HEAD.size)
        if room.size == 0:
            return
        a = at[room]
        # unaligned views of the joined chunks, one element at every byte: gathered at the records' offsets
        op = np.frombuffer(data, dtype=np.uint8)[a]
        length = np.ndarray((len(data) - 7,), dtype="<i8", buffer=data, strides=(1,))[a + 1]
        channel = np.ndarray((len(data) - 1,), dtype="<u2", buffer=data, strides=(1,))[a + _REC.size]
        status = (
            (op == OP_MESSAGE)
            & (length >= _MSG_HEAD.size)
            & (a + _REC.size + length == self.ends[room])
            & (channel == status_channel)
        )
        room, a = room[status], a[status]
        if room.size == 0:
            return
        heads = np.ndarray((len(data) - _PREFIX_BYTES + 1,), dtype=_PREFIX_VOID, buffer=data, strides=(1,))
        samples = (
            heads[self.starts[room][:, None] + np.arange(run) * step] == self.state.prefix_array.view(_PREFIX_VOID)[0]
        )
        whole = samples.all(axis=1)
        self.fit[room[whole]] = True
        times = np.ndarray((len(data) - 7,), dtype="<i8", buffer=data, strides=(1,))
        self.log_ns[room[whole]] = times[a[whole] + _REC.size + 6]  # after channel_id u16 and sequence u32

    def take(self, i: int) -> bool:
        if not self.fit[i]:
            return False
        state, end = self.state, int(self.ends[i])
        status_at = int(self.starts[i]) + self.run * _SAMPLE_RECORD_STEP + _REC.size + _MSG_HEAD.size
        state.counts[layout.STATUS_TOPIC] = state.counts.get(layout.STATUS_TOPIC, 0) + 1  # as _message keeps it
        state.status_raw.append((self.joined[status_at:end], int(self.log_ns[i])))
        state.last_run = self.run
        self.marked.append(i)
        return True

    def stop(self) -> None:
        self.fit[:] = False

    def flush(self) -> None:
        if not self.marked:
            return
        first = self.starts[np.asarray(self.marked)]
        at = (first[:, None] + np.arange(self.run) * _SAMPLE_RECORD_STEP).reshape(-1)
        self.state.rows.add_at(self.joined, at, receive_time_in_publish=_device_clock(self.state))
        self.state.chunks += len(self.marked)
        self.marked = []


class _Unpacked(NamedTuple):
    """A group's chunks decompressed: joined (one bytes, each chunk's length in sizes) for a group of many small
    chunks, read as one (_group_contents); else each chunk's bytes."""

    joined: bytes | None
    sizes: list[int]
    chunks: list[bytes]


_JOIN_CHUNKS = 16  # a group of at least this many chunks is joined (a capture in real time: ~128 a group)


def _decompress_group(group: list[_ChunkBody]) -> _Unpacked:
    """The zstd chunks of group decompressed in one call (on the worker thread; no Python between chunks), and
    copied out of zstandard's buffers here, so that those are let go before the reading thread takes the group."""
    sizes = struct.pack(f"={len(group)}Q", *(c.size for c in group))
    segments = _ZSTD.multi_decompress_to_buffer([c.data for c in group], decompressed_sizes=sizes, threads=1)
    parts: list[Any] = [segments[i] for i in range(len(group))]  # BufferSegment: the buffer protocol, untyped
    if len(group) >= _JOIN_CHUNKS:
        return _Unpacked(b"".join(parts), [len(p) for p in parts], [])
    return _Unpacked(None, [], [p.tobytes() for p in parts])


def _walk_steps(state: _State, f: BinaryIO, pos: int, size: int) -> Generator[None, None, tuple[int, bool]]:
    """_walk chunk by chunk on this thread, pausing after every chunk (what a stream hands on before the next is
    read); read in small blocks, since a stream holds one chunk at a time."""
    records = _DataRecords(f, pos, size, block=64 << 10)
    for op, body in records:
        try:
            done = _record(state, op, body, in_chunk=False)
        except (struct.error, ValueError, IndexError):
            state.bad_records += 1
            done = False
        if done:
            return records.pos, True
        if op == OP_CHUNK:
            yield
    return records.pos, False


def _ends_with_magic(f: BinaryIO, size: int, end: int) -> bool:
    if size - end < len(MAGIC):
        return False
    f.seek(size - len(MAGIC))
    return f.read(len(MAGIC)) == MAGIC


class _Sink(Protocol):
    def add(self, records: npt.NDArray[np.uint8], *, receive_time_in_publish: bool = False) -> None: ...

    def add_at(self, data: bytes, at: npt.NDArray[np.int64], *, receive_time_in_publish: bool = False) -> None: ...


class _Pending:
    """A stream's sink: each chunk's samples in arrays of their own, until the stream hands them on."""

    def __init__(self) -> None:
        self.chunks: list[tuple[npt.NDArray[Any], npt.NDArray[np.int64]]] = []

    def add(self, records: npt.NDArray[np.uint8], *, receive_time_in_publish: bool = False) -> None:
        rows = _Rows(records.shape[0])
        rows.add(records, receive_time_in_publish=receive_time_in_publish)
        self.chunks.append(rows.result())

    def add_at(self, data: bytes, at: npt.NDArray[np.int64], *, receive_time_in_publish: bool = False) -> None:
        rows = _Rows(at.size)
        rows.add_at(data, at, receive_time_in_publish=receive_time_in_publish)
        self.chunks.append(rows.result())


class _Rows:
    """The samples (SAMPLE_DTYPE) and their log times (int64 ns), filled chunk by chunk in record order into
    arrays allocated once for `capacity` rows (grown only past a bound a damaged header got wrong)."""

    def __init__(self, capacity: int) -> None:
        self.n = 0
        self._allocate(capacity)

    def _allocate(self, capacity: int) -> None:
        self.samples = np.empty(capacity, dtype=layout.SAMPLE_DTYPE)
        self.host_ns = np.empty(capacity, dtype=np.int64)
        # byte views of the same memory, one row per sample: what a run's columns are copied into
        self._sample_bytes = self.samples.view(np.uint8).reshape(-1, layout.SAMPLE_BYTES)
        self._host_bytes = self.host_ns.view(np.uint8).reshape(-1, 8)

    def add(self, records: npt.NDArray[np.uint8], *, receive_time_in_publish: bool = False) -> None:
        """Copy out the payload and receive time columns of sample records (one record's bytes a row): the
        receive time is the log_time, or the publish_time of a capture on the device's clock. (Slicing the
        columns of a chunk's hundred records is 5% faster on a stream than gathering them as add_at does.)"""
        at = 8 if receive_time_in_publish else 16  # log_time sits 16 bytes before the payload, publish_time 8
        payload = _REC.size + _MSG_HEAD.size  # where the payload starts in a sample record
        stop = self.n + records.shape[0]
        if stop > self.samples.size:
            self._grow(stop)
        self._sample_bytes[self.n : stop] = records[:, payload : payload + layout.SAMPLE_BYTES]
        # after channel_id u16 and sequence u32: log_time u64, publish_time u64, then the payload
        self._host_bytes[self.n : stop] = records[:, payload - at : payload - at + 8]
        self.n = stop

    def add_at(self, data: bytes, at: npt.NDArray[np.int64], *, receive_time_in_publish: bool = False) -> None:
        """Copy out the sample records that start at offsets `at` of data, gathered straight into the rows
        (one gather for the payloads, one for the receive times): the payload, and the receive time (the
        log_time, or the publish_time of a capture on the device's clock)."""
        stop = self.n + at.size
        if stop > self.samples.size:
            self._grow(stop)
        payload = _REC.size + _MSG_HEAD.size
        time_at = payload - (8 if receive_time_in_publish else 16)
        size = len(data) - _SAMPLE_RECORD_STEP + 1  # every offset a whole record can start at
        payloads = np.ndarray((size,), dtype=_PAYLOAD_VOID, buffer=data, offset=payload, strides=(1,))
        times = np.ndarray((size,), dtype="<i8", buffer=data, offset=time_at, strides=(1,))
        # fancy indexing copies each element with one memcpy; np.take(..., out=) took 0.3 us an element
        self.samples.view(_PAYLOAD_VOID)[self.n : stop] = payloads[at]
        self.host_ns[self.n : stop] = times[at]
        self.n = stop

    def _grow(self, need: int) -> None:
        samples, host_ns = self.samples, self.host_ns
        self._allocate(max(need, samples.size * 3 // 2, 1024))
        self.samples[: self.n] = samples[: self.n]
        self.host_ns[: self.n] = host_ns[: self.n]

    def result(self) -> tuple[npt.NDArray[Any], npt.NDArray[np.int64]]:
        """The rows filled (views while the bound was close; copies where a damaged bound left much unused)."""
        if self.n < 0.9 * self.samples.size:
            return self.samples[: self.n].copy(), self.host_ns[: self.n].copy()
        return self.samples[: self.n], self.host_ns[: self.n]
