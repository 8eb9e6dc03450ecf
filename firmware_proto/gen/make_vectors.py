#!/usr/bin/env python3
"""Write the shared test vectors (firmware_proto/vectors/*.json) and PROTOCOL.md's worked examples.

The vectors pin the wire format: the Python tests and the C test program both check every one, byte for
byte, in both directions. Anchors that do not come from our own codec: the CRC-32 check value and the
COBS examples of Cheshire and Baker's paper / the common reference set. Run after changing
messages.toml (then review the diff: a changed vector is a changed wire format).

Usage: python firmware_proto/gen/make_vectors.py [--check]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import struct
import sys
from dataclasses import fields as dc_fields
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from hilstation.protocol import (
    NO_FLAGS,
    PARAM_SPECS,
    SCHEMA_HASH,
    FrameDecoder,
    FrameError,
    Header,
    cobs,
    encode_frame,
    encode_payload,
    staged_crc,
)
from hilstation.protocol.crc import crc32
from hilstation.protocol.messages import (
    Ack,
    DeviceInfo,
    FrameFlag,
    Hello,
    LoadDefaults,
    Log,
    Message,
    MsgType,
    Nack,
    ParamDescribe,
    ParamDescription,
    ParamGet,
    ParamSet,
    ParamSetResult,
    ParamType,
    ParamValue,
    Reboot,
    Sample,
    Save,
    SaveResult,
    Status,
    StatusRequest,
    StreamStart,
    StreamStop,
    TxnAbort,
    TxnBegin,
    TxnCommit,
    TxnResult,
)

VECTORS = ROOT / "firmware_proto" / "vectors"
REPLY = FrameFlag.REPLY


def f32(x: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", x))[0])


def f32_bits(x: float) -> int:
    return int(struct.unpack("<I", struct.pack("<f", x))[0])


def field_json(msg: Message) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for spec in type(msg).FIELDS:
        value = getattr(msg, spec.name)
        if spec.kind == "bytes":
            out[spec.name] = value.hex()
        elif isinstance(value, tuple):
            out[spec.name] = list(value)
        else:
            out[spec.name] = value
    return out


def header_json(h: Header) -> dict[str, int]:
    return {"version": h.version, "msg_type": h.msg_type, "flags": int(h.flags), "seq": h.seq, "ack_seq": h.ack_seq}


def message_vectors() -> list[dict[str, Any]]:
    uid = bytes.fromhex("1a2b3c4d00000000f00d0000c0ffee01")
    sample = Sample(
        sample_seq=360000,
        device_time_us=3_600_000_000,
        gyro_raw_lsb=(3, -1, 0),
        accel_raw_lsb=(-2, 5, 256),
        temp_raw_lsb=-13200,
        sample_flags=0,
        param_generation=1,
        pitch_deg=f32(0.1610),
        roll_deg=f32(-0.0473),
    )
    cases: list[tuple[str, Message, int, int, FrameFlag]] = [
        ("hello", Hello(proto_major=1, proto_minor=1), 1, 0, NO_FLAGS),
        (
            "device_info",
            DeviceInfo(
                proto_major=1,
                proto_minor=1,
                fw_major=0,
                fw_minor=1,
                fw_patch=0,
                device_uid=uid,
                gyro_part=1,
                accel_part=2,
                gyro_chip_id=0x69,
                accel_chip_id=0xE5,
                sample_period_us=10000,
                schema_hash=SCHEMA_HASH,
                capabilities=0x3F,
                param_count=len(PARAM_SPECS),
                tx_buffer_bytes=2048,
                gyro_lsb_per_dps=14.375,
                accel_lsb_per_g=256.0,
                temp_lsb_per_degc=280.0,
                temp_offset_degc=f32(35.0 + 13200.0 / 280.0),
                board_name="mbed-LPC1768",
                fw_build=0x2DE10792,
                boot_id=0x8E3A51C7,
                uptime_ms=12_345,
            ),
            0,
            1,
            REPLY,
        ),
        ("ack_stream_start", Ack(request_type=MsgType.STREAM_START, result=0, detail=3), 2, 2, REPLY),
        ("nack_bad_version", Nack(reason=2, request_type=0x01, detail=0x0100), 3, 7, REPLY),
        ("log_boot", Log(level=20, device_time_ms=12, text="hilstation fw 0.1.0 boot, slot A"), 4, 0, NO_FLAGS),
        ("log_empty", Log(level=30, device_time_ms=0, text=""), 5, 0, NO_FLAGS),
        ("stream_start", StreamStart(streams=3), 2, 0, NO_FLAGS),
        ("stream_stop", StreamStop(streams=1), 3, 0, NO_FLAGS),
        ("status_request", StatusRequest(), 4, 0, NO_FLAGS),
        ("sample_typical", sample, 100, 0, NO_FLAGS),
        (
            "sample_extremes",
            Sample(
                sample_seq=0xFFFFFFFF,
                device_time_us=0xFFFFFFFFFFFFFFFF,
                gyro_raw_lsb=(-32768, 32767, -1),
                accel_raw_lsb=(-4096, 4095, 0),
                temp_raw_lsb=32767,
                sample_flags=0x3F,
                param_generation=0xFFFF,
                pitch_deg=f32(-90.0),
                roll_deg=f32(179.99),
            ),
            0xFFFF,
            0,
            NO_FLAGS,
        ),
        ("sample_all_zero", Sample(), 0, 0, NO_FLAGS),
        (
            "status",
            Status(
                uptime_ms=3_600_123,
                samples_produced=360012,
                samples_dropped=7,
                frames_dropped=1,
                rx_frames_ok=42,
                rx_crc_errors=2,
                rx_framing_errors=1,
                rx_oversize=0,
                rx_bad_version=0,
                rx_unknown_type=1,
                nacks_sent=2,
                tx_highwater_bytes=1536,
                param_generation=3,
                status_flags=0x03,
                flash_slot=1,
                rx_malformed=0,
            ),
            361,
            0,
            NO_FLAGS,
        ),
        ("param_describe", ParamDescribe(index=0), 6, 0, NO_FLAGS),
        (
            "param_description_cf_b",
            ParamDescription(
                index=0,
                result=0,
                param_type=ParamType.F32,
                param_id=1,
                param_flags=1,
                min_bits=f32_bits(0.0),
                max_bits=f32_bits(0.9999),
                default_bits=f32_bits(0.985),
                name="cf_b",
                unit="1",
            ),
            7,
            6,
            REPLY,
        ),
        ("param_get", ParamGet(param_id=1), 8, 0, NO_FLAGS),
        (
            "param_value",
            ParamValue(param_id=1, result=0, param_type=ParamType.F32, value_bits=f32_bits(0.985), generation=0),
            9,
            8,
            REPLY,
        ),
        ("param_set", ParamSet(param_id=2, param_type=ParamType.U32, value_bits=7), 10, 0, NO_FLAGS),
        ("param_set_retry", ParamSet(param_id=2, param_type=ParamType.U32, value_bits=7), 10, 0, FrameFlag.RETRY),
        (
            "param_set_result_out_of_range",
            ParamSetResult(param_id=2, result=1, param_type=ParamType.U32, value_bits=5, generation=4, staged=0),
            11,
            10,
            REPLY,
        ),
        ("txn_begin", TxnBegin(txn_id=0x1234), 12, 0, NO_FLAGS),
        ("txn_commit", TxnCommit(txn_id=0x1234, staged_crc=0xDEADBEEF), 13, 0, NO_FLAGS),
        ("txn_abort", TxnAbort(txn_id=0x1234), 14, 0, NO_FLAGS),
        (
            "txn_result",
            TxnResult(
                txn_id=0x1234,
                request_type=MsgType.TXN_COMMIT,
                result=0,
                staged_count=5,
                generation=5,
                staged_crc=0xDEADBEEF,
            ),
            15,
            13,
            REPLY,
        ),
        ("save", Save(), 16, 0, NO_FLAGS),
        (
            "save_result",
            SaveResult(result=0, slot=1, generation=5, save_counter=9, image_crc=0x0BADF00D),
            17,
            16,
            REPLY,
        ),
        ("load_defaults", LoadDefaults(), 18, 0, NO_FLAGS),
        ("reboot", Reboot(magic=0x424F4F54), 19, 0, NO_FLAGS),
    ]
    out = []
    for name, msg, seq, ack, flags in cases:
        header = Header(msg_type=msg.TYPE, seq=seq, ack_seq=ack, flags=flags)
        payload = encode_payload(msg)
        out.append(
            {
                "name": name,
                "direction": "both",
                "message": msg.TYPE.name,
                "header": header_json(header),
                "fields": field_json(msg),
                "payload": payload.hex(),
                "wire": encode_frame(header, payload).hex(),
            }
        )
    # Decode-only vectors: the compatibility rules of PROTOCOL.md 2.1.
    short = encode_payload(sample)[:20]
    out.append(
        decode_only(
            "sample_short_tail_zero_filled",
            MsgType.SAMPLE,
            short,
            Sample(
                sample_seq=sample.sample_seq,
                device_time_us=sample.device_time_us,
                gyro_raw_lsb=sample.gyro_raw_lsb,
                accel_raw_lsb=(sample.accel_raw_lsb[0], 0, 0),
            ),
        )
    )
    longer = encode_payload(sample) + bytes.fromhex("0102030400")
    out.append(decode_only("sample_extra_bytes_ignored", MsgType.SAMPLE, longer, sample))
    out.append(decode_only("hello_empty_payload", MsgType.HELLO, b"", Hello()))
    # a 1.0 device's DEVICE_INFO (80 bytes) read by a 1.1 host: no boot identity, no uptime (PROTOCOL.md 2.3)
    info = next(m for name, m, *_ in cases if name == "device_info")
    assert isinstance(info, DeviceInfo)
    old_info = dataclasses.replace(info, proto_minor=0, boot_id=0, uptime_ms=0)
    out.append(decode_only("device_info_from_1_0", MsgType.DEVICE_INFO, encode_payload(old_info)[:80], old_info))
    out.append(
        decode_only("log_missing_text", MsgType.LOG, bytes.fromhex("14000c000000"), Log(level=20, device_time_ms=12))
    )
    out.append(malformed("log_text_past_end", MsgType.LOG, bytes.fromhex("14000c0000000a414243")))
    out.append(malformed("log_text_over_max", MsgType.LOG, bytes.fromhex("14000c000000c9") + b"A" * 201))
    return out


def decode_only(name: str, mtype: MsgType, payload: bytes, expected: Message) -> dict[str, Any]:
    return {
        "name": name,
        "direction": "decode",
        "message": mtype.name,
        "payload": payload.hex(),
        "fields": field_json(expected),
    }


def malformed(name: str, mtype: MsgType, payload: bytes) -> dict[str, Any]:
    return {"name": name, "direction": "malformed", "message": mtype.name, "payload": payload.hex()}


def frame(msg: Message, seq: int, ack: int = 0, flags: FrameFlag = NO_FLAGS, version: int = 1) -> bytes:
    return encode_frame(
        Header(msg_type=msg.TYPE, seq=seq, ack_seq=ack, flags=flags, version=version), encode_payload(msg)
    )


def raw_frame(body: bytes) -> bytes:
    """A frame with a correct CRC around arbitrary header + payload bytes."""
    return cobs.encode(body + struct.pack("<I", crc32(body))) + b"\x00"


# counters the vectors leave out: bytes_in, and lead_in_bytes of a host decoder opened mid-stream (the C side
# listens from boot and has no such mode)
HOST_ONLY_STATS = ("bytes_in", "lead_in_bytes")


def stream_vectors() -> list[dict[str, Any]]:
    hello = frame(Hello(proto_major=1), seq=1)
    get = frame(ParamGet(param_id=3), seq=2)
    sample = frame(Sample(sample_seq=7, gyro_raw_lsb=(1, 0, -1), accel_raw_lsb=(0, 0, 256)), seq=9)
    max_log = encode_payload(Log(level=20, device_time_ms=1, text="x" * 200)) + bytes(range(1, 37))
    max_frame = encode_frame(Header(msg_type=MsgType.LOG, seq=5), max_log)
    assert len(cobs.decode(max_frame[:-1])) == 254
    bad_crc = bytearray(get)
    bad_crc[-3] ^= 0x01  # inside the CRC bytes (COBS keeps them non-zero here)
    assert 0 not in bad_crc[:-1]
    cases: list[tuple[str, list[bytes]]] = [
        ("single_frame", [hello]),
        ("split_byte_by_byte", [bytes([b]) for b in sample]),
        ("two_frames_odd_split", [hello + get[:5], get[5:9], get[9:]]),
        ("garbage_then_delimiter_then_frame", [bytes.fromhex("deadbeef00") + hello]),
        ("garbage_glued_to_frame_loses_it", [bytes.fromhex("7733") + hello, get]),
        ("corrupted_crc_then_good", [bytes(bad_crc), get]),
        ("truncated_frame_then_good", [hello[:6] + b"\x00", get]),
        ("truncated_at_end_pending", [get, hello[:6]]),
        ("unknown_major_version", [frame(Hello(proto_major=2), seq=1, version=2), get]),
        ("unknown_message_type", [raw_frame(bytes([1, 0x7F, 0, 3, 0, 0, 0]) + b"\x01\x02"), get]),
        ("maximum_length_frame", [max_frame]),
        ("oversize_run_then_good", [bytes([0x55]) * 300 + b"\x00", get]),
        ("decoded_255_bytes_is_oversize", [raw_frame(bytes([1, 0x05, 0, 0, 0, 0, 0]) + b"\x11" * 244), get]),
        ("idle_delimiters", [b"\x00\x00\x00", get, b"\x00\x00"]),
        ("runt_frame", [cobs.encode(b"\x01\x18\x00\x00\x00") + b"\x00", get]),
        ("payload_with_zeros", [frame(Sample(), seq=0), frame(StatusRequest(), seq=0)]),
        ("reply_frames", [frame(Ack(request_type=0x10, result=0, detail=3), seq=4, ack=2, flags=REPLY)]),
    ]
    out = []
    for name, chunks in cases:
        dec = FrameDecoder()
        events: list[dict[str, Any]] = []
        for chunk in chunks:
            for item in dec.feed(chunk):
                if isinstance(item, FrameError):
                    ev: dict[str, Any] = {"error": item.kind.value}
                    if item.header is not None:
                        ev["header"] = header_json(item.header)
                    events.append(ev)
                else:
                    events.append({"frame": {"header": header_json(item.header), "payload": item.payload.hex()}})
        stats = dec.stats
        out.append(
            {
                "name": name,
                "chunks": [c.hex() for c in chunks],
                "events": events,
                "pending_bytes": dec.pending,
                "stats": {f.name: getattr(stats, f.name) for f in dc_fields(stats) if f.name not in HOST_ONLY_STATS},
            }
        )
    return out


def cobs_vectors() -> list[dict[str, str]]:
    cases = [
        ("empty", b""),
        ("one_zero", b"\x00"),
        ("two_zeros", b"\x00\x00"),
        ("zero_between", bytes.fromhex("11220033")),
        ("no_zero", bytes.fromhex("11223344")),
        ("trailing_zeros", bytes.fromhex("11000000")),
        ("254_nonzero", bytes(range(1, 255))),
        ("zero_then_254_nonzero", b"\x00" + bytes(range(1, 255))),
        ("255_nonzero", bytes(range(1, 256))),
        ("254_nonzero_then_zero", bytes(range(2, 256)) + b"\x00"),
        ("253_nonzero_then_zero_then_one", bytes(range(3, 256)) + b"\x00\x01"),
    ]
    # The reference encodings (Cheshire and Baker; the usual published example set).
    reference = {
        "empty": "01",
        "one_zero": "0101",
        "two_zeros": "010101",
        "zero_between": "0311220233",
        "no_zero": "0511223344",
        "trailing_zeros": "0211010101",
        "254_nonzero": "ff" + bytes(range(1, 255)).hex(),
        "zero_then_254_nonzero": "01ff" + bytes(range(1, 255)).hex(),
        "255_nonzero": "ff" + bytes(range(1, 255)).hex() + "02ff",
        "254_nonzero_then_zero": "ff" + bytes(range(2, 256)).hex() + "0101",
    }
    out = []
    for name, data in cases:
        enc = cobs.encode(data)
        if name in reference and reference[name] != enc.hex():
            raise SystemExit(f"COBS encoder disagrees with the reference for {name}")
        out.append({"name": name, "decoded": data.hex(), "encoded": enc.hex()})
    return out


def crc_vectors() -> list[dict[str, Any]]:
    cases = [
        ("check", b"123456789"),
        ("empty", b""),
        ("zero", b"\x00"),
        ("ff4", b"\xff" * 4),
        ("hello_body", bytes.fromhex("01010001000000010000")),
    ]
    out = [{"name": n, "data": d.hex(), "crc": crc32(d)} for n, d in cases]
    assert out[0]["crc"] == 0xCBF43926
    return out


def params_vectors() -> dict[str, Any]:
    staged_cases = [
        {},
        {1: (ParamType.F32, f32_bits(0.99))},
        {2: (ParamType.U32, 7), 1: (ParamType.F32, f32_bits(0.985)), 6: (ParamType.F32, f32_bits(-0.0042))},
    ]
    return {
        "schema_hash": SCHEMA_HASH,
        "params": [
            {
                "id": s.id,
                "name": s.name,
                "type": int(s.type),
                "unit": s.unit,
                "flags": int(s.flags),
                "min_bits": s.min_bits,
                "max_bits": s.max_bits,
                "default_bits": s.default_bits,
            }
            for s in PARAM_SPECS
        ],
        "staged": [
            {"entries": [[pid, int(t), b] for pid, (t, b) in sorted(c.items())], "crc": staged_crc(c)}
            for c in staged_cases
        ],
        "range_checks": [
            {"id": 1, "bits": f32_bits(0.5), "in_range": True},
            {"id": 1, "bits": f32_bits(0.9999), "in_range": True},
            {"id": 1, "bits": f32_bits(1.0), "in_range": False},
            {"id": 1, "bits": f32_bits(-0.0), "in_range": True},
            {"id": 1, "bits": f32_bits(-1e-9), "in_range": False},
            {"id": 1, "bits": 0x7FC00000, "in_range": False},
            {"id": 6, "bits": f32_bits(-100.0), "in_range": True},
            {"id": 6, "bits": f32_bits(-100.01), "in_range": False},
            {"id": 6, "bits": 0xFF800000, "in_range": False},
            {"id": 2, "bits": 0, "in_range": False},
            {"id": 2, "bits": 31, "in_range": True},
            {"id": 2, "bits": 32, "in_range": False},
            {"id": 2, "bits": 0xFFFFFFFF, "in_range": False},
        ],
    }


def examples_markdown(messages: list[dict[str, Any]]) -> str:
    wanted = [
        "hello",
        "device_info",
        "sample_typical",
        "param_set",
        "param_set_result_out_of_range",
        "txn_commit",
        "log_boot",
    ]
    by_name = {v["name"]: v for v in messages}
    out = []
    for name in wanted:
        v = by_name[name]
        h = v["header"]
        payload = bytes.fromhex(v["payload"])
        body = bytes([h["version"], h["msg_type"], h["flags"]]) + struct.pack("<HH", h["seq"], h["ack_seq"])
        crc = crc32(body + payload)
        out.append(f"**{name}** ({v['message']}, seq {h['seq']}, ack_seq {h['ack_seq']}, flags {h['flags']}):")
        out.append("")
        out.append("```")
        out.append("fields:  " + json.dumps(v["fields"]))
        out.append("header:  " + body.hex(" "))
        out.append("payload: " + (payload.hex(" ") or "(empty)"))
        out.append(f"crc32:   {struct.pack('<I', crc).hex(' ')}   (0x{crc:08X})")
        out.append("wire:    " + bytes.fromhex(v["wire"]).hex(" "))
        out.append("```")
        out.append("")
    return "\n".join(out)


def outputs() -> dict[Path, str]:
    messages = message_vectors()
    files = {
        VECTORS / "messages.json": messages,
        VECTORS / "streams.json": stream_vectors(),
        VECTORS / "cobs.json": cobs_vectors(),
        VECTORS / "crc32.json": crc_vectors(),
        VECTORS / "params.json": params_vectors(),
    }
    result = {path: json.dumps(data, indent=1) + "\n" for path, data in files.items()}
    md_path = ROOT / "firmware_proto" / "PROTOCOL.md"
    md = md_path.read_text()
    begin, end = "<!-- BEGIN GENERATED examples -->", "<!-- END GENERATED examples -->"
    head, rest = md.split(begin, 1)
    _, tail = rest.split(end, 1)
    result[md_path] = head + begin + "\n" + examples_markdown(messages) + end + tail
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if any vector is stale")
    args = parser.parse_args()
    VECTORS.mkdir(exist_ok=True)
    stale = []
    for path, text in outputs().items():
        if (path.read_text() if path.exists() else None) != text:
            stale.append(path.relative_to(ROOT))
            if not args.check:
                path.write_text(text)
    if args.check and stale:
        print("stale vectors (run python firmware_proto/gen/make_vectors.py):", *stale, sep="\n  ", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
