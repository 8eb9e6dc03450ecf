"""load_capture, a whole capture into numpy, and verify_capture, every chunk checked and no sample kept: one
pass of the walk each, through the threaded unpacker."""

from __future__ import annotations

import os
from pathlib import Path
from typing import BinaryIO

from hilstation.log import layout
from hilstation.log.capture_events import parse_events
from hilstation.log.reader.capture import Capture, CaptureFormatError, Damage, JsonRecords
from hilstation.log.reader.file import data_start, open_capture, sample_bound, summary_message_count
from hilstation.log.reader.records import WalkState
from hilstation.log.reader.sinks import Counted, Rows
from hilstation.log.reader.verdict import damage_of, verdict, with_unread
from hilstation.log.reader.walk import walk


def load_capture(path: Path | str, *, data_crc: bool = False) -> Capture:
    """Load a hilstation capture. Raises CaptureFormatError for anything else. Every chunk is checked against
    its CRC; with data_crc the data section against the data end record's too (its metadata: a few ms an hour),
    what the commands ask for before they use the file's scales. What was skipped is in damage.

    The file is read record by record and each chunk's samples are copied out as it is decompressed: memory
    holds the samples (52 bytes each with their receive time) and the few groups of chunks being decompressed
    (Unpacker), not the file or its decompressed chunks."""
    path = Path(path)
    try:
        with open_capture(path) as f:
            return _load(path, f, os.fstat(f.fileno()).st_size, data_crc=data_crc)
    except OSError as exc:
        raise CaptureFormatError(f"cannot read {path}: {exc.strerror}") from exc


def _load(path: Path, f: BinaryIO, size: int, *, data_crc: bool) -> Capture:
    pos = data_start(path, f)
    counted = summary_message_count(f, size)
    rows = Rows(sample_bound(f, pos, size) if counted is None else counted)
    state = WalkState(rows=rows)
    end, ended = walk(state, f, pos, size)
    samples, host_ns = rows.result()
    truncated = verdict(path, state, f, size, (end, ended), samples.size)
    damage = damage_of(state, f, size, (end, ended), int(samples.size), data_crc=data_crc)
    damage = with_unread(damage, state, counted if ended else None, int(samples.size))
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


def verify_capture(path: Path | str) -> Damage:
    """Every chunk of the capture decompressed and checked against its CRC, every record walked, as load_capture
    does, without keeping a sample (memory: the groups of chunks in flight). What `info` checks a file with."""
    path = Path(path)
    try:
        with open_capture(path) as f:
            size = os.fstat(f.fileno()).st_size
            sink = Counted()
            state = WalkState(rows=sink)
            end, ended = walk(state, f, data_start(path, f), size)
            return damage_of(state, f, size, (end, ended), sink.n, data_crc=True)
    except OSError as exc:
        raise CaptureFormatError(f"cannot read {path}: {exc.strerror}") from exc
