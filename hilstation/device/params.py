"""Reading a board's parameters and watching its stream for a parameter generation."""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass

from hilstation.device.errors import DeviceClaimError, DeviceError
from hilstation.device.session import DeviceSession
from hilstation.protocol import PARAM_SPECS, Received
from hilstation.protocol.messages import (
    ParamDescribe,
    ParamDescription,
    ParamGet,
    ParamType,
    ParamValue,
    ResultCode,
    Sample,
    Status,
    StatusFlag,
    StatusRequest,
    StreamMask,
    StreamStart,
    StreamStop,
)

FLAG_DIFFERS_FROM_FLASH = 2  # PARAM_VALUE value_flags bit


@dataclass(frozen=True, slots=True)
class BoardValues:
    """Every parameter's active value bits as the board reports them, and the generation they belong to."""

    bits: dict[int, int]
    value_flags: dict[int, int]
    generation: int

    @property
    def unsaved(self) -> tuple[int, ...]:
        """Ids of the parameters whose active value differs from what the board's flash holds."""
        return tuple(pid for pid, f in sorted(self.value_flags.items()) if f & FLAG_DIFFERS_FROM_FLASH)


def read_values(session: DeviceSession) -> BoardValues:
    """PARAM_GET of every parameter of the schema (the handshake already matched the schema hash)."""
    bits: dict[int, int] = {}
    flags: dict[int, int] = {}
    generation = 0
    for spec in PARAM_SPECS:
        reply = session.request(ParamGet(param_id=spec.id))
        if not isinstance(reply, ParamValue) or reply.result != ResultCode.OK or reply.param_type != spec.type:
            raise DeviceError(f"{session.port_name}: PARAM_GET {spec.name} answered {reply!r}")
        bits[spec.id] = reply.value_bits
        flags[spec.id] = reply.value_flags
        generation = reply.generation
    return BoardValues(bits, flags, generation)


class GenerationWatch:
    """A stream sink that remembers the parameter generation of the samples it sees."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._seen: set[int] = set()
        self.samples = 0

    def __call__(self, item: Received) -> None:
        if isinstance(item.message, Sample):
            with self._cond:
                self.samples += 1
                self._seen.add(item.message.param_generation)
                self._cond.notify_all()

    def wait_for(self, generation: int, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while generation not in self._seen:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return True


def sampling(session: DeviceSession) -> bool:
    """Whether the board's SAMPLE stream runs now."""
    status = session.request(StatusRequest())
    return isinstance(status, Status) and bool(status.status_flags & StatusFlag.SAMPLING)


@contextlib.contextmanager
def sample_stream(session: DeviceSession) -> Iterator[None]:
    """The SAMPLE stream running inside the block: started if it was off, and then stopped again."""
    was_running = sampling(session)
    if not was_running:
        session.request(StreamStart(streams=int(StreamMask.SAMPLE)))
    try:
        yield
    finally:
        if not was_running and session.alive:
            session.request(StreamStop(streams=int(StreamMask.SAMPLE)))


def confirm_generation(session: DeviceSession, watch: GenerationWatch, generation: int, timeout_s: float) -> bool:
    """Watch the stream until a sample carries `generation` (running the SAMPLE stream meanwhile)."""
    with sample_stream(session):
        return watch.wait_for(generation, timeout_s)


@dataclass(frozen=True, slots=True)
class DescribedParam:
    """One parameter as the board describes it (PARAM_DESCRIBE) and its active value (PARAM_GET)."""

    description: ParamDescription
    value: ParamValue

    @property
    def type(self) -> ParamType:
        return ParamType(self.description.param_type)


def describe_table(session: DeviceSession) -> list[DescribedParam]:
    """Every parameter of the board's table, index 0..param_count-1, as the board describes it.

    An index below the DEVICE_INFO's param_count that the board does not describe (UNKNOWN_PARAM), or describes
    with a type the protocol has not, contradicts its own claim: DeviceClaimError naming param_count."""
    out = []
    count = session.info.param_count
    for index in range(count):
        d = session.request(ParamDescribe(index=index))
        if not isinstance(d, ParamDescription) or d.result != ResultCode.OK or d.param_type not in _TYPES:
            got = (
                f"type {d.param_type}"
                if isinstance(d, ParamDescription) and d.result == ResultCode.OK
                else _result_name(d)
            )
            raise DeviceClaimError(
                f"{session.port_name}: the board's DEVICE_INFO says param_count = {count}, but PARAM_DESCRIBE of "
                f"index {index} answered {got}",
                "param_count",
                count,
                in_stream=False,
            )
        v = session.request(ParamGet(param_id=d.param_id))
        if not isinstance(v, ParamValue) or v.result != ResultCode.OK:
            raise DeviceClaimError(
                f"{session.port_name}: the board describes parameter {d.param_id} ({d.name}) at index {index}, but "
                f"PARAM_GET of it answered {_result_name(v)}",
                "param_id",
                d.param_id,
                in_stream=False,
            )
        out.append(DescribedParam(d, v))
    return out


_TYPES = {int(t) for t in ParamType}


def _result_name(reply: object) -> str:
    result = getattr(reply, "result", None)
    if result is None:
        return type(reply).__name__
    return ResultCode(result).name if result in {int(r) for r in ResultCode} else f"result {result}"
