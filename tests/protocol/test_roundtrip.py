"""Property tests: every message round-trips through payload, frame and a chunked stream."""

from __future__ import annotations

import dataclasses
import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hilstation.errors import EncodeError, ProtocolError
from hilstation.protocol import (
    MAX_FRAME,
    MESSAGE_CLASSES,
    Frame,
    FrameDecoder,
    Header,
    Message,
    MessageDecoder,
    Received,
    cobs,
    decode_payload,
    encode_frame,
    encode_message,
    encode_payload,
)
from hilstation.protocol.messages import Hello, Log, Sample
from tests.protocol.strategies import any_message, headers_for, message_strategy


@given(any_message)
def test_payload_round_trip(msg: Message) -> None:
    assert decode_payload(msg.TYPE, encode_payload(msg)) == msg


@given(st.data())
def test_frame_round_trip(data: st.DataObject) -> None:
    msg = data.draw(any_message)
    header = data.draw(headers_for(msg))
    wire = encode_frame(header, encode_payload(msg))
    assert wire[-1] == 0 and 0 not in wire[:-1]
    assert len(wire) <= MAX_FRAME + 2
    (item,) = MessageDecoder().feed(wire)
    assert item == Received(header, msg)


@given(st.lists(any_message, min_size=1, max_size=8), st.data())
def test_stream_of_frames_any_chunking(msgs: list[Message], data: st.DataObject) -> None:
    wire = b"".join(encode_message(m, seq=i) for i, m in enumerate(msgs))
    cuts = sorted(data.draw(st.lists(st.integers(0, len(wire)), max_size=12)))
    pieces = [wire[a:b] for a, b in zip([0, *cuts], [*cuts, len(wire)], strict=True)]
    dec = MessageDecoder()
    got = [item for piece in pieces for item in dec.feed(piece)]
    assert [r.message for r in got if isinstance(r, Received)] == msgs
    assert dec.stats.errors == 0
    assert dec.stats.frames_ok == len(msgs)


@given(any_message, st.binary(max_size=40))
def test_extra_bytes_are_ignored(msg: Message, extra: bytes) -> None:
    assert decode_payload(msg.TYPE, encode_payload(msg) + extra) == msg


FIXED_LAYOUT = st.one_of(
    *[message_strategy(c) for c in MESSAGE_CLASSES.values() if all(f.kind != "vstr" for f in c.FIELDS)]
)


@given(FIXED_LAYOUT, st.data())
def test_short_tail_reads_as_zeros(msg: Message, data: st.DataObject) -> None:
    payload = encode_payload(msg)
    cut = data.draw(st.integers(0, len(payload)))
    short = decode_payload(msg.TYPE, payload[:cut])
    assert short == decode_payload(msg.TYPE, payload[:cut] + bytes(len(payload) - cut))
    assert decode_payload(msg.TYPE, b"") == type(msg)()  # nothing at all: every field zero


@given(st.binary(max_size=600))
def test_cobs_round_trip(data: bytes) -> None:
    enc = cobs.encode(data)
    assert 0 not in enc
    assert len(enc) <= len(data) + len(data) // 254 + 1
    assert cobs.decode(enc) == data


@settings(max_examples=300)
@given(st.binary(max_size=300))
def test_decoder_never_raises_on_garbage(data: bytes) -> None:
    dec = FrameDecoder()
    for item in dec.feed(data + b"\x00"):
        assert isinstance(item, Frame) or item.kind is not None
    assert dec.pending == 0


def test_encode_refuses_values_that_do_not_fit() -> None:
    with pytest.raises(EncodeError, match=r"Sample.gyro_raw_lsb = \(40000, 0, 0\) does not fit i16"):
        encode_payload(Sample(gyro_raw_lsb=(40000, 0, 0)))
    with pytest.raises(EncodeError, match="text: 201 bytes, at most 200"):
        encode_payload(Log(text="x" * 201))
    with pytest.raises(EncodeError, match="gyro_raw_lsb: 2 values, must be 3"):
        encode_payload(dataclasses.replace(Sample(), gyro_raw_lsb=(1, 2)))  # type: ignore[arg-type]


def test_encode_frame_refuses_oversize_payload_and_bad_header() -> None:
    with pytest.raises(ProtocolError, match="exceeds the maximum of 243"):
        encode_frame(Header(msg_type=1, seq=0), bytes(244))
    with pytest.raises(ProtocolError, match="header field out of range"):
        encode_frame(Header(msg_type=1, seq=70000), b"")


def test_unassigned_flag_bits_are_kept_not_fatal() -> None:
    wire = encode_frame(Header(msg_type=Hello.TYPE, seq=1, flags=0x81), encode_payload(Hello()))  # type: ignore[arg-type]
    (item,) = MessageDecoder().feed(wire)
    assert isinstance(item, Received)
    assert item.header.is_reply


@given(st.lists(any_message, min_size=1, max_size=6), st.data())
def test_a_decoder_started_mid_stream_counts_the_tail_as_lead_in_not_as_an_error(
    msgs: list[Message], data: st.DataObject
) -> None:
    frames = [encode_message(m, seq=i) for i, m in enumerate(msgs)]
    wire = b"".join(frames)
    # the port opens somewhere inside the first frame (0: exactly at its start), after any junk without a delimiter
    cut = data.draw(st.integers(0, len(frames[0]) - 1))
    junk = data.draw(st.binary(max_size=400).map(lambda b: b.replace(b"\x00", b"\x01")))
    stream = junk + wire[cut:] if cut else wire
    pieces = data.draw(st.lists(st.integers(0, len(stream)), max_size=8))
    edges = [0, *sorted(pieces), len(stream)]
    dec = MessageDecoder(mid_stream=True)
    got = [i for a, b in itertools.pairwise(edges) for i in dec.feed(stream[a:b])]
    whole_first = cut == 0
    assert [r.message for r in got if isinstance(r, Received)] == (msgs if whole_first else msgs[1:])
    assert dec.stats.errors == 0
    lead = 0 if whole_first else len(junk) + len(frames[0]) - cut - 1  # the delimiter is not counted
    assert dec.stats.lead_in_bytes == lead
    # the same bytes to a decoder that was listening from the start: the tail is a damaged frame (a lone
    # delimiter, when the port opened on the first frame's last byte, is idle line to either)
    strict = MessageDecoder()
    strict.feed(stream)
    assert strict.stats.errors == (1 if lead else 0) and strict.stats.lead_in_bytes == 0


def test_after_the_first_delimiter_errors_count_again() -> None:
    good = encode_message(Hello(proto_major=1), seq=1)
    bad = bytearray(good)
    bad[3] ^= 0x40  # a flipped bit inside the second frame
    dec = MessageDecoder(mid_stream=True)
    dec.feed(good[5:] + bytes(bad) + good)
    assert dec.stats.lead_in_bytes == len(good) - 6 and dec.stats.errors == 1 and dec.stats.frames_ok == 1
