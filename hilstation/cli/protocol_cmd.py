"""`hilstation protocol`: the wire protocol at a glance, and a decoder for captured bytes.

hilstation protocol show            message types, directions and sizes; protocol version
hilstation protocol params          the parameter schema and its hash
hilstation protocol decode HEX...   decode wire bytes (hex, or '-' to read hex or raw bytes from stdin)
hilstation protocol conform --port P   check a board against PROTOCOL.md's device-side rules (PASS/FAIL table)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import string
import sys
from typing import TYPE_CHECKING, Any

from hilstation.errors import UsageError
from hilstation.protocol import (
    MESSAGE_CLASSES,
    PARAM_SPECS,
    PROTOCOL_MAJOR,
    PROTOCOL_MINOR,
    SCHEMA_HASH,
    FrameError,
    MessageDecoder,
    Received,
)
from hilstation.protocol.layout import FieldSpec
from hilstation.protocol.messages import CRC_SIZE, HEADER_SIZE, MAX_FRAME, MsgType

if TYPE_CHECKING:
    from hilstation.bench.conform import Report
    from hilstation.bench.progress import Step

_SCALAR_SIZE = {"u8": 1, "u16": 2, "u32": 4, "u64": 8, "i16": 2, "i32": 4, "f32": 4}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    psub = parser.add_subparsers(dest="protocol_command", metavar="ACTION", required=True)
    show = psub.add_parser("show", help="message types and sizes")
    show.set_defaults(run=run_show)
    params = psub.add_parser("params", help="the parameter schema")
    params.set_defaults(run=run_params)
    decode = psub.add_parser("decode", help="decode wire bytes given as hex")
    decode.add_argument("hex", nargs="+", help="hex bytes (spaces allowed), or '-' for stdin")
    decode.add_argument("--json", action="store_true", help="one JSON object per frame")
    decode.set_defaults(run=run_decode)
    conform = psub.add_parser(
        "conform",
        help="check a board against the spec's device-side rules",
        description="Runs PROTOCOL.md's device-side rules against a board and prints PASS or FAIL for each. It "
        "changes parameters, saves and reboots the board, then puts its parameters back (and saves them).",
    )
    conform.add_argument("--port", required=True, help="the board's serial port (or sim://..., socket://...)")
    conform.add_argument(
        "--only", action="append", metavar="RULE", help="run only this rule (repeatable; a wrong name lists them)"
    )
    conform.add_argument("--json", action="store_true", help="the report as one JSON object on stdout")
    conform.add_argument("--baud", type=int, default=115200, help="serial rate [115200]")
    conform.set_defaults(run=run_conform)


def payload_size(fields: tuple[FieldSpec, ...]) -> tuple[int, int]:
    """(minimum, maximum) payload bytes of a layout."""
    low = high = 0
    for f in fields:
        if f.kind in _SCALAR_SIZE:
            n = _SCALAR_SIZE[f.kind] * f.count
            low, high = low + n, high + n
        elif f.kind == "vstr":
            low, high = low + 1, high + 1 + f.size
        else:
            low, high = low + f.size, high + f.size
    return low, high


def run_show(args: argparse.Namespace) -> int:
    print(
        f"hilstation protocol {PROTOCOL_MAJOR}.{PROTOCOL_MINOR}: COBS frames, 0x00 delimiter, CRC-32, "
        f"at most {MAX_FRAME} decoded bytes; schema hash 0x{SCHEMA_HASH:08X}"
    )
    print(f"{'type':>6}  {'message':<18} {'direction':<15} {'payload B':>10} {'frame B':>8} {'wire B':>7}  replies")
    for mtype, cls in MESSAGE_CLASSES.items():
        low, high = payload_size(cls.FIELDS)
        size = f"{low}" if low == high else f"{low}..{high}"
        frame = HEADER_SIZE + CRC_SIZE + high
        wire = frame + frame // 254 + 2  # COBS code bytes + the delimiter, worst case
        direction = "host -> device" if cls.DIRECTION.value == "host" else "device -> host"
        replies = ", ".join(r.name for r in cls.REPLIES)
        print(f"  0x{int(mtype):02X}  {mtype.name:<18} {direction:<15} {size:>10} {frame:>8} {wire:>7}  {replies}")
    return 0


def run_params(args: argparse.Namespace) -> int:
    print(f"parameter schema, hash 0x{SCHEMA_HASH:08X}")
    print(f"{'id':>3}  {'name':<20} {'type':<4} {'unit':<8} {'min':>10} {'max':>10} {'default':>10}  flags")
    for s in PARAM_SPECS:
        flags = ",".join(f.name.lower() for f in type(s.flags) if f in s.flags and f.name)
        print(
            f"{s.id:>3}  {s.name:<20} {s.type.name.lower():<4} {s.unit:<8} {s.min:>10.6g} {s.max:>10.6g} "
            f"{s.default:>10.6g}  {flags}"
        )
    return 0


def _read_input(items: list[str]) -> bytes:
    if items == ["-"]:
        raw = sys.stdin.buffer.read()
        text = raw.decode("ascii", "ignore")
        if text.strip() and all(c in string.hexdigits or c.isspace() for c in text):
            items = [text]
        else:
            return raw
    joined = "".join("".join(items).split())
    try:
        return bytes.fromhex(joined)
    except ValueError as exc:
        raise UsageError(f"not hex bytes: {joined[:40]!r} ({exc})") from exc


def _jsonable(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.hex()
    if isinstance(value, tuple):
        return list(value)
    return value


def run_decode(args: argparse.Namespace) -> int:
    data = _read_input(args.hex)
    decoder = MessageDecoder()
    items = decoder.feed(data)
    for item in items:
        if isinstance(item, Received):
            h = item.header
            fields = {k: _jsonable(v) for k, v in dataclasses.asdict(item.message).items()}
            if args.json:
                print(
                    json.dumps(
                        {
                            "type": MsgType(h.msg_type).name,
                            "seq": h.seq,
                            "ack_seq": h.ack_seq,
                            "flags": int(h.flags),
                            "fields": fields,
                        }
                    )
                )
            else:
                body = " ".join(f"{k}={v}" for k, v in fields.items())
                print(f"{MsgType(h.msg_type).name} seq={h.seq} ack_seq={h.ack_seq} flags={int(h.flags)} {body}")
        elif isinstance(item, FrameError):
            if args.json:
                print(json.dumps({"error": item.kind.value, "detail": item.detail}))
            else:
                print(f"rejected ({item.kind.value}): {item.detail}")
    stats = decoder.stats
    pending = len(data) - data.rfind(0) - 1 if data and data[-1] != 0 else 0
    if not args.json:
        print(
            f"{stats.frames_ok} frames, {stats.errors} rejected, {pending} bytes without a closing delimiter",
            file=sys.stderr,
        )
    return 0 if stats.errors == 0 else 1


def _conform_progress(step: Step) -> None:
    if sys.stderr.isatty():
        print(f"\r  checking {step.message:<40}", end="", file=sys.stderr, flush=True)


def run_conform(args: argparse.Namespace) -> int:
    from hilstation.bench.conform import rule_names, run_conformance  # noqa: PLC0415 (pyserial: only when a port is used)

    only = tuple(args.only or ())
    unknown = sorted(set(only) - set(rule_names()))
    if unknown:
        raise UsageError(f"unknown rule {', '.join(unknown)}; the rules: {', '.join(rule_names())}")
    report = run_conformance(args.port, only=only, progress=_conform_progress, baudrate=args.baud)
    if sys.stderr.isatty():
        print("\r" + " " * 52 + "\r", end="", file=sys.stderr, flush=True)
    if args.json:
        print(json.dumps(_conform_json(report), indent=2))
    else:
        _print_conform(report)
    return 0 if report.passed else 1


def _print_conform(report: Report) -> None:
    info = report.info
    print(
        f"hilstation protocol conform: {report.port}, {info.board_name or 'unnamed board'}, protocol "
        f"{info.proto_major}.{info.proto_minor}, fw {info.fw_major}.{info.fw_minor}.{info.fw_patch}"
    )
    width = max(len(o.rule.name) for o in report.outcomes)
    print(f"  {'rule':<{width}}  {'PROTOCOL.md':<11}  result  {'time':>6}  seen")
    for o in report.outcomes:
        verdict = "PASS" if o.passed else "FAIL"
        print(f"  {o.rule.name:<{width}}  {o.rule.section:<11}  {verdict:<6}  {o.seconds:5.1f}s  {o.detail}")
    held = sum(o.passed for o in report.outcomes)
    total = sum(o.seconds for o in report.outcomes)
    print(f"{held} of {len(report.outcomes)} rules hold ({total:.1f} s); {report.restored}")


def _conform_json(report: Report) -> dict[str, Any]:
    info = report.info
    return {
        "port": report.port,
        "board": info.board_name,
        "protocol": f"{info.proto_major}.{info.proto_minor}",
        "passed": report.passed,
        "rules": [
            {
                "rule": o.rule.name,
                "section": o.rule.section,
                "passed": o.passed,
                "detail": o.detail,
                "seconds": round(o.seconds, 3),
            }
            for o in report.outcomes
        ],
        "restored": report.restored,
    }
