"""Every fault the simulator injects, seen from the host side of the serial port."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import serial

from hilstation.errors import UsageError
from hilstation.protocol.messages import DeviceInfo, Hello, NackReason, Status, StatusRequest, StreamStart
from hilstation.sim.options import parse_sim_url
from tests.helpers import unplug_all
from tests.sim.client import Client, pump_checking_real_time, pump_checking_the_clock
from tests.sim.conftest import sim_url


def connect(url: str) -> Client:
    c = Client(url)
    c.request(Hello(proto_major=1))
    c.request(StreamStart(streams=3))
    return c


def gap_loss(seqs: list[int]) -> int:
    return (seqs[-1] - seqs[0] + 1) - len(seqs)


def test_corruption_is_caught_and_counted_exactly(tmp_path: Path) -> None:
    c = connect(sim_url(tmp_path, corrupt="2e-4"))
    c.pump_samples(5000)
    link = c.port.device.link.stats
    seqs = [s.sample_seq for s in c.seen.samples]
    assert link.bytes_corrupted > 10
    assert c.decoder.stats.crc + c.decoder.stats.framing > 0
    assert len(seqs) == link.samples_delivered  # the host kept exactly the intact frames
    assert gap_loss(seqs) > 0
    assert seqs == sorted(set(seqs))  # nothing duplicated, nothing out of order
    assert c.port.device.counters.samples_dropped == 0  # link damage is not the device's doing


def test_dropped_bytes_lose_frames_not_sync(tmp_path: Path) -> None:
    c = connect(sim_url(tmp_path, drop="1e-4"))
    c.pump_samples(5000)
    link = c.port.device.link.stats
    seqs = [s.sample_seq for s in c.seen.samples]
    assert link.bytes_dropped > 5
    assert len(seqs) == link.samples_delivered
    assert 0 < gap_loss(seqs) <= 2 * link.bytes_dropped  # a lost byte costs at most its frame and the next


def test_corrupted_requests_are_retried_and_counted(tmp_path: Path) -> None:
    c = Client(sim_url(tmp_path, corrupt_rx="0.02"))
    c.request(Hello(proto_major=1), timeout_s=0.1, retries=20)
    answered = 0
    for _ in range(40):
        try:
            c.request(StatusRequest(), timeout_s=0.05, retries=10)
            answered += 1
        except TimeoutError:
            pass
    assert answered == 40  # retries of the identical frame always get through in the end
    final = c.request(StatusRequest(), timeout_s=0.05, retries=30)
    assert isinstance(final, Status) and final.rx_crc_errors + final.rx_framing_errors > 0


def test_device_drops_are_reported_in_status_and_match_the_gaps(tmp_path: Path) -> None:
    c = connect(sim_url(tmp_path, device_drop="0.01"))
    c.pump_samples(6000)
    status = c.request(StatusRequest())
    assert isinstance(status, Status)
    seqs = [s.sample_seq for s in c.seen.samples]
    assert 20 < status.samples_dropped < 120  # ~1% of ~6000
    in_window = sum(1 for s in range(seqs[0], seqs[-1] + 1)) - len(seqs)
    assert in_window == gap_loss(seqs) <= status.samples_dropped


def test_disconnect_errors_out_and_the_board_comes_back(tmp_path: Path) -> None:
    url = sim_url(tmp_path, disconnect="3:2")
    c = connect(url)
    with pytest.raises(serial.SerialException):
        c.pump_samples(10_000)  # the link goes down at 3 s, long before 100 s of samples
    before = [s.sample_seq for s in c.seen.samples]
    refused = 0
    for _ in range(20):
        try:
            c2 = Client(url)
            break
        except Exception:  # the port is gone until the outage ends
            refused += 1
    else:
        pytest.fail("the board never came back")
    assert refused >= 1
    assert isinstance(c2.request(Hello(proto_major=1)), DeviceInfo)
    after = c2.pump_samples(100)
    gap = after[0].sample_seq - before[-1] - 1
    assert 180 <= gap <= 230  # ~2 s at 100 Hz: the MCU kept sampling, the USB link lost it
    assert after[0].sample_seq > before[-1]  # the board did not reboot
    assert c2.port.device.link.stats.outages_started == 1


def test_slow_reader_makes_the_device_drop_and_count_never_block(tmp_path: Path) -> None:
    c = connect(sim_url(tmp_path, speed="20", slow_reader="1500"))
    # 40 s of device time; the stream needs 5.1 kB/s, the host takes 1.5 kB/s: 144 kB more than it reads, with
    # 82 kB of room (the host's OS buffer is 20 x 4 KiB at 20x real time, plus the board's 2 KiB)
    c.pump_for(2.0)
    status = c.request(StatusRequest(), timeout_s=3.0)
    assert isinstance(status, Status)
    assert status.samples_dropped > 500  # dropped and counted
    assert status.samples_produced >= 1500  # sampling never stopped (it never blocked)
    assert status.tx_highwater_bytes > 1500


def test_speed_runs_device_time_faster(tmp_path: Path) -> None:
    c = connect(sim_url(tmp_path, speed="25"))
    s1, s2 = pump_checking_the_clock(c, 0.8, speed=25)
    assert (s2.uptime_ms - s1.uptime_ms) / 1000 > 10 * 0.8  # and it ran: far more device time than wall time


def test_realtime_is_the_default(tmp_path: Path) -> None:
    c = Client(f"sim://?flash=none&name=rt{id(tmp_path)}")
    c.request(Hello(proto_major=1))
    c.request(StreamStart(streams=1))
    pump_checking_real_time(c, 0.5)


def test_same_seed_same_bytes(tmp_path: Path) -> None:
    def run() -> bytes:
        unplug_all()  # a new board with the same name, seed and options
        c = Client(sim_url(tmp_path, name="det", flash="none", corrupt="1e-4", seed=7))
        c.keep_raw = True
        c.request(Hello(proto_major=1))
        c.request(StreamStart(streams=3))
        c.pump_samples(3000)
        return bytes(c.raw)

    a, b = run(), run()
    assert len(a) > 100_000
    assert a[: min(len(a), len(b))] == b[: min(len(a), len(b))]


@pytest.mark.slow
def test_a_reset_restarts_the_mcu_while_the_link_stays_up(tmp_path: Path) -> None:
    c = connect(sim_url(tmp_path, reset="5"))
    with pytest.raises(TimeoutError):
        c.pump_samples(2000, timeout_s=3.0)  # the stream ends at the reset, 5 s in; no error on the port
    before = [s.sample_seq for s in c.seen.samples]
    assert 450 <= len(before) <= 500 and before == list(range(before[0], before[-1] + 1))
    nack = c.expect_nack(StatusRequest())  # a fresh boot wants a HELLO first (PROTOCOL.md 3)
    assert nack.reason == NackReason.WRONG_STATE
    assert any("parameters from" in log.text for log in c.seen.logs)  # the boot banner
    assert isinstance(c.request(Hello(proto_major=1)), DeviceInfo)
    c.request(StreamStart(streams=3))
    after = c.pump_samples(100)
    assert after[0].sample_seq < before[-1]  # its counter restarted
    assert c.port.device.firmware.boots == 2 and c.port.device.link.stats.outages_started == 0


def test_reset_on_resets_the_mcu_a_set_time_after_the_request_that_started_the_stream(tmp_path: Path) -> None:
    # at speed=max time stands still until the stream runs: a reset at 3 s from power-on would come at once, one
    # 3 s after STREAM_START comes after 300 samples, whenever the host sent it
    c = connect(sim_url(tmp_path, reset_on="STREAM_START:1:3"))
    with pytest.raises(TimeoutError):
        c.pump_samples(2000, timeout_s=3.0)
    before = [s.sample_seq for s in c.seen.samples]
    assert 290 <= len(before) <= 300 and before == list(range(before[0], before[-1] + 1))
    assert c.port.device.firmware.boots == 2
    assert isinstance(c.request(Hello(proto_major=1)), DeviceInfo)
    c.request(StreamStart(streams=3))  # the second STREAM_START: the fault is the first one's only
    c.pump_samples(1000)
    assert c.port.device.firmware.boots == 2


@pytest.mark.parametrize("text", ["STREAM_START:1", "NOPE:1:3", "STREAM_START:0:3", "STREAM_START:1:-1", "a:b:c"])
def test_a_malformed_reset_on_is_one_clear_error(text: str) -> None:
    with pytest.raises(UsageError, match="reset_on needs"):
        parse_sim_url(f"sim://?reset_on={text}")


def _board_after(url: str, t_s: float) -> dict[str, object]:
    """What a streaming board is at simulated time t_s: its counters, sequence numbers and next readings."""
    c = connect(url)
    device = c.port.device
    with device.lock:
        device.link.advance(round(t_s * 1e6))
        fw = device.firmware
        state = {
            "sample_seq": fw.sample_seq,
            "frame_seq": fw.seq,
            "next_sample_us": fw.next_sample_us,
            "next_status_us": fw.next_status_us,
            **dataclasses.asdict(fw.counters),
            "next_gyro": fw.sensors.next_block(50).gyro_raw_lsb.tolist(),
            "filter": fw.chain.process(np.zeros((5, 3), np.int16), np.tile([0, 0, 256], (5, 1))).pitch_deg.tolist(),
        }
    c.close()
    return state


@pytest.mark.slow
def test_an_outage_at_max_speed_leaves_the_board_as_if_every_frame_had_been_sent(tmp_path: Path) -> None:
    # while the cable is out at speed=max, frames are counted as they are made instead of framed and thrown
    # away (a day-long outage took 4 minutes): the board comes out of it with the same samples, counters,
    # sequence numbers, sensor and filter state as a board whose host read every frame
    opts = {"seed": "7", "device_drop": "0.01"}
    cut = _board_after(sim_url(tmp_path, disconnect="5:3000", **opts), 3010.0)
    seen = _board_after(sim_url(tmp_path, **opts), 3010.0)
    assert cut == seen
    assert cut["samples_produced"] == 301_001 and 2000 < cut["device_dropped"] < 4000  # type: ignore[operator]
