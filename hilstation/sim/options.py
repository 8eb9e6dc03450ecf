"""Options of a simulated device, from a sim:// URL query or the `hilstation sim` command line.

    sim://?profile=paper&seed=1&speed=max&orientation=+z&corrupt=1e-4&disconnect=600:5&reset=1200
    sim://?profile=itg3200-adxl345&thermal=heat-cool&speed=max      (a chamber program for the die temperature)

Every option has a default, so `sim://` alone is a paper-profile board in real time. Two kinds of option
make a board that lies, for testing hosts (docs/simulator.md): `info.FIELD=VALUE` overrides a DEVICE_INFO
field (`info.sample_period_us=0`, `info.gyro_lsb_per_dps=nan`), `seq_jump=AT_S:N` makes the sample counter
jump N ahead at a simulated time while the clock goes on.
"""

from __future__ import annotations

import math
import urllib.parse
from dataclasses import dataclass, field, fields, replace

from hilstation.errors import EncodeError, UsageError
from hilstation.protocol.codec import encode_payload
from hilstation.protocol.messages import DeviceInfo, MsgType
from hilstation.sim.thermal import parse_program

MAX_SPEED = math.inf  # speed=max: as fast as the host reads
PROTOCOL_VERSIONS = ("1.0", "1.1", "1.2")  # what a simulated firmware can speak: today's, and the ones before it


@dataclass(frozen=True, slots=True)
class Outage:
    """A link outage (USB unplug) `at_s` seconds into the simulation (the first open), for `duration_s`."""

    at_s: float
    duration_s: float


@dataclass(frozen=True, slots=True)
class RequestOutage:
    """A link outage that starts when the `count`-th request of type `msg_type` (a MsgType name) arrives.

    The request is executed, its reply is lost with the link: a push cut off in the middle.
    """

    msg_type: str
    count: int
    duration_s: float


@dataclass(frozen=True, slots=True)
class RequestReset:
    """An MCU reset `after_s` simulated seconds after the `count`-th request of type `msg_type` arrives: a reset
    in the middle of what the host started (a capture's stream), however long the host took to start it."""

    msg_type: str
    count: int
    after_s: float


@dataclass(frozen=True, slots=True)
class SeqJump:
    """A lie of the sample counter: at `at_s` simulated seconds sample_seq jumps `steps` ahead (mod 2^32), the
    device clock going on as before (a firmware bug, a flipped RAM bit)."""

    at_s: float
    steps: int


InfoValue = int | float | str | bytes


@dataclass(frozen=True, slots=True)
class SimOptions:
    """What a simulated board is and how its link misbehaves. Times in seconds of simulated time."""

    profile: str = "paper"
    seed: int = 1
    speed: float = 1.0  # 1 = real time, N = N times real time, MAX_SPEED = as fast as the host reads
    orientation: str = "+z"
    motion: str | None = None
    thermal: str | None = None  # a thermal program for the die temperature (sim/thermal.py); None: the warm-up
    name: str = ""  # devices with the same name are the same board (reconnects find it again)
    flash: str | None = None  # flash file path; None = the default per-device file; "none" = RAM only
    baud: int = 115200  # the board's UART rate; bounds the link in real time
    # faults
    corrupt: float = 0.0  # probability per device->host byte of one flipped bit
    drop_bytes: float = 0.0  # probability per device->host byte of being lost
    corrupt_rx: float = 0.0  # probability per host->device byte of one flipped bit
    device_drop: float = 0.0  # probability per sample that the device drops it (counted in STATUS)
    slow_reader_bps: float = 0.0  # host drains at most this many bytes/s (0: as fast as it reads)
    outages: tuple[Outage, ...] = field(default_factory=tuple)
    resets: tuple[float, ...] = field(
        default_factory=tuple
    )  # the MCU resets (watchdog, brown-out) at these times; USB stays
    power_cut_on_save: int = 0  # the Nth SAVE is cut by a power loss halfway through writing (0: never)
    unplug_on: RequestOutage | None = None  # the link drops when the Nth request of a type arrives
    reset_on: RequestReset | None = None  # the MCU resets a while after the Nth request of a type arrives
    filter_fault: bool = False  # a deliberately wrong firmware filter (b - 0.01), for hardware-in-the-loop tests
    boot_ms: float = 300.0  # time from reset to the firmware answering
    protocol: str = "1.2"  # what the firmware speaks: "1.0" and "1.1" are older firmwares (PROTOCOL.md 2.3)
    # lies, for testing hosts: DEVICE_INFO fields sent as given, and jumps of the sample counter
    info: tuple[tuple[str, InfoValue], ...] = field(default_factory=tuple)
    seq_jumps: tuple[SeqJump, ...] = field(default_factory=tuple)

    @property
    def realtime(self) -> bool:
        return not math.isinf(self.speed)


_FLOATS = {"corrupt", "drop_bytes", "corrupt_rx", "device_drop", "slow_reader_bps", "boot_ms"}
_ALIASES = {"drop": "drop_bytes", "slow_reader": "slow_reader_bps"}
_KNOWN = ({f.name for f in fields(SimOptions)} - {"resets", "info", "seq_jumps"}) | set(_ALIASES)
_KNOWN |= {"disconnect", "reset", "seq_jump", "info.FIELD"}
_INFO_FIELDS = {f.name: f for f in DeviceInfo.FIELDS}
INFO_PREFIX = "info."


def parse_info_value(name: str, text: str) -> InfoValue:
    """The value of an `info.NAME` option as DEVICE_INFO's field NAME holds it: integers in any base Python reads
    (0x...), f32 as Python floats (nan, inf), strings as given, bytes in hex. Raises UsageError."""
    spec = _INFO_FIELDS.get(name)
    if spec is None:
        raise UsageError(f"info.{name}: DEVICE_INFO has no field {name!r}; it has {', '.join(_INFO_FIELDS)}")
    value: InfoValue
    try:
        if spec.kind == "f32":
            value = float(text)
        elif spec.kind == "str":
            value = text
        elif spec.kind == "bytes":
            value = bytes.fromhex(text)
        else:
            value = int(text, 0)
    except ValueError:
        raise UsageError(f"info.{name} must be a {spec.kind}, got {text!r}") from None
    try:
        encode_payload(replace(DeviceInfo(), **{name: value}))  # type: ignore[arg-type]
    except EncodeError as exc:
        raise UsageError(f"info.{name} = {text!r} does not fit DEVICE_INFO: {exc}") from None
    return value


def parse_seq_jump(text: str) -> SeqJump:
    """'2:2147483648' -> 2 s into the simulation, sample_seq jumps 2^31 ahead."""
    try:
        at, steps = text.split(":")
        jump = SeqJump(float(at), int(steps, 0))
    except ValueError:
        raise UsageError(f"seq_jump must be AT_S:N (e.g. 2:2147483648), got {text!r}") from None
    if not jump.at_s >= 0 or not 1 <= jump.steps < 1 << 32:
        raise UsageError(f"seq_jump needs AT_S >= 0 and 1 <= N < 2^32, got {text!r}")
    return jump


def _request_trigger(key: str, text: str, third: str, example: str) -> tuple[str, int, float]:
    """'TYPE:N:S' of a fault set off by the Nth request of a type: (MsgType name, N, S), S >= 0; one clear
    UsageError naming `key` otherwise."""
    try:
        name, count, seconds = text.split(":")
        out = (name.strip().upper(), int(count), float(seconds))
    except ValueError:
        raise UsageError(f"{key} needs TYPE:N:{third} (e.g. {example}), got {text!r}") from None
    if out[0] not in MsgType.__members__ or out[1] < 1 or not out[2] >= 0:
        raise UsageError(f"{key} needs a request type, N >= 1 and {third} >= 0, got {text!r}")
    return out


def parse_request_outage(text: str) -> RequestOutage:
    """'PARAM_SET:3:2' -> the link drops for 2 s when the 3rd PARAM_SET arrives."""
    out = RequestOutage(*_request_trigger("unplug_on", text, "DURATION_S", "PARAM_SET:3:2"))
    if out.duration_s <= 0:
        raise UsageError(f"unplug_on needs a request type, N >= 1 and DURATION_S > 0, got {text!r}")
    return out


def parse_request_reset(text: str) -> RequestReset:
    """'STREAM_START:1:6' -> the MCU resets 6 s of simulated time after the first STREAM_START arrives."""
    return RequestReset(*_request_trigger("reset_on", text, "AFTER_S", "STREAM_START:1:6"))


def parse_speed(text: str) -> float:
    if text.strip().lower() in ("max", "inf"):
        return MAX_SPEED
    try:
        speed = float(text)
    except ValueError:
        raise UsageError(f"speed must be a number or 'max', got {text!r}") from None
    if not speed > 0:
        raise UsageError(f"speed must be positive, got {text!r}")
    return speed


def parse_outage(text: str) -> Outage:
    """'600:5' -> Outage(at_s=600, duration_s=5)."""
    try:
        at, duration = (float(p) for p in text.split(":"))
    except ValueError:
        raise UsageError(f"disconnect must be AT_S:DURATION_S (e.g. 600:5), got {text!r}") from None
    if at < 0 or duration <= 0:
        raise UsageError(f"disconnect needs AT_S >= 0 and DURATION_S > 0, got {text!r}")
    return Outage(at, duration)


def parse_reset(text: str) -> float:
    """'1200' -> the MCU resets 1200 s into the simulation."""
    try:
        at = float(text)
    except ValueError:
        raise UsageError(f"reset must be AT_S, seconds of simulated time (e.g. 1200), got {text!r}") from None
    if not at >= 0:
        raise UsageError(f"reset needs AT_S >= 0, got {text!r}")
    return at


def _probability(name: str, value: float) -> float:
    if name in ("corrupt", "drop_bytes", "corrupt_rx", "device_drop") and not 0.0 <= value <= 1.0:
        raise UsageError(f"{name} is a probability in [0, 1], got {value}")
    if value < 0:
        raise UsageError(f"{name} must not be negative, got {value}")
    return value


def options_from_pairs(pairs: list[tuple[str, str]]) -> SimOptions:
    """SimOptions from (key, value) pairs; unknown keys and bad values raise UsageError."""
    values: dict[str, object] = {}
    outages: list[Outage] = []
    resets: list[float] = []
    info: dict[str, InfoValue] = {}
    jumps: list[SeqJump] = []
    for raw_key, value in pairs:
        key = _ALIASES.get(raw_key, raw_key)
        if raw_key.startswith(INFO_PREFIX):
            name = raw_key[len(INFO_PREFIX) :]
            info[name] = parse_info_value(name, value)
            continue
        if key == "seq_jump":
            jumps += [parse_seq_jump(v) for v in value.split(",") if v]
            continue
        if raw_key not in _KNOWN:
            raise UsageError(f"unknown sim option {raw_key!r}; known: {', '.join(sorted(_KNOWN))}")
        if key == "disconnect":
            outages += [parse_outage(v) for v in value.split(",") if v]
        elif key == "reset":
            resets += [parse_reset(v) for v in value.split(",") if v]
        elif key == "speed":
            values[key] = parse_speed(value)
        elif key == "unplug_on":
            values[key] = parse_request_outage(value)
        elif key == "reset_on":
            values[key] = parse_request_reset(value)
        elif key == "filter_fault":
            values[key] = value.strip().lower() in ("1", "true", "yes", "b")
        elif key in ("seed", "baud", "power_cut_on_save"):
            try:
                values[key] = int(value)
            except ValueError:
                raise UsageError(f"{key} must be an integer, got {value!r}") from None
        elif key == "thermal":
            # checked here, so that a bad program is one line when the URL is parsed, not at the board's power-on
            values[key] = None if value.strip().lower() in ("", "none") else parse_program(value).text
        elif key == "protocol":
            if value not in PROTOCOL_VERSIONS:
                raise UsageError(f"protocol must be one of {', '.join(PROTOCOL_VERSIONS)}, got {value!r}")
            values[key] = value
        elif key in _FLOATS:
            try:
                values[key] = _probability(key, float(value))
            except ValueError:
                raise UsageError(f"{key} must be a number, got {value!r}") from None
        else:
            values[key] = value
    opts = replace(SimOptions(), **values)  # type: ignore[arg-type]
    if outages:
        opts = replace(opts, outages=tuple(sorted(outages, key=lambda o: o.at_s)))
    if resets:
        opts = replace(opts, resets=tuple(sorted(resets)))
    if info:
        opts = replace(opts, info=tuple(info.items()))
    if jumps:
        opts = replace(opts, seq_jumps=tuple(sorted(jumps, key=lambda j: j.at_s)))
    if opts.baud <= 0:
        raise UsageError(f"baud must be positive, got {opts.baud}")
    return opts


def parse_sim_url(url: str) -> SimOptions:
    """SimOptions of a sim:// URL, e.g. 'sim://?profile=paper&seed=1&speed=max'."""
    parts = urllib.parse.urlsplit(url)
    if parts.scheme != "sim":
        raise UsageError(f"not a sim:// URL: {url!r}")
    pairs = urllib.parse.parse_qsl(parts.query, keep_blank_values=True)
    # '+z' in a query string arrives as ' z': a literal plus is what an orientation means
    pairs = [(k, v.replace(" ", "+") if k == "orientation" else v) for k, v in pairs]
    opts = options_from_pairs(pairs)
    if parts.netloc and not opts.name:
        opts = replace(opts, name=parts.netloc)
    return opts
