"""`hilstation emu`: the LPC1768 image itself (`make -C firmware_proto lpc1768-bin`), run on an emulated mbed
LPC1768 (the Unicorn engine's Cortex-M3 and register models of the peripherals the image uses), its UART0 on
a pseudo-terminal that every host command opens as it opens the real board.

hilstation emu firmware_proto/build/hs_fw_lpc1768.bin --sensors feed.bin    prints the pty path
hilstation emu IMAGE --link /tmp/imu0 --speed 4                               a stable symlink, 4x real time
hilstation emu IMAGE --fault absent=gyro --fault sda-stuck=5                 the HAL's error paths
hilstation emu IMAGE --fault hang-at-s=3 --fault power-cycle-at-s=10        the watchdog; a power cycle

A register the image touches that no model covers stops the run with its address and PC (exit status 3).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from dataclasses import asdict
from pathlib import Path
from types import FrameType

from hilstation.cli.outputs import require_file, write_text
from hilstation.durations import parse_duration_s
from hilstation.errors import UsageError

REPO = Path(__file__).resolve().parents[2]
DEFAULT_IMAGE = REPO / "firmware_proto" / "build" / "hs_fw_lpc1768.bin"
DEFAULT_MODELS = REPO / "firmware_proto" / "build" / "libhs_sensor_models.so"
FAULTS = "absent=gyro|accel, nack-writes=gyro|accel, sda-stuck=CLOCKS, no-crystal, hang-at-s=S, power-cycle-at-s=S"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("image", nargs="?", type=Path, default=DEFAULT_IMAGE, help="the .bin [the checkout's build]")
    parser.add_argument("--sensors", type=Path, help="`hilstation sensor-feed` records the sensors measure, in turn")
    parser.add_argument(
        "--flash",
        help="the flash's file, kept across runs (default: per uid under $XDG_STATE_HOME/hilstation/emu/; "
        "'none': blank at every start)",
    )
    parser.add_argument("--uid", help="the part's serial number (IAP command 58) as 32 hex digits")
    parser.add_argument("--speed", default="1", help="1 = real time, N = N times, max = as fast as it runs [1]")
    parser.add_argument("--link", type=Path, help="keep a symlink at this path to the pty")
    parser.add_argument(
        "--drive", type=Path, help="a folder standing for the mbed's USB drive: a .bin copied there is programmed"
    )
    parser.add_argument("--fault", action="append", default=[], help=f"board faults: {FAULTS}; repeat")
    parser.add_argument("--for", dest="duration", help="stop after this much emulated time (e.g. 30s)")
    parser.add_argument("--models", type=Path, default=DEFAULT_MODELS, help="the sensor models' shared library")
    parser.add_argument("--stats-json", type=Path, help="write the run's counters here at exit")
    parser.set_defaults(run=run)


def _speed(text: str) -> float:
    if text == "max":
        return 0.0
    try:
        speed = float(text)
    except ValueError:
        speed = -1.0
    if not speed > 0:
        raise UsageError(f"--speed wants a positive number or max, got {text!r}")
    return speed


def _serial(text: str | None) -> tuple[int, int, int, int] | None:
    if text is None:
        return None
    try:
        raw = bytes.fromhex(text)
    except ValueError:
        raw = b""
    if len(raw) != 16:
        raise UsageError(f"--uid wants 32 hex digits, got {text!r}")
    words = [int.from_bytes(raw[i : i + 4], "little") for i in range(0, 16, 4)]
    return words[0], words[1], words[2], words[3]


def _faults(items: list[str]):  # type: ignore[no-untyped-def]  # -> board.Faults (imported lazily)
    from hilstation.emu.lpc1768.board import SENSORS, Faults  # noqa: PLC0415 (unicorn loads only for emu)

    absent: list[str] = []
    nack: list[str] = []
    kw: dict[str, object] = {}
    cycles: list[float] = []
    for item in items:
        name, _, value = item.partition("=")
        try:
            if name in ("absent", "nack-writes"):
                if value not in SENSORS:
                    raise ValueError
                (absent if name == "absent" else nack).append(value)
            elif name == "sda-stuck":
                kw["sda_stuck_clocks"] = int(value)
                if not 1 <= int(value) <= 9:
                    raise ValueError
            elif name == "no-crystal" and not value:
                kw["no_crystal"] = True
            elif name == "hang-at-s":
                kw["hang_at_s"] = float(value)
            elif name == "power-cycle-at-s":
                cycles.append(float(value))
            else:
                raise ValueError
        except ValueError:
            raise UsageError(f"--fault {item!r}: the faults are {FAULTS} (sda-stuck 1-9)") from None
    return Faults(absent=tuple(absent), nack_writes=tuple(nack), power_cycles_at_s=tuple(cycles), **kw)  # type: ignore[arg-type]


def _flash_path(option: str | None, serial: tuple[int, ...]) -> Path | None:
    from hilstation.sim.flash import state_dir  # noqa: PLC0415 (with the emulator's own lazy imports)

    if option == "none":
        return None
    if option:
        return Path(option)
    uid = "".join(f"{w:08x}" for w in serial)
    return state_dir("emu") / f"lpc1768-{uid}.flash"


def run(args: argparse.Namespace) -> int:
    from hilstation.emu.drive import InterfaceDrive  # noqa: PLC0415
    from hilstation.emu.lpc1768.board import DEFAULT_SERIAL, Lpc1768, period_figures  # noqa: PLC0415 (unicorn)
    from hilstation.emu.lpc1768.sensors import SensorFeed  # noqa: PLC0415
    from hilstation.emu.run import Runner  # noqa: PLC0415
    from hilstation.sim.serve import PtyEndpoint  # noqa: PLC0415

    require_file(args.link, "--link", "the link is a symlink to the board's pty")
    speed = _speed(args.speed)
    serial = _serial(args.uid)
    faults = _faults(args.fault)
    until_s = parse_duration_s(args.duration) if args.duration else None
    drive = None
    if args.drive is not None:
        if not args.drive.is_dir():
            raise UsageError(f"--drive {args.drive}: not a folder")
        drive = InterfaceDrive(args.drive)
    try:
        image = (drive.initial() if drive else None) or args.image.read_bytes()
    except OSError as exc:
        raise UsageError(
            f"cannot read the image {args.image}: {exc.strerror or exc} (make -C firmware_proto lpc1768-bin)"
        ) from None
    if not args.models.exists():
        raise UsageError(f"no sensor models at {args.models}: make -C firmware_proto emu-models builds them")
    endpoint = PtyEndpoint(args.link)
    runner = Runner(endpoint, speed, drive)
    extra = {"serial": serial} if serial is not None else {}
    board = Lpc1768(
        image,
        out=runner.to_host,
        models=args.models,
        feed=SensorFeed(args.sensors),
        flash_file=_flash_path(args.flash, serial or DEFAULT_SERIAL),
        faults=faults,
        notice=lambda line: print(f"hilstation emu: {line}", file=sys.stderr, flush=True),
        **extra,  # type: ignore[arg-type]
    )

    def on_signal(signum: int, frame: FrameType | None) -> None:
        runner.stop()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    link = f" (link {args.link})" if args.link else ""
    print(f"hilstation emu: LPC1768 running {args.image.name} on {endpoint.path}{link}", flush=True)
    try:
        stats = runner.run(board, until_s)
    finally:
        endpoint.close()
        board.sensors.close()
    print(
        f"hilstation emu: {stats.emulated_s:.1f} s emulated in {stats.wall_s:.1f} s ({stats.instructions:,} "
        f"instructions), {stats.boots} boot(s) ({', '.join(board.resets) or 'no reset'}), "
        f"{board.sensors.feed.taken} sensor samples read",
        file=sys.stderr,
    )
    if args.stats_json:
        out = asdict(stats) | {
            "resets": board.resets,
            "samples_read": board.sensors.feed.taken,
            "iap_calls": board.iap.calls,
            "i2c_transfers": board.dev.i2c1.transfers,
            "uart_overruns": board.dev.uart0.overruns,
            "uart_lost": board.dev.uart0.lost,
            "periods": period_figures(list(board.periods)),
        }
        write_text(args.stats_json, json.dumps(out, indent=1) + "\n")
    return 0
