"""Runs of SAMPLE frames decoded at once give what the frame-by-frame decoder gives, errors and counts included."""

from __future__ import annotations

import random
from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hilstation.protocol import Received
from hilstation.protocol.codec import encode_payload
from hilstation.protocol.frame import FrameError, Header, encode_frame
from hilstation.protocol.messages import FrameFlag, Message, MsgType, Sample
from hilstation.protocol.sample_block import (
    MIN_BLOCK,
    SAMPLE_ENCODED_BYTES,
    SAMPLE_ROW,
    SampleBlock,
    encode_sample_frames,
)
from hilstation.protocol.stream import MessageDecoder
from tests.protocol.strategies import any_message, message_strategy

_sample_run = st.tuples(
    st.just("samples"),
    message_strategy(Sample),
    st.integers(1, 3 * MIN_BLOCK),
    st.sampled_from([0, 0, 0, int(FrameFlag.REPLY)]),
)
_piece = st.one_of(
    _sample_run,
    st.tuples(st.just("message"), any_message),
    st.tuples(st.just("garbage"), st.binary(max_size=80)),
)


def _frame(msg: Message, seq: int, flags: int = 0) -> bytes:
    return encode_frame(Header(msg_type=msg.TYPE, seq=seq, flags=FrameFlag(flags)), encode_payload(msg))


def _stream(pieces: list[tuple[object, ...]], seed: int) -> bytes:
    rng = random.Random(seed)
    out = bytearray()
    seq = 0
    for piece in pieces:
        if piece[0] == "samples":
            _, base, count, flags = piece
            assert isinstance(base, Sample) and isinstance(count, int) and isinstance(flags, int)
            for i in range(count):
                frame = bytearray(_frame(replace(base, sample_seq=(base.sample_seq + i) % 2**32), seq, flags))
                if rng.random() < 0.05:  # a damaged bit: the run's row fails and goes through the frame decoder
                    frame[rng.randrange(len(frame) - 1)] ^= 1 << rng.randrange(8)
                out += frame
                seq = (seq + 1) & 0xFFFF
        elif piece[0] == "message":
            assert isinstance(piece[1], Message)
            out += _frame(piece[1], seq)
            seq = (seq + 1) & 0xFFFF
        else:
            assert isinstance(piece[1], bytes)
            out += piece[1]
    return bytes(out)


def _flatten(items: list[Received | FrameError | SampleBlock]) -> list[object]:
    flat: list[object] = []
    for item in items:
        if isinstance(item, SampleBlock):
            assert len(item) >= 1
            flat += [("sample", Header(msg_type=MsgType.SAMPLE, seq=fs), s) for fs, s in item.samples()]
        elif isinstance(item, Received):
            flat.append(("sample" if isinstance(item.message, Sample) else "message", item.header, item.message))
        else:
            flat.append(item)
    return flat


@settings(max_examples=150, deadline=None)
@given(st.lists(_piece, max_size=12), st.integers(0, 2**32), st.booleans(), st.integers(1, 4000))
def test_blocks_give_the_same_messages_errors_and_counts(
    pieces: list[tuple[object, ...]], seed: int, mid_stream: bool, read_size: int
) -> None:
    data = _stream(pieces, seed)
    one, blocks = MessageDecoder(mid_stream=mid_stream), MessageDecoder(mid_stream=mid_stream)
    by_frame: list[Received | FrameError | SampleBlock] = []
    by_block: list[Received | FrameError | SampleBlock] = []
    for k in range(0, len(data), read_size):
        by_frame += one.feed(data[k : k + read_size])
        by_block += blocks.feed_blocks(data[k : k + read_size])
    assert _flatten(by_block) == _flatten(by_frame)
    assert blocks.stats == one.stats


def test_a_long_clean_run_is_one_block() -> None:
    frames = b"".join(
        _frame(Sample(sample_seq=i, device_time_us=10_000 * i, gyro_raw_lsb=(i, -i, 0)), i) for i in range(500)
    )
    assert len(frames) == 500 * (SAMPLE_ENCODED_BYTES + 1)
    items = MessageDecoder().feed_blocks(frames)
    assert len(items) == 1 and isinstance(items[0], SampleBlock) and len(items[0]) == 500
    assert items[0].rows["gyro_raw_lsb"][499].tolist() == [499, -499, 0]
    assert items[0].rows["device_time_us"][-1] == 4_990_000


def test_a_damaged_or_flagged_frame_splits_a_run_and_is_judged_frame_by_frame() -> None:
    frames = [bytearray(_frame(Sample(sample_seq=i), i, int(FrameFlag.REPLY) if i == 70 else 0)) for i in range(100)]
    frames[10][5] ^= 0x10  # CRC error
    frames[50][0] = 0x7F  # a COBS code past the end: framing error
    data = b"".join(frames)
    items = MessageDecoder().feed_blocks(data)
    kinds = [type(x).__name__ if not isinstance(x, SampleBlock) else f"block{len(x)}" for x in items]
    assert kinds == ["block10", "FrameError", "block39", "FrameError", "block19", "Received", "block29"]
    assert _flatten(items) == _flatten(MessageDecoder().feed(data))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(message_strategy(Sample), st.integers(0, 0xFFFF)), min_size=1, max_size=40))
def test_frames_encoded_at_once_are_the_frames_encoded_one_by_one(samples: list[tuple[Sample, int]]) -> None:
    rows = np.zeros(len(samples), dtype=SAMPLE_ROW)
    for i, (s, frame_seq) in enumerate(samples):
        rows[i] = (
            frame_seq,
            s.sample_seq,
            s.device_time_us,
            s.gyro_raw_lsb,
            s.accel_raw_lsb,
            s.temp_raw_lsb,
            s.sample_flags,
            s.param_generation,
            s.pitch_deg,
            s.roll_deg,
        )
    assert encode_sample_frames(rows) == b"".join(_frame(s, frame_seq) for s, frame_seq in samples)
