"""`hilstation flash`: the LPC1768 image onto the mbed's USB drive, then the board waited for and probed.

hilstation flash --drive /media/$USER/MBED --port /dev/ttyACM0          the checkout's build, checked first
hilstation flash firmware_proto/build/hs_fw_lpc1768.bin --drive D:\\     without a port: copy only
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

from hilstation.bench.flash import FlashRequest, flash
from hilstation.bench.progress import Step
from hilstation.durations import parse_duration_s

DEFAULT_IMAGE = Path(__file__).resolve().parents[2] / "firmware_proto" / "build" / "hs_fw_lpc1768.bin"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("image", nargs="?", type=Path, default=DEFAULT_IMAGE, help="the .bin [the checkout's build]")
    parser.add_argument("--drive", type=Path, required=True, help="the mbed's USB drive (where MBED.HTM is)")
    parser.add_argument("--port", help="the board's serial port: wait for it to come back and say who it is")
    parser.add_argument("--timeout", default="60s", help="how long the board may take to come back [60s]")
    parser.add_argument("--any-drive", action="store_true", help="copy even to a folder without MBED.HTM")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    def progress(step: Step) -> None:
        if step.message and not args.json:
            print(step.message, file=sys.stderr)

    request = FlashRequest(args.image, args.drive, args.port, parse_duration_s(args.timeout), args.any_drive)
    result = flash(request, progress)
    if args.json:
        print(json.dumps(asdict(result) | {"written": str(result.written)}))
        return 0
    print(f"copied {result.written} ({result.image_bytes:,} B)")
    if result.after is not None and result.back_after_s is not None:
        a = result.after
        print(
            f"the board came back in {result.back_after_s:.1f} s: {a.board_name} uid {a.uid}, firmware {a.firmware}, "
            f"boot 0x{a.boot_id:08X}"
        )
    elif args.port is None:
        print("no --port: if the board does not restart by itself, press its reset button")
    return 0
