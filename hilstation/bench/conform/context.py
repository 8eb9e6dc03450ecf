"""What every conformance check works with: the raw link, the board's handshake, and asking for replies."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

from hilstation.device.raw import Got, RawLink
from hilstation.errors import HilstationError
from hilstation.protocol import PARAMS_BY_NAME, Message
from hilstation.protocol.messages import (
    DeviceInfo,
    Hello,
    ParamGet,
    ParamSet,
    ParamSetResult,
    ParamValue,
    Status,
    StatusRequest,
    StreamMask,
    StreamStop,
)

M = TypeVar("M", bound=Message)
REPLY_S = 0.5  # how long a check waits for a reply: 10x the 50 ms the board has (PROTOCOL.md 6.2)
SAVE_REPLY_S = 2.0


class RuleFailedError(HilstationError):
    """A rule does not hold; the message says what was seen."""


def expect(holds: bool, seen: str) -> None:
    """Fails the check with `seen` unless the rule holds."""
    if not holds:
        raise RuleFailedError(seen)


def expect_got(got: Got | None, seen: str) -> Got:
    """The frame that came; fails the check with `seen` when none did."""
    if got is None:
        raise RuleFailedError(seen)
    return got


def expect_frame(got: Got | None, kind: type[M], seen: str) -> tuple[Got, M]:
    """The frame that came and its message, which must be a `kind`; fails the check with `seen` otherwise."""
    if got is None or not isinstance(got.message, kind):
        raise RuleFailedError(seen)
    return got, got.message


@dataclass
class Board:
    """The board under test and what the checks changed on it (so the run can put it back)."""

    link: RawLink
    info: DeviceInfo
    original: dict[int, int] = field(default_factory=dict)  # parameter id -> value bits found at the start
    saved: bool = False  # a check wrote the flash
    rebooted: bool = False

    # -- requests ---------------------------------------------------------------------------------------

    def ask(self, msg: Message, kind: type[M], *, timeout_s: float = REPLY_S, **send: object) -> M:
        """The reply to msg, which must be a `kind`; fails the check otherwise."""
        got = self.ask_got(msg, timeout_s=timeout_s, **send)
        if not isinstance(got.message, kind):
            raise RuleFailedError(f"{msg.TYPE.name} was answered {got.message!r}, not {kind.__name__}")
        return got.message

    def ask_got(self, msg: Message, *, timeout_s: float = REPLY_S, **send: object) -> Got:
        got = self.link.request(msg, timeout_s=timeout_s, **send)
        if got is None:
            raise RuleFailedError(f"no reply to {msg.TYPE.name} within {timeout_s * 1000:.0f} ms")
        return got

    def status(self) -> Status:
        return self.ask(StatusRequest(), Status)

    def hello(self) -> DeviceInfo:
        self.info = self.ask(Hello(proto_major=1, proto_minor=1), DeviceInfo)
        return self.info

    def get(self, name: str) -> ParamValue:
        return self.ask(ParamGet(param_id=PARAMS_BY_NAME[name].id), ParamValue)

    def set(self, name: str, bits: int, *, ptype: int | None = None) -> ParamSetResult:
        spec = PARAMS_BY_NAME[name]
        msg = ParamSet(param_id=spec.id, param_type=spec.type if ptype is None else ptype, value_bits=bits)
        return self.ask(msg, ParamSetResult)

    def other_bits(self, name: str) -> int:
        """A valid value of the parameter that differs from its active one."""
        spec = PARAMS_BY_NAME[name]
        now = self.get(name).value_bits
        return spec.min_bits if now != spec.min_bits else spec.max_bits

    def stop_streams(self) -> None:
        self.link.request(StreamStop(streams=int(StreamMask.SAMPLE | StreamMask.STATUS)), timeout_s=REPLY_S)
        self.link.listen(0.05)  # frames that were on their way

    # -- time -------------------------------------------------------------------------------------------

    def uptime_ms(self) -> int:
        return self.status().uptime_ms

    def wait_device_ms(self, ms: int, *, keep_alive: Callable[[], None] | None = None) -> int:
        """Lets `ms` of device time pass (read from STATUS replies); returns the uptime at the end."""
        start = self.uptime_ms()
        now = start
        while now - start < ms:
            time.sleep(0.02)
            if keep_alive is not None:
                keep_alive()
            now = self.uptime_ms()
        return now
