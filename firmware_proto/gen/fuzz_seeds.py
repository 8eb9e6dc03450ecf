#!/usr/bin/env python3
"""Write the seed inputs of the libFuzzer corpus (firmware_proto/fuzz/corpus/TARGET/seed-*).

fuzz_frame: every wire frame of vectors/messages.json and every stream of vectors/streams.json.
fuzz_fw_rx: an options byte (fuzz/fuzz_fw_rx.c) and then host sessions made with hilstation.protocol: the
handshake, every request type, a transaction, SAVE, REBOOT, retries, garbage between frames.

The rest of the corpus is what campaigns found, minimised (make fuzz-merge). Run from the repository, with
the project's Python: python firmware_proto/gen/fuzz_seeds.py [--check]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

PROTO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(PROTO.parent))

from hilstation.protocol import PARAMS_BY_NAME, encode_message, staged_crc, to_bits
from hilstation.protocol.frame import encode_frame_fields
from hilstation.protocol.messages import (
    FrameFlag,
    Hello,
    LoadDefaults,
    Message,
    MsgType,
    ParamDescribe,
    ParamGet,
    ParamSet,
    Reboot,
    Save,
    StatusRequest,
    StreamStart,
    StreamStop,
    TxnAbort,
    TxnBegin,
    TxnCommit,
)

CORPUS = PROTO / "fuzz" / "corpus"
REBOOT_MAGIC = 0x424F4F54


def frame_seeds() -> dict[str, bytes]:
    seeds = {}
    for v in json.loads((PROTO / "vectors" / "messages.json").read_text()):
        if "wire" in v:
            seeds[f"msg-{v['name']}"] = bytes.fromhex(v["wire"])
        else:  # a payload-only vector (short tail, extra bytes): framed here
            msg_type = int(MsgType[v["message"]])
            seeds[f"msg-{v['name']}"] = encode_frame_fields(msg_type, 1, 0, 0, bytes.fromhex(v["payload"]))
    for v in json.loads((PROTO / "vectors" / "streams.json").read_text()):
        seeds[f"stream-{v['name']}"] = b"".join(bytes.fromhex(c) for c in v["chunks"])
    return seeds


def session(*msgs: Message, retry_last: bool = False) -> bytes:
    out = bytearray()
    for seq, msg in enumerate(msgs, start=1):
        out += encode_message(msg, seq=seq)
    if retry_last:
        out += encode_message(msgs[-1], seq=len(msgs), flags=FrameFlag.RETRY)
    return bytes(out)


def param_set(name: str, value: float) -> ParamSet:
    spec = PARAMS_BY_NAME[name]
    return ParamSet(param_id=spec.id, param_type=int(spec.type), value_bits=to_bits(spec.type, value))


def fw_rx_seeds() -> dict[str, bytes]:
    hello = Hello(proto_major=1, proto_minor=1)
    cf_b = param_set("cf_b", 0.97)
    median = param_set("gyro_median_len", 7)
    crc = staged_crc(
        {
            ps.param_id: (PARAMS_BY_NAME[n].type, ps.value_bits)
            for n, ps in (("cf_b", cf_b), ("gyro_median_len", median))
        }
    )
    sessions = {
        "handshake": session(hello, StatusRequest()),
        "describe": session(hello, *(ParamDescribe(index=i) for i in range(0, 40, 3)), ParamGet(param_id=1)),
        "stream": session(hello, StreamStart(streams=3), StatusRequest(), StreamStop(streams=1)),
        "set": session(hello, cf_b, median, param_set("sample_rate_divider", 1), ParamGet(param_id=cf_b.param_id)),
        "txn": session(
            hello, TxnBegin(txn_id=7), cf_b, median, TxnCommit(txn_id=7, staged_crc=crc), TxnAbort(txn_id=7)
        ),
        "save": session(hello, cf_b, Save(), LoadDefaults(), Save(), Reboot(magic=REBOOT_MAGIC), hello),
        "retry": session(hello, cf_b, retry_last=True),
        "before_hello": session(StatusRequest(), Save(), hello),
        "refusals": session(
            hello,
            param_set("base_rate_hz", 500),  # read-only
            ParamSet(param_id=PARAMS_BY_NAME["cf_b"].id, param_type=3, value_bits=1),  # wrong type
            ParamSet(param_id=0x7FFF, param_type=1),  # unknown
            param_set("gyro_median_len", 0),  # out of range
            Reboot(magic=1),
            TxnBegin(txn_id=0),
        ),
        "flash_fails": session(hello, cf_b, Save(), Save()),
        # bit 7: polled only at the idle line in the middle, so each hs_fw_rx call holds several frames
        "batched": session(hello, cf_b, StatusRequest(), TxnBegin(txn_id=3)) + b"\x00" + session(median, Save()),
        "garbage": b"\x01\x02\x03\x00" + session(hello) + bytes(range(1, 256)) * 2 + b"\x00" + session(StatusRequest()),
    }
    # options: bits 0-2 time step, 3-4 UART take, 5 sensors fail, 6 flash fails, 7 poll at idle lines only
    # (fuzz/fuzz_fw_rx.c)
    options = {
        "handshake": 0x00,
        "describe": 0x02,
        "stream": 0x0D,
        "set": 0x03,
        "txn": 0x07,
        "save": 0x04,
        "retry": 0x18,
        "before_hello": 0x21,
        "garbage": 0x15,
        "refusals": 0x01,
        "flash_fails": 0x42,
        "batched": 0x83,
    }
    return {name: bytes([options[name]]) + data for name, data in sessions.items()}


def expected() -> dict[Path, bytes]:
    files = {CORPUS / "fuzz_frame" / f"seed-{k}": v for k, v in frame_seeds().items()}
    files.update({CORPUS / "fuzz_fw_rx" / f"seed-{k}": v for k, v in fw_rx_seeds().items()})
    return files


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if a seed file differs from what it would be")
    args = parser.parse_args()
    stale = [p for p, data in expected().items() if not p.exists() or p.read_bytes() != data]
    if args.check:
        for p in stale:
            print(f"{p.relative_to(PROTO)}: out of date (run python firmware_proto/gen/fuzz_seeds.py)", file=sys.stderr)
        return 1 if stale else 0
    for p in stale:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(expected()[p])
    print(f"{len(expected())} seeds, {len(stale)} written")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
