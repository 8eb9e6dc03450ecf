"""DeviceSession against the simulated board (sim://) and against hand-made peers on a real pty."""

from __future__ import annotations

import os
import re
import threading
import time
import tty
from collections.abc import Callable, Iterator
from dataclasses import replace

import pytest

from hilstation.device import (
    DeviceClaimError,
    DeviceSession,
    DeviceTimeoutError,
    LinkLostError,
    ProtocolMismatchError,
)
from hilstation.device.collect import StreamCollector
from hilstation.device.params import describe_table, read_values
from hilstation.protocol import (
    PARAM_SPECS,
    PARAMS_BY_ID,
    SCHEMA_HASH,
    Message,
    MessageDecoder,
    Received,
    encode_message,
)
from hilstation.protocol.messages import (
    DeviceInfo,
    FrameFlag,
    Hello,
    ParamDescribe,
    ParamDescription,
    ResultCode,
    Sample,
    Status,
    StatusRequest,
    StreamStart,
)
from tests.conftest import SimProcess, poll_until
from tests.helpers import unplug_all


@pytest.fixture(autouse=True)
def _fresh_bench() -> Iterator[None]:
    yield
    unplug_all()


def test_handshake_and_requests() -> None:
    with DeviceSession("sim://?speed=max&flash=none&name=s1") as s:
        assert s.info.schema_hash == SCHEMA_HASH
        assert isinstance(s.request(StatusRequest()), Status)


def test_stream_frames_keep_flowing_while_requests_wait() -> None:
    seen: list[int] = []
    lock = threading.Lock()

    def sink(item: Received) -> None:
        if isinstance(item.message, Sample):
            with lock:
                seen.append(item.message.sample_seq)

    with DeviceSession("sim://?speed=20&flash=none&name=s2", on_stream=sink) as s:
        s.request(StreamStart(streams=1))
        for _ in range(30):
            s.request(StatusRequest())
        poll_until(lambda: len(seen) > 100, 60, "100 samples")
    assert len(seen) > 100
    assert seen == list(range(seen[0], seen[0] + len(seen)))  # not one sample lost around the requests


def test_retries_get_through_a_noisy_link() -> None:
    with DeviceSession("sim://?speed=max&flash=none&name=s3&corrupt_rx=0.03", handshake_timeout_s=5) as s:
        for _ in range(30):
            assert isinstance(s.request(StatusRequest(), retries=8, timeout_s=0.1), Status)


def test_a_silent_port_times_out_with_a_clear_message() -> None:
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        with pytest.raises(DeviceTimeoutError, match=r"no answer to HELLO from /dev/pts/.* within 0\.6 s"):
            DeviceSession(os.ttyname(slave), handshake_timeout_s=0.6)
    finally:
        os.close(master)
        os.close(slave)


def fake_board(
    info: DeviceInfo, answer: Callable[[Message], Message | None] | None = None
) -> tuple[str, threading.Event, list[int]]:
    """A pty peer that answers every HELLO with `info`, and other requests with `answer` (None: no reply)."""
    master, slave = os.openpty()
    tty.setraw(slave)
    stop = threading.Event()
    fds = [master, slave]

    def serve() -> None:
        dec = MessageDecoder()
        os.set_blocking(master, False)
        while not stop.is_set():
            try:
                data = os.read(master, 4096)
            except BlockingIOError:
                time.sleep(0.005)
                continue
            except OSError:
                return
            for item in dec.feed(data):
                if not isinstance(item, Received):
                    continue
                reply = info if isinstance(item.message, Hello) else answer(item.message) if answer else None
                if reply is not None:
                    os.write(master, encode_message(reply, seq=1, ack_seq=item.header.seq, flags=FrameFlag.REPLY))

    threading.Thread(target=serve, daemon=True).start()
    return os.ttyname(slave), stop, fds


def good_info() -> DeviceInfo:
    return DeviceInfo(
        proto_major=1,
        proto_minor=0,
        schema_hash=SCHEMA_HASH,
        sample_period_us=10000,
        param_count=len(PARAM_SPECS),
        gyro_lsb_per_dps=14.375,
        accel_lsb_per_g=256.0,
        board_name="fake",
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"proto_major": 2, "proto_minor": 3}, r"speaks protocol 2\.3, this hilstation speaks 1\.2"),
        ({"schema_hash": 0x12345678}, r"parameter schema 0x12345678, this hilstation has 0x"),
    ],
)
def test_mismatched_boards_are_refused_naming_both_sides(change: dict[str, int], message: str) -> None:
    path, stop, fds = fake_board(replace(good_info(), **change))
    try:
        with pytest.raises(ProtocolMismatchError, match=message):
            DeviceSession(path, handshake_timeout_s=2)
    finally:
        stop.set()
        for fd in fds:
            os.close(fd)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"sample_period_us": 0}, "sample_period_us = 0:"),
        ({"sample_period_us": 0xFFFFFFFF}, "sample_period_us = 4294967295:"),
        ({"param_count": 17}, "param_count = 17:"),
        ({"gyro_lsb_per_dps": float("nan")}, "gyro_lsb_per_dps = nan:"),
        ({"accel_lsb_per_g": 0.0}, "accel_lsb_per_g = 0:"),
    ],
)
def test_a_fake_board_that_claims_what_it_cannot_mean_is_refused_naming_the_field(
    change: dict[str, float], field: str
) -> None:
    # another implementation than the simulator: a pty peer that answers HELLO with the lie (issue 31, 5-9)
    path, stop, fds = fake_board(replace(good_info(), **change))
    try:
        with pytest.raises(DeviceClaimError) as e:
            DeviceSession(path, handshake_timeout_s=2)
        assert field in str(e.value) and "\n" not in str(e.value) and not e.value.in_stream
        assert e.value.field == field.split(" ", maxsplit=1)[0]
    finally:
        stop.set()
        for fd in fds:
            os.close(fd)


def test_a_board_whose_table_is_shorter_than_its_param_count_is_refused_naming_it() -> None:
    # probe's ParamType(0) ValueError (issue 31, 6): the UNKNOWN_PARAM of an index below param_count
    def answer(msg: Message) -> Message | None:
        if isinstance(msg, ParamDescribe):
            return ParamDescription(index=msg.index, result=ResultCode.UNKNOWN_PARAM)
        return None

    path, stop, fds = fake_board(good_info(), answer)
    try:
        with DeviceSession(path) as s, pytest.raises(DeviceClaimError) as e:
            describe_table(s)
        assert "param_count = 38, but PARAM_DESCRIBE of index 0 answered UNKNOWN_PARAM" in str(e.value)
        assert e.value.field == "param_count"
    finally:
        stop.set()
        for fd in fds:
            os.close(fd)


def test_a_matching_fake_board_is_accepted() -> None:
    path, stop, fds = fake_board(good_info())
    try:
        with DeviceSession(path) as s:
            assert s.info.board_name == "fake"
    finally:
        stop.set()
        for fd in fds:
            os.close(fd)


def test_an_unplugged_board_raises_link_lost() -> None:
    with DeviceSession("sim://?speed=max&flash=none&name=s4&disconnect=1:5") as s:
        s.request(StreamStart(streams=1))
        deadline = time.monotonic() + 10
        with pytest.raises(LinkLostError):
            while time.monotonic() < deadline:
                s.raise_if_lost()
                time.sleep(0.01)


@pytest.mark.parametrize("speed", ["max", pytest.param("1", marks=pytest.mark.slow)])
def test_opening_a_port_while_the_board_streams_is_not_a_link_error(sim_factory: type[SimProcess], speed: str) -> None:
    """A stream another program left running fills the pty; each new session starts inside a frame."""
    sim = sim_factory("--speed", speed, "--flash", "none")
    path = sim.next_path()
    with DeviceSession(path) as first:
        first.request(StreamStart(streams=3))  # and closed without STREAM_STOP: the board keeps sending
    lead_in = []
    for _ in range(8):
        collector = StreamCollector()
        with DeviceSession(path, on_stream=collector) as s:
            collector.wait_for_span(s, 1.0)
            assert s.stats.errors == 0, s.stats
            lead_in.append(s.stats.lead_in_bytes)
        seqs = [x.sample_seq for x in collector.samples]
        assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # nothing lost once the session listens
    assert all(0 <= n < 4096 for n in lead_in), lead_in


@pytest.mark.parametrize("seed", [1, 3, 4, 6])
def test_a_link_damaging_one_byte_in_a_hundred_still_connects(seed: int) -> None:
    # at 1e-2 about half of the longer frames arrive damaged: 4 attempts of PARAM_DESCRIBE or HELLO failed on
    # 2 of 4 seeds (issue 14); a request on a link seen damaging frames goes on being retried, backing off
    with DeviceSession(f"sim://?corrupt=1e-2&seed={seed}&speed=max") as s:
        values = read_values(s)
        assert len(values.bits) == len(PARAMS_BY_ID)
        assert s.stats.crc + s.stats.framing > 0  # the noise was there


def test_a_link_too_noisy_to_use_is_said_to_be() -> None:
    with pytest.raises(DeviceTimeoutError) as e:
        DeviceSession("sim://?corrupt=2e-1&seed=1&speed=max", handshake_timeout_s=0.5)
    text = str(e.value)
    assert "\n" not in text and "too noisy to use (check the cable, the baud rate and the ground)" in text
    assert re.search(r"the link damaged \d+ of \d+ frames meanwhile", text), text
