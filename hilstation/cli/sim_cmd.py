"""`hilstation sim`: a simulated mbed (LPC1768 + ITG-3200 + ADXL345) on a pseudo-terminal or TCP port.

hilstation sim --profile paper --seed 1               prints the pty path; open it like /dev/ttyACM0
hilstation sim --speed max --link /tmp/imu0            a stable symlink that survives disconnects
hilstation sim --tcp 127.0.0.1:5760                    socket://127.0.0.1:5760 (loopback only)
hilstation sim --corrupt 1e-4 --disconnect 600:5       faults (also --reset 1200: the MCU resets)
hilstation sim --profile itg3200-adxl345 --thermal heat-cool --speed max   a chamber run: 5 -> 45 -> 5 degC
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
from hilstation.sim.device import SimDevice
from hilstation.sim.options import options_from_pairs
from hilstation.sim.serve import Endpoint, PtyEndpoint, TcpEndpoint, serve

_OPTION_FLAGS = {
    "profile": "sensor profile name (calibration/profiles/NAME.toml) or a .toml path [paper]",
    "seed": "random seed: the same seed and options give the same bytes [1]",
    "speed": "1 = real time, N = N times real time, max = as fast as the host reads [1]",
    "orientation": "which board axis points up: +z -z +x -x +y -y [+z]",
    "motion": "scripted motion, e.g. steps:axis=pitch,amp=10,dwell=5 or ramp:axis=roll,rate=5,amp=20,hold=4",
    "thermal": "die temperature program: warmup, heat-cool, cool, ramp or TEMP_C@TIME,... (5@0,45@30m) [warm-up]",
    "name": "board name (part of its unique id and flash file)",
    "flash": "flash file (default: per board under $XDG_STATE_HOME/hilstation/sim/; 'none': RAM only)",
    "baud": "UART rate that bounds the link in real time [115200]",
    "corrupt": "fault: probability per device->host byte of a flipped bit",
    "drop": "fault: probability per device->host byte of being lost",
    "corrupt-rx": "fault: probability per host->device byte of a flipped bit",
    "device-drop": "fault: probability per sample that the device drops it (counted in STATUS)",
    "slow-reader": "fault: the host drains at most this many bytes/s",
    "disconnect": "fault: AT_S:DURATION_S link outage (USB unplug); repeat or comma-separate for more",
    "reset": "fault: AT_S, the MCU resets (watchdog, brown-out) while USB stays up; repeat or comma-separate",
    "power-cut-on-save": "fault: the Nth SAVE loses power halfway through the flash write",
    "unplug-on": "fault: TYPE:N:DURATION_S, the link drops when the Nth request of TYPE arrives (PARAM_SET:3:2)",
    "reset-on": "fault: TYPE:N:AFTER_S, the MCU resets AFTER_S after the Nth request of TYPE (STREAM_START:1:6)",
    "filter-fault": "fault: 1 = the firmware's complementary filter runs with b - 0.01 (a wrong build)",
    "protocol": "protocol version the board speaks: 1.2, or 1.1 or 1.0 (older firmwares, to try hosts on) [1.2]",
    "info": "a lie, for testing hosts: FIELD=VALUE sends DEVICE_INFO's FIELD as VALUE (sample_period_us=0); repeat",
    "seq-jump": "a lie, for testing hosts: AT_S:N, sample_seq jumps N ahead at AT_S while the clock goes on; repeat",
}
_REPEATED = ("disconnect", "reset", "info", "seq-jump")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    for flag, text in _OPTION_FLAGS.items():
        parser.add_argument(f"--{flag}", action="append" if flag in _REPEATED else "store", help=text)
    parser.add_argument("--link", type=Path, help="keep a symlink at this path to the current pty")
    parser.add_argument("--tcp", metavar="HOST:PORT", help="listen on loopback TCP instead of a pty")
    parser.add_argument("--for", dest="duration", help="stop after this much wall time (e.g. 30s, 10m)")
    parser.add_argument(
        "--stats-json", type=Path, help="write the simulator's own counters here at exit (- for stdout)"
    )
    parser.set_defaults(run=run)


def _pairs(args: argparse.Namespace) -> list[tuple[str, str]]:
    pairs: list[tuple[str, str]] = []
    for flag in _OPTION_FLAGS:
        value = getattr(args, flag.replace("-", "_"))
        if value is None:
            continue
        key = {
            "corrupt-rx": "corrupt_rx",
            "device-drop": "device_drop",
            "slow-reader": "slow_reader",
            "power-cut-on-save": "power_cut_on_save",
            "unplug-on": "unplug_on",
            "reset-on": "reset_on",
            "filter-fault": "filter_fault",
            "seq-jump": "seq_jump",
        }.get(flag, flag)
        values = value if isinstance(value, list) else [value]
        if flag == "info":  # --info FIELD=VALUE is the URL's info.FIELD=VALUE
            for v in values:
                name, eq, text = v.partition("=")
                if not eq:
                    raise UsageError(f"--info wants FIELD=VALUE (e.g. sample_period_us=0), got {v!r}")
                pairs.append((f"info.{name.strip()}", text))
            continue
        pairs.extend((key, v) for v in values)
    return pairs


def _endpoint_factory(args: argparse.Namespace) -> tuple[type[Endpoint], dict[str, object]]:
    if args.tcp:
        host, _, port = args.tcp.rpartition(":")
        try:
            return TcpEndpoint, {"host": host or "127.0.0.1", "port": int(port)}
        except ValueError:
            raise UsageError(f"--tcp wants HOST:PORT, got {args.tcp!r}") from None
    return PtyEndpoint, {"link": args.link}


def run(args: argparse.Namespace) -> int:
    require_file(args.link, "--link", "the link is a symlink to the board's pty")
    options = options_from_pairs(_pairs(args))
    duration = parse_duration_s(args.duration) if args.duration else None
    device = SimDevice(options, count_delivered=True, served=True)  # the exit line reports what the host read
    cls, kwargs = _endpoint_factory(args)
    stop = {"flag": False}

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop["flag"] = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)

    def announce(endpoint: Endpoint) -> None:
        link = f" (link {args.link})" if args.link and not args.tcp else ""
        print(f"hilstation sim: {options.profile} board on {endpoint.path}{link}", flush=True)

    try:
        result = serve(
            device, lambda: cls(**kwargs), on_endpoint=announce, duration_s=duration, should_stop=lambda: stop["flag"]
        )
    except OSError as exc:
        raise UsageError(f"cannot serve the simulated board: {exc.strerror or exc}") from exc
    stats = device.stats()
    print(
        f"hilstation sim: {stats.sim_time_s:.1f} s simulated in {result.seconds:.1f} s, "
        f"{stats.samples_produced} samples produced, {stats.samples_dropped_by_device} dropped by the device, "
        f"{stats.link.samples_delivered} delivered",
        file=sys.stderr,
    )
    if args.stats_json:
        write_text(args.stats_json, json.dumps(asdict(stats), indent=1) + "\n")
    return 0
