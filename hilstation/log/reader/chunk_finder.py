"""Finding the samples of a chunk without a Python step per record, by the shape a capture writes: runs of
samples of one length between STATUS messages, and in real time a chunk a second (the last run's number of
samples, then the STATUS that ends it). A guess is always checked in one vector comparison before anything is
kept; where it cannot be made or was wrong, the exact walk (chunks.chunk_records) reads the chunk."""

from __future__ import annotations

import struct

import numpy as np
import numpy.typing as npt

from hilstation.log import layout
from hilstation.log.mcap_format import MESSAGE_HEAD, RECORD_HEAD, Op
from hilstation.log.reader.records import WalkState, content_record, device_clock
from hilstation.log.reader.sample_record import PREFIX_BYTES, PREFIX_VOID, SAMPLE_RECORD_LEN, SAMPLE_RECORD_STEP


def sample_run(data: npt.NDArray[np.uint8], pos: int, end: int, prefix: npt.NDArray[np.uint8]) -> int:
    """How many sample records follow one another from pos (the one at pos is one): they all have the same
    length, so a run is found with a few vector comparisons instead of a Python step per record."""
    run, look = 0, 128  # a capture writes a STATUS among every 100 samples
    while True:
        n = min(look, (end - pos) // SAMPLE_RECORD_STEP)
        if n == 0:
            return run
        records = data[pos : pos + n * SAMPLE_RECORD_STEP].reshape(n, SAMPLE_RECORD_STEP)
        same = (records[:, :PREFIX_BYTES] == prefix).all(axis=1)
        if not same.all():
            return run + int(np.argmin(same))
        run, pos, look = run + n, pos + n * SAMPLE_RECORD_STEP, min(look * 4, 1 << 16)


def chunk_runs(state: WalkState, data: bytes) -> npt.NDArray[np.uint8] | None:
    """A chunk's records walked by guessing: a capture writes its samples in runs of the same length between
    STATUS records, so a run is taken to be as long as the last one when the record at its last place is a
    sample and the one after it is not, and every guessed run is then checked in one vectorised comparison.
    Returns what chunk_records returns, or None where the guess cannot be made or was wrong (a record opening a
    channel inside the chunk, a guessed run with another record in it): the exact walk then reads the chunk.
    The other records are handled only after the check, so a wrong guess leaves no trace."""
    channel = state.sample_channel
    if channel is None:
        return None
    if state.sample_prefix[0] != channel:
        state.sample_prefix = (channel, RECORD_HEAD.pack(Op.MESSAGE, SAMPLE_RECORD_LEN) + struct.pack("<H", channel))
        state.prefix_array = np.frombuffer(state.sample_prefix[1], dtype=np.uint8)
    prefix = state.sample_prefix[1]
    step = SAMPLE_RECORD_STEP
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
                run = sample_run(np.frombuffer(data, dtype=np.uint8), pos, end, state.prefix_array)
            runs.append((pos, run))
            pos += run * step
            last = run
            continue
        op, length = RECORD_HEAD.unpack_from(data, pos)
        if pos + 9 + length > end:
            break
        if op == Op.CHANNEL:
            return None
        others.append((pos, op, length))
        pos += 9 + length
    records = run_records(data, runs)
    if guessed and not (records[:, :PREFIX_BYTES] == state.prefix_array).all():
        return None
    state.last_run = last
    view = memoryview(data)
    for p, op, length in others:
        try:
            content_record(state, op, view[p + 9 : p + 9 + length])
        except (struct.error, ValueError, IndexError):
            state.bad_records += 1
    return records


def run_records(data: bytes, runs: list[tuple[int, int]]) -> npt.NDArray[np.uint8]:
    """Every sample record of the runs ((first record's offset, count)) as a row of its bytes, (records,
    SAMPLE_RECORD_STEP): a view of one run, a copy of a few, one gather of many (a capture writes a STATUS
    among every 100 samples: a chunk of a capture at speed=max holds 30 runs and more)."""
    if len(runs) <= _FEW_RUNS:
        array = np.frombuffer(data, dtype=np.uint8)
        blocks = [array[p : p + n * SAMPLE_RECORD_STEP].reshape(n, SAMPLE_RECORD_STEP) for p, n in runs]
        if len(blocks) <= 1:
            return blocks[0] if blocks else np.empty((0, SAMPLE_RECORD_STEP), dtype=np.uint8)
        return np.concatenate(blocks)
    first = np.fromiter((p for p, _ in runs), dtype=np.int64, count=len(runs))
    counts = np.fromiter((n for _, n in runs), dtype=np.int64, count=len(runs))
    within = np.arange(int(counts.sum()), dtype=np.int64) - np.repeat(np.cumsum(counts) - counts, counts)
    at = np.repeat(first, counts) + within * SAMPLE_RECORD_STEP
    # every record-long window of the chunk as one element (a view, no copy): taking elements copies each
    # record with one memcpy, where rows of a 2-D byte view are copied byte by byte
    step = np.dtype((np.void, SAMPLE_RECORD_STEP))
    windows = np.ndarray((len(data) - SAMPLE_RECORD_STEP + 1,), dtype=step, buffer=data, strides=(1,))
    return np.asarray(windows[at].view(np.uint8).reshape(-1, SAMPLE_RECORD_STEP), dtype=np.uint8)


_FEW_RUNS = 4  # up to this many runs a chunk's records are sliced and joined, beyond it gathered


class Seconds:
    """The chunks of a group that are one second of a capture in real time: a run of state.last_run samples,
    then one STATUS message that ends the chunk, every record of the run checked to be a sample (one vector
    comparison for the group). take(i) keeps chunk i's STATUS and marks its samples; flush() copies the marked
    samples out in one gather."""

    def __init__(self, state: WalkState, joined: bytes, starts: npt.NDArray[np.int64], ends: npt.NDArray[np.int64]):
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
        data, run, step = self.joined, self.run, SAMPLE_RECORD_STEP
        at = self.starts + run * step  # where each chunk's STATUS would start
        room = np.flatnonzero(self.ends - at >= RECORD_HEAD.size + MESSAGE_HEAD.size)
        if room.size == 0:
            return
        a = at[room]
        # unaligned views of the joined chunks, one element at every byte: gathered at the records' offsets
        op = np.frombuffer(data, dtype=np.uint8)[a]
        length = np.ndarray((len(data) - 7,), dtype="<i8", buffer=data, strides=(1,))[a + 1]
        channel = np.ndarray((len(data) - 1,), dtype="<u2", buffer=data, strides=(1,))[a + RECORD_HEAD.size]
        status = (
            (op == Op.MESSAGE)
            & (length >= MESSAGE_HEAD.size)
            & (a + RECORD_HEAD.size + length == self.ends[room])
            & (channel == status_channel)
        )
        room, a = room[status], a[status]
        if room.size == 0:
            return
        heads = np.ndarray((len(data) - PREFIX_BYTES + 1,), dtype=PREFIX_VOID, buffer=data, strides=(1,))
        samples = (
            heads[self.starts[room][:, None] + np.arange(run) * step] == self.state.prefix_array.view(PREFIX_VOID)[0]
        )
        whole = samples.all(axis=1)
        self.fit[room[whole]] = True
        times = np.ndarray((len(data) - 7,), dtype="<i8", buffer=data, strides=(1,))
        self.log_ns[room[whole]] = times[a[whole] + RECORD_HEAD.size + 6]  # after channel_id u16 and sequence u32

    def take(self, i: int) -> bool:
        if not self.fit[i]:
            return False
        state, end = self.state, int(self.ends[i])
        status_at = int(self.starts[i]) + self.run * SAMPLE_RECORD_STEP + RECORD_HEAD.size + MESSAGE_HEAD.size
        # counted and kept as records._message keeps a STATUS
        state.counts[layout.STATUS_TOPIC] = state.counts.get(layout.STATUS_TOPIC, 0) + 1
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
        at = (first[:, None] + np.arange(self.run) * SAMPLE_RECORD_STEP).reshape(-1)
        self.state.rows.add_at(self.joined, at, receive_time_in_publish=device_clock(self.state))
        self.state.chunks += len(self.marked)
        self.marked = []
