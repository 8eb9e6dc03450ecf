"""Conformance checks of the handshake, framing, receive checks and the reply cache (PROTOCOL.md 1-3, 6.2)."""

from __future__ import annotations

import statistics
import struct
import time

from hilstation.bench.conform.context import REPLY_S, Board, expect, expect_frame, expect_got
from hilstation.protocol import PARAM_SPECS, PROTOCOL_MAJOR, SCHEMA_HASH, Message, encode_payload
from hilstation.protocol.messages import (
    Ack,
    DeviceInfo,
    FrameFlag,
    Hello,
    Nack,
    NackReason,
    ParamDescribe,
    ParamDescription,
    ParamGet,
    ParamValue,
    ResultCode,
    Sample,
    Status,
    StatusRequest,
    StreamStart,
    StreamStop,
    TxnAbort,
    TxnBegin,
    TxnResult,
)
from hilstation.protocol.plausible import check_device_info

_HEADER = struct.Struct("<BBBHH")
UNKNOWN_TYPE = 0x7F  # no message has it in 1.x
BAD_LOG = bytes.fromhex("14000c0000000a414243")  # a LOG whose text length (10) runs past its 3 bytes


def body(msg_type: int, seq: int, payload: bytes = b"", *, version: int = PROTOCOL_MAJOR, flags: int = 0) -> bytes:
    """Header + payload bytes of a frame, before the CRC."""
    return _HEADER.pack(version, msg_type, flags, seq, 0) + payload


def nack_to(b: Board, frame_body: bytes) -> Nack:
    """Sends header+payload bytes in a frame with a correct CRC; the NACK that answers it (fails otherwise)."""
    seq = frame_body[3] | frame_body[4] << 8
    mark = len(b.link.frames)
    b.link.send_body(frame_body)
    got = expect_got(
        b.link.reply_to(seq, REPLY_S, since=mark),
        f"no reply to a frame of type 0x{frame_body[1]:02X} version {frame_body[0]}",
    )
    return expect_frame(got, Nack, f"a NACK was due, got {got.message!r}")[1]


def device_info(b: Board) -> str:
    info = b.hello()
    expect(info.proto_major == PROTOCOL_MAJOR, f"proto_major {info.proto_major}")
    expect(info.proto_minor >= 1, f"protocol {info.proto_major}.{info.proto_minor}: boot_id and uptime_ms are 1.1")
    expect(info.boot_id != 0, "boot_id is 0")
    expect(info.schema_hash == SCHEMA_HASH, f"schema 0x{info.schema_hash:08X}, params.toml 0x{SCHEMA_HASH:08X}")
    expect(info.param_count == len(PARAM_SPECS), f"param_count {info.param_count}, schema {len(PARAM_SPECS)}")
    implausible = check_device_info(info)  # the check every session makes (docs/device-claims.md)
    expect(implausible is None, implausible.message if implausible else "")
    later = b.hello()
    expect(later.boot_id == info.boot_id, f"boot_id changed without a reboot: {info.boot_id:#x} -> {later.boot_id:#x}")
    expect(later.uptime_ms >= info.uptime_ms, f"uptime went back: {info.uptime_ms} -> {later.uptime_ms} ms")
    return (
        f"protocol {info.proto_major}.{info.proto_minor}, boot_id 0x{info.boot_id:08X}, up {info.uptime_ms} ms, "
        f"{info.param_count} parameters, schema 0x{info.schema_hash:08X}"
    )


def hello_names_any_version(b: Board) -> str:
    for major, minor in ((2, 0), (0, 0), (1, 9)):
        got = b.ask(Hello(proto_major=major, proto_minor=minor), DeviceInfo)
        expect(got.proto_major == PROTOCOL_MAJOR, f"HELLO {major}.{minor} answered proto_major {got.proto_major}")
    return "HELLO naming 2.0, 0.0 and 1.9 (in version-1 frames): DEVICE_INFO each time"


def header_fields_ignored(b: Board) -> str:
    mark = len(b.link.frames)
    seq = b.link.send(ParamGet(param_id=1), flags=0xFF, ack_seq=0xBEEF)
    got = expect_got(
        b.link.reply_to(seq, REPLY_S, since=mark), "a request with every flag bit set and ack_seq 0xBEEF got no reply"
    )
    expect(isinstance(got.message, ParamValue), f"answered {got.message!r}")
    expect(got.header.flags == FrameFlag.REPLY, f"the reply's flags are 0x{int(got.header.flags):02X}, not REPLY")
    return "flags 0xFF and ack_seq 0xBEEF on a request: answered as usual, reply flags REPLY only"


def bad_version(b: Board) -> str:
    before = b.status().rx_bad_version
    seq = b.link.next_seq()
    nack = nack_to(b, body(0x01, seq, bytes(4), version=2))
    expect(nack.reason == NackReason.BAD_VERSION, f"reason {nack.reason}")
    expect(nack.request_type == 0x01, f"request_type {nack.request_type}, byte 1 was 1")
    want = PROTOCOL_MAJOR << 8 | b.info.proto_minor
    expect(nack.detail == want, f"detail 0x{nack.detail:04X}, not major << 8 | minor = 0x{want:04X}")
    after = b.status().rx_bad_version
    expect(after == before + 1, f"rx_bad_version {before} -> {after}")
    return f"version-2 frame: NACK BAD_VERSION, ack_seq from bytes 3-4, detail 0x{nack.detail:04X}; counted"


def unknown_type(b: Board) -> str:
    before = b.status().rx_unknown_type
    nack = nack_to(b, body(UNKNOWN_TYPE, b.link.next_seq()))
    expect(nack.reason == NackReason.UNKNOWN_TYPE and nack.request_type == UNKNOWN_TYPE, f"got {nack!r}")
    after = b.status().rx_unknown_type
    expect(after == before + 1, f"rx_unknown_type {before} -> {after}")
    return "type 0x7F: NACK UNKNOWN_TYPE; counted"


def not_a_request(b: Board) -> str:
    for msg in (Sample(), Status(), Ack()):
        nack = nack_to(b, body(msg.TYPE, b.link.next_seq(), encode_payload(msg)))
        expect(nack.reason == NackReason.NOT_A_REQUEST, f"{msg.TYPE.name}: {nack!r}")
    return "SAMPLE, STATUS and ACK sent to the board: NACK NOT_A_REQUEST"


def malformed(b: Board) -> str:
    before = b.status().rx_malformed
    nack = nack_to(b, body(0x05, b.link.next_seq(), BAD_LOG))
    expect(nack.reason == NackReason.MALFORMED, f"a LOG whose text runs past its payload: {nack!r}")
    after = b.status().rx_malformed
    expect(after == before + 1, f"rx_malformed {before} -> {after}")
    return "LOG with a text past its end: NACK MALFORMED; counted"


def damaged_frames(b: Board) -> str:
    s0 = b.status()
    seq = b.link.next_seq()
    mark = len(b.link.frames)
    b.link.send_body(body(ParamGet.TYPE, seq, struct.pack("<H", 1)), crc_xor=1)
    b.link.send_bytes(b"\x03\x01\x02\x00")  # COBS of 2 bytes: shorter than header + CRC
    b.link.send_bytes(b"\x01" * 300 + b"\x00")  # 300 bytes before a delimiter
    expect(b.link.reply_to(seq, 0.2, since=mark) is None, "a frame with a bad CRC was answered")
    s1 = b.status()  # answered: the receiver found the next frame after all three
    crc, framing, oversize = (
        s1.rx_crc_errors - s0.rx_crc_errors,
        s1.rx_framing_errors - s0.rx_framing_errors,
        s1.rx_oversize - s0.rx_oversize,
    )
    expect((crc, framing, oversize) == (1, 1, 1), f"counted crc +{crc}, framing +{framing}, oversize +{oversize}")
    expect(
        s1.nacks_sent == s0.nacks_sent, f"NACKs sent for frames that cannot be trusted: {s1.nacks_sent - s0.nacks_sent}"
    )
    return "bad CRC, short frame, 300 bytes without a delimiter: no reply, each counted once, next frame answered"


def payload_lengths(b: Board) -> str:
    b.ask(ParamGet(param_id=1), ParamValue)  # warm: the reference reply for id 1
    mark = len(b.link.frames)
    seq = b.link.next_seq()
    b.link.send_body(body(ParamGet.TYPE, seq))  # empty payload: id 0
    got = b.link.reply_to(seq, REPLY_S, since=mark)
    _, value = expect_frame(got, ParamValue, f"empty PARAM_GET: {got!r}")
    expect(
        value.param_id == 0 and value.result == ResultCode.UNKNOWN_PARAM,
        f"empty PARAM_GET read as {value!r}, not id 0",
    )
    seq = b.link.next_seq()
    longest = body(ParamGet.TYPE, seq, struct.pack("<H", 1) + b"\xa5" * 241)  # a 254-byte decoded frame
    b.link.send_body(longest)
    got = b.link.reply_to(seq, REPLY_S, since=mark)
    _, value = expect_frame(got, ParamValue, f"254-byte PARAM_GET: {got!r}")
    expect(value.param_id == 1 and value.result == ResultCode.OK, f"read as {value!r}")
    return "empty PARAM_GET reads as id 0; a 254-byte frame (241 extra payload bytes) is taken, its tail ignored"


def frames_ok_counter(b: Board) -> str:
    s0 = b.status()
    mark = len(b.link.frames)
    seqs = [b.link.next_seq() for _ in range(5)]
    b.link.send_body(body(ParamGet.TYPE, seqs[0], struct.pack("<H", 1)))  # counts
    b.link.send_body(body(Sample.TYPE, seqs[1], encode_payload(Sample())))  # counts (NOT_A_REQUEST)
    b.link.send_body(body(0x01, seqs[2], bytes(4), version=2))  # not: bad version
    b.link.send_body(body(UNKNOWN_TYPE, seqs[3]))  # not: unknown type
    b.link.send_body(body(0x05, seqs[4], BAD_LOG))  # counts (and is malformed)
    for seq in seqs:
        expect(b.link.reply_to(seq, REPLY_S, since=mark) is not None, f"no reply to frame seq {seq}")
    s1 = b.status()  # counts too: it passed the checks before its reply was made
    ok = s1.rx_frames_ok - s0.rx_frames_ok
    expect(ok == 4, f"rx_frames_ok +{ok} for 3 counted frames and the STATUS_REQUEST (4 due)")
    nacks = s1.nacks_sent - s0.nacks_sent
    expect(nacks == 4, f"nacks_sent +{nacks}, 4 NACKs were sent")
    return "rx_frames_ok counts frames past checks 1-5 (a SAMPLE and a malformed LOG too), not bad versions or types"


def every_request_replies(b: Board) -> str:
    pairs: list[tuple[Message, type[Message]]] = [
        (StreamStart(streams=0), Ack),
        (StreamStop(streams=0), Ack),
        (StatusRequest(), Status),
        (ParamDescribe(index=0), ParamDescription),
        (ParamGet(param_id=1), ParamValue),
        (TxnBegin(txn_id=0x5151), TxnResult),
        (TxnAbort(txn_id=0x5151), TxnResult),
        (Hello(proto_major=1, proto_minor=1), DeviceInfo),
    ]
    for msg, kind in pairs:
        got = b.ask_got(msg)
        expect(isinstance(got.message, kind), f"{msg.TYPE.name} answered {got.message!r}")
        expect(got.header.is_reply, f"{msg.TYPE.name}'s reply has no REPLY flag")
    return (
        "each request answered by its documented reply type (PARAM_SET, TXN_COMMIT, SAVE, LOAD_DEFAULTS, REBOOT below)"
    )


def retry_is_answered_not_redone(b: Board) -> str:
    seq = b.link.next_seq()
    first = b.ask_got(StatusRequest(), seq=seq)
    again = b.ask_got(StatusRequest(), seq=seq, flags=int(FrameFlag.RETRY))
    expect(
        encode_payload(again.message) == encode_payload(first.message),
        "a retry (same seq, type and payload) was executed again: the STATUS differs",
    )
    previous = b.link.frames[b.link.frames.index(again) - 1]  # the first reply, or a frame sent since
    want = (previous.header.seq + 1) & 0xFFFF
    expect(again.header.seq == want, f"the re-sent reply has seq {again.header.seq}, the next frame's is {want}")
    return (
        f"a retry gets the cached STATUS byte for byte, in a new frame (seq {first.header.seq} -> {again.header.seq})"
    )


def hello_empties_the_cache(b: Board) -> str:
    seq = b.link.next_seq()
    first = b.ask(StatusRequest(), Status, seq=seq)
    b.hello()
    again = b.ask(StatusRequest(), Status, seq=seq)
    expect(
        again.rx_frames_ok > first.rx_frames_ok,
        "the same STATUS_REQUEST after a HELLO was answered from the cache (same counters)",
    )
    return "after HELLO the same STATUS_REQUEST (seq, payload) is executed again: new counters"


def reply_latency(b: Board) -> str:
    times_ms: list[float] = []
    for _ in range(20):
        sent = time.monotonic()
        got = b.ask_got(ParamGet(param_id=1))
        times_ms.append((got.at_s - sent) * 1000)
    median = statistics.median(times_ms)
    expect(median <= 50.0, f"median reply time {median:.1f} ms (limit 50 ms)")
    return f"20 PARAM_GETs: median {median:.1f} ms, longest {max(times_ms):.1f} ms (limit 50 ms; host and USB included)"
