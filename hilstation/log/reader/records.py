"""The walk's state, and the records it reads one at a time: channels, metadata, and the messages that are not
samples (STATUS kept as bytes; events and logs parsed, in _json_message alone).

The samples themselves never come here: the chunk walk (chunks.py, chunk_finder.py) copies them out in runs.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from hilstation.log import layout
from hilstation.log.mcap_format import MESSAGE_HEAD, Op
from hilstation.log.reader.sinks import Rows, Sink


def read_string(buf: memoryview, pos: int) -> tuple[str, int]:
    """The MCAP string (u32 length, UTF-8 bytes) at pos of a record's body, and the position after it; ValueError
    for one that runs past the body."""
    (n,) = struct.unpack_from("<I", buf, pos)
    if pos + 4 + n > len(buf):
        raise ValueError("a string runs past its record")
    return bytes(buf[pos + 4 : pos + 4 + n]).decode("utf-8", "replace"), pos + 4 + n


@dataclass
class WalkState:
    """What a pass over a capture has met so far: the channels, the metadata, the non-sample messages, what was
    skipped, and where the samples go (rows: a sink of sinks.py)."""

    channels: dict[int, str] = field(default_factory=dict)
    sample_channel: int | None = None
    rows: Sink = field(default_factory=lambda: Rows(0))  # where each complete chunk's samples go
    chunks: int = 0  # complete chunks that held samples
    json: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    status_raw: list[tuple[bytes, int]] = field(default_factory=list)  # STATUS payloads and log times, unparsed
    sample_prefix: tuple[int, bytes] = (-1, b"")  # (channel, the bytes every sample record of it starts with)
    last_run: int = 0  # the length of the last run of samples met: the guess for the next (chunk_runs)
    prefix_array: npt.NDArray[np.uint8] = field(default_factory=lambda: np.zeros(0, dtype=np.uint8))
    counts: dict[str, int] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    bad_chunks: int = 0
    bad_records: int = 0  # records whose inner lengths do not fit them (damaged bytes): skipped
    odd_samples: dict[int, int] = field(default_factory=dict)  # payload length -> sample messages not of the layout
    data_crc: int = 0  # the data end record's CRC of the data section (0: none written)
    last_chunk_bytes: int = 0  # the last chunk's uncompressed size: what bounds the message index after it


def _channel(state: WalkState, body: memoryview) -> None:
    channel_id, _schema_id = struct.unpack_from("<HH", body)
    topic, _ = read_string(body, 4)
    state.channels[channel_id] = topic
    if topic == layout.SAMPLE_TOPIC:
        state.sample_channel = channel_id


def _message(state: WalkState, body: memoryview) -> None:
    """Handle one message record that is not a sample of the layout's length."""
    if len(body) < MESSAGE_HEAD.size:
        state.odd_samples[-1] = state.odd_samples.get(-1, 0) + 1  # not even a message header
        return
    channel_id, _seq, log_time, _pub = MESSAGE_HEAD.unpack_from(body)
    topic = state.channels.get(channel_id)
    if topic is None:  # a channel no record defined: the chunk that defined it was lost (damage), counted so
        state.bad_records += 1
        return
    state.counts[topic] = state.counts.get(topic, 0) + 1
    if channel_id == state.sample_channel:
        # a sample of another length is not this layout: reading 44 bytes from it would take the next record's
        size = len(body) - MESSAGE_HEAD.size
        state.odd_samples[size] = state.odd_samples.get(size, 0) + 1
        return
    if topic == layout.STATUS_TOPIC:
        # one a second of the run (3,600 an hour): kept as bytes and parsed only if asked for (JsonRecords)
        state.status_raw.append((bytes(body[MESSAGE_HEAD.size :]), log_time))
        return
    if topic in (layout.EVENT_TOPIC, layout.LOG_TOPIC):
        _json_message(state, topic, bytes(body[MESSAGE_HEAD.size :]), log_time)


def _json_message(state: WalkState, topic: str, payload: bytes, log_time: int) -> None:
    """An event or log message (a JSON object) kept in state.json[topic]; a payload that is not one is left out."""
    try:
        record = json.loads(payload)
    except (ValueError, RecursionError):
        return
    if isinstance(record, dict):
        record.setdefault("host_time_ns", log_time)  # files written before every JSON message carried it
        state.json.setdefault(topic, []).append(record)


def content_record(state: WalkState, op: int, body: memoryview) -> None:
    """Handle one record that may sit inside a chunk and is not a run of samples (a channel, a message, a
    metadata record; any other is ignored here). Raises struct.error or ValueError for a record whose inner
    lengths do not fit it."""
    if op == Op.CHANNEL:
        _channel(state, body)
    elif op == Op.MESSAGE:
        _message(state, body)
    elif op == Op.METADATA:
        _metadata(state, body)


def _metadata(state: WalkState, body: memoryview) -> None:
    name, p = read_string(body, 0)
    (map_len,) = struct.unpack_from("<I", body, p)
    p += 4
    stop = p + map_len
    values: dict[str, str] = {}
    while p < stop:
        key, p = read_string(body, p)
        value, p = read_string(body, p)
        values[key] = value
    state.metadata[name] = values


def device_clock(state: WalkState) -> bool:
    """A capture on the device's clock keeps each sample's receive time in publish_time (docs/log-format.md)."""
    return state.metadata.get(layout.META_CAPTURE, {}).get("log_time") == "device"
