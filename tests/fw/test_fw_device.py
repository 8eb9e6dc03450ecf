"""The C firmware core as a device on a pty, driven by the product's own DeviceSession.

Same wire behaviour as the Python simulator (hilstation/sim/firmware.py) where PROTOCOL.md agrees with it.
"""

from __future__ import annotations

import itertools
import os
import struct
import time
from pathlib import Path

import numpy as np
import pytest

from hilstation.device import DeviceNackError, DeviceSession
from hilstation.filters import FilterParams, run_chain
from hilstation.protocol import PARAM_SPECS, PARAMS_BY_NAME, SCHEMA_HASH, from_bits, staged_crc, to_bits
from hilstation.protocol.messages import (
    REBOOT_MAGIC,
    Ack,
    Capability,
    DeviceInfo,
    Hello,
    LoadDefaults,
    Nack,
    NackReason,
    ParamDescribe,
    ParamDescription,
    ParamFlag,
    ParamGet,
    ParamSet,
    ParamSetResult,
    ParamType,
    ParamValue,
    Reboot,
    ResultCode,
    SampleFlag,
    Save,
    SaveResult,
    Status,
    StatusFlag,
    StatusRequest,
    StreamStart,
    TxnBegin,
    TxnCommit,
    TxnResult,
)
from hilstation.sim import flash as flashlib
from tests.conftest import SUMMARY
from tests.fw.device import (
    HANDSHAKE_S,
    StreamLog,
    assert_paced_across_a_divider_change,
    paper_records,
    start_fw_host,
    stop_fw_host,
    write_sensor_file,
)
from tests.sim.client import Client

pytestmark = pytest.mark.waits  # the C device on a pty streams in real time

DEFAULT_UID = bytes.fromhex("485346572d484f535400000000000001")


def _session(path: str, log: StreamLog | None = None) -> DeviceSession:
    return DeviceSession(path, on_stream=log, handshake_timeout_s=HANDSHAKE_S)


def _spec_bits(name: str, value: float) -> tuple[int, ParamType, int]:
    spec = PARAMS_BY_NAME[name]
    return spec.id, spec.type, to_bits(spec.type, value)


def _set_raw(s: DeviceSession, pid: int, ptype: int, bits: int) -> ParamSetResult:
    reply = s.request(ParamSet(param_id=pid, param_type=ptype, value_bits=bits))
    assert isinstance(reply, ParamSetResult)
    return reply


def _set(s: DeviceSession, name: str, value: float) -> ParamSetResult:
    return _set_raw(s, *_spec_bits(name, value))


def _get(s: DeviceSession, name: str) -> ParamValue:
    reply = s.request(ParamGet(param_id=PARAMS_BY_NAME[name].id))
    assert isinstance(reply, ParamValue) and reply.result == ResultCode.OK
    return reply


def _status(s: DeviceSession) -> Status:
    reply = s.request(StatusRequest())
    assert isinstance(reply, Status)
    return reply


def test_handshake_describes_the_c_device(fw_device: str) -> None:
    with _session(fw_device) as s:
        info = s.info
        assert info.proto_major == 1 and info.schema_hash == SCHEMA_HASH
        assert (info.fw_major, info.fw_minor, info.fw_patch) == (0, 1, 0)
        assert info.board_name == "hs_fw_host"
        assert info.device_uid == DEFAULT_UID
        assert info.param_count == len(PARAM_SPECS) and info.tx_buffer_bytes == 2048
        assert info.sample_period_us == 10_000
        assert info.capabilities & Capability.SIMULATED and info.capabilities & Capability.TRANSACTIONS
        assert (info.gyro_part, info.accel_part, info.gyro_chip_id, info.accel_chip_id) == (1, 2, 0x69, 0xE5)
        assert info.gyro_lsb_per_dps == 14.375 and info.accel_lsb_per_g == 256.0
        assert info.temp_lsb_per_degc == 280.0
        assert info.temp_offset_degc == float(np.float32(35.0 + 13200.0 / 280.0))
        status = _status(s)
        # PROTOCOL.md 5.4: a blank flash means defaults and FLASH_ERROR
        assert status.flash_slot == 255 and status.status_flags & StatusFlag.FLASH_ERROR
        assert status.rx_frames_ok >= 2 and status.nacks_sent == 0


def test_uid_option(fw_host_binary: Path) -> None:
    uid = bytes(range(0xF0, 0x100))
    path, proc = start_fw_host(fw_host_binary, uid=uid)
    try:
        with _session(path) as s:
            assert s.info.device_uid == uid
    finally:
        assert stop_fw_host(proc) == 0


def test_every_parameter_reads_its_schema_default_and_description(fw_device: str) -> None:
    with _session(fw_device) as s:
        for index, spec in enumerate(PARAM_SPECS):
            value = _get(s, spec.name)
            assert (value.param_type, value.value_bits, value.generation, value.value_flags) == (
                spec.type,
                spec.default_bits,
                0,
                0,
            ), spec.name
            d = s.request(ParamDescribe(index=index))
            assert isinstance(d, ParamDescription) and d.result == ResultCode.OK
            assert (d.param_id, d.name, d.unit, d.param_type, int(d.param_flags)) == (
                spec.id,
                spec.name,
                spec.unit,
                spec.type,
                int(spec.flags),
            )
            assert (d.min_bits, d.max_bits, d.default_bits) == (spec.min_bits, spec.max_bits, spec.default_bits)
        past = s.request(ParamDescribe(index=len(PARAM_SPECS)))
        assert isinstance(past, ParamDescription) and past.result == ResultCode.UNKNOWN_PARAM
        unknown = s.request(ParamGet(param_id=999))
        assert isinstance(unknown, ParamValue) and unknown.result == ResultCode.UNKNOWN_PARAM


def test_param_set_refusals_carry_result_codes(fw_device: str) -> None:
    with _session(fw_device) as s:
        r = _set(s, "gyro_median_len", 32)
        assert (r.result, r.value_bits, r.generation, r.staged) == (ResultCode.OUT_OF_RANGE, 5, 0, 0)
        pid, _, _ = _spec_bits("cf_b", 0.0)
        r = _set_raw(s, pid, ParamType.F32, 0x7FC00000)  # NaN
        assert r.result == ResultCode.OUT_OF_RANGE
        assert r.value_bits == PARAMS_BY_NAME["cf_b"].default_bits
        r = _set(s, "base_rate_hz", 1000)
        assert (r.result, r.value_bits) == (ResultCode.READ_ONLY, 1000)
        r = _set_raw(s, 999, ParamType.U32, 1)
        assert (r.result, r.param_type) == (ResultCode.UNKNOWN_PARAM, 0)
        r = _set_raw(s, pid, ParamType.U32, 1)
        assert (r.result, r.param_type) == (ResultCode.WRONG_TYPE, ParamType.F32)
        assert _get(s, "cf_b").generation == 0  # no refusal changed anything
        ok = _set(s, "gyro_median_len", 7)
        assert (ok.result, ok.value_bits, ok.generation) == (ResultCode.OK, 7, 1)
        assert _set(s, "gyro_median_len", 7).generation == 1  # the same value: no new generation
        assert _get(s, "gyro_median_len").value_flags == 2  # differs from flash
        # a device -> host type is refused outright
        with pytest.raises(DeviceNackError) as err:
            s.request(Status())
        assert err.value.reason == NackReason.NOT_A_REQUEST


def test_frames_refused_before_hello_and_with_bad_headers(fw_host_binary: Path) -> None:
    path, proc = start_fw_host(fw_host_binary, wait_ready=False)
    client = Client(path)
    try:
        # the device ignores everything while it boots; the retries of request() wait that out
        nack = client.request(ParamGet(param_id=1), timeout_s=0.5, retries=20)
        assert isinstance(nack, Nack) and nack.reason == NackReason.WRONG_STATE
        info = client.request(Hello(proto_major=1))
        assert isinstance(info, DeviceInfo)
        bad_version = client.request_raw_nack(bytes([2, 0x22, 0, 0x34, 0x12, 0, 0]) + b"\x01\x00")
        assert bad_version.reason == NackReason.BAD_VERSION and bad_version.detail == 0x0102
        unknown = client.request_raw_nack(bytes([1, 0x7E, 0, 0x35, 0x12, 0, 0]))
        assert unknown.reason == NackReason.UNKNOWN_TYPE and unknown.request_type == 0x7E
        client.send_raw(bytes([0x0C, *range(1, 12), 0]))  # 11 bytes, CRC wrong: counted, never answered
        client.send_raw(b"\x03\x01\x02\x00")  # too short: a framing error
        status = client.request(StatusRequest(), seq=0x5000)
        assert isinstance(status, Status)
        assert (status.rx_bad_version, status.rx_unknown_type, status.rx_crc_errors) == (1, 1, 1)
        assert status.rx_framing_errors == 1 and status.nacks_sent >= 3  # WRONG_STATE retries included
        # a retry (same seq and payload) gets the cached reply, not a second execution: a fresh STATUS
        # would count the retry frame itself in rx_frames_ok
        again = client.request(StatusRequest(), seq=0x5000)
        assert again == status
        fresh = client.request(StatusRequest())
        assert isinstance(fresh, Status) and fresh.rx_frames_ok == status.rx_frames_ok + 2
    finally:
        client.close()
        assert stop_fw_host(proc) == 0


def test_transaction_applies_at_once_between_samples(fw_device: str) -> None:
    log = StreamLog()
    with _session(fw_device, log) as s:
        ack = s.request(StreamStart(streams=1))
        assert isinstance(ack, Ack) and ack.detail == 1
        log.wait_samples(20)
        begin = s.request(TxnBegin(txn_id=0x4242))
        assert isinstance(begin, TxnResult) and begin.result == ResultCode.OK
        other = s.request(TxnBegin(txn_id=0x4243))
        assert isinstance(other, TxnResult) and other.result == ResultCode.TRANSACTION_OPEN
        staged = {}
        for name, value in (("cf_b", 0.95), ("gyro_avg_len", 9)):
            r = _set(s, name, value)
            assert r.result == ResultCode.OK and r.staged == 1 and r.generation == 0
            pid, ptype, bits = _spec_bits(name, value)
            staged[pid] = (ptype, bits)
        held = _get(s, "cf_b")
        assert held.value_bits == PARAMS_BY_NAME["cf_b"].default_bits and held.value_flags & 1
        busy = s.request(Save())
        assert isinstance(busy, SaveResult) and busy.result == ResultCode.BUSY
        wrong = s.request(TxnCommit(txn_id=0x4242, staged_crc=staged_crc(staged) ^ 1))
        assert isinstance(wrong, TxnResult) and wrong.result == ResultCode.CRC_MISMATCH
        assert wrong.staged_crc == staged_crc(staged)  # the device computed the same CRC
        assert _status(s).status_flags & StatusFlag.TXN_OPEN  # still open
        done = s.request(TxnCommit(txn_id=0x4242, staged_crc=staged_crc(staged)))
        assert isinstance(done, TxnResult)
        assert (done.result, done.staged_count, done.generation) == (ResultCode.OK, 2, 1)
        again = s.request(TxnCommit(txn_id=0x4242, staged_crc=staged_crc(staged)))
        assert isinstance(again, TxnResult) and (again.result, again.staged_count, again.generation) == (
            ResultCode.OK,
            2,
            1,
        )
        log.wait(lambda lg: sum(x.param_generation == 1 for x in lg.samples) >= 20, 30.0, "new-generation samples")
        samples = list(log.samples)
    old = [x.sample_seq for x in samples if x.param_generation == 0]
    new = [x for x in samples if x.param_generation == 1]
    assert max(old) + 1 == new[0].sample_seq  # one boundary, no mixing
    assert all(b.sample_seq == a.sample_seq + 1 for a, b in itertools.pairwise(samples))
    assert new[0].sample_flags & SampleFlag.FILTER_RESET  # gyro_avg_len changed: the chain restarted
    assert not any(x.sample_flags & SampleFlag.FILTER_RESET for x in new[1:])
    assert all(x.sample_flags & SampleFlag.PARAMS_DIRTY for x in new)
    assert not any(x.sample_flags & SampleFlag.PARAMS_DIRTY for x in samples if x.param_generation == 0)


def test_save_reboot_and_the_values_come_back(fw_host_binary: Path, tmp_path: Path) -> None:
    flash_file = tmp_path / "flash.bin"
    path, proc = start_fw_host(fw_host_binary, flash=flash_file)
    log = StreamLog()
    try:
        with _session(path, log) as s:
            assert _set(s, "cf_b", 0.97).result == ResultCode.OK
            assert _set(s, "gyro_avg_len", 11).result == ResultCode.OK
            saved = s.request(Save())
            assert isinstance(saved, SaveResult) and saved.result == ResultCode.OK
            assert (saved.slot, saved.save_counter, saved.generation) == (0, 1, 2)
            status = _status(s)
            assert status.flash_slot == 0 and not status.status_flags & (
                StatusFlag.FLASH_ERROR | StatusFlag.PARAMS_DIRTY
            )
            # the file is the Python simulator's format: flash.py reads what the C store wrote
            newest = flashlib.load_newest(flashlib.FileFlash(flash_file), SCHEMA_HASH)
            assert newest is not None and newest[0] == 0 and newest[1].save_counter == 1
            assert newest[1].values[PARAMS_BY_NAME["gyro_avg_len"].id] == 11
            assert from_bits(ParamType.F32, newest[1].values[PARAMS_BY_NAME["cf_b"].id]) == pytest.approx(0.97)
            sector = flash_file.read_bytes()[:4096]
            persisted = sum(1 for spec in PARAM_SPECS if spec.flags & ParamFlag.PERSIST)  # 15 in schema 0xA23D40C2
            assert struct.unpack_from("<I", sector, 14 + 6 * persisted)[0] == saved.image_crc
            old_boot = s.info.boot_id
            ack = s.request(Reboot(magic=REBOOT_MAGIC))
            assert isinstance(ack, Ack) and ack.result == ResultCode.OK
            log.wait(lambda lg: any("boot" in m.text for m in lg.logs), 30.0, "the boot LOG after REBOOT")
            assert "flash slot A (save 1)" in log.logs[-1].text
            info = s.request(Hello(proto_major=1))  # the rebooted device wants a new HELLO
            assert isinstance(info, DeviceInfo)
            assert _get(s, "gyro_avg_len").value_bits == 11
            cf_b = _get(s, "cf_b")
            assert from_bits(ParamType.F32, cf_b.value_bits) == pytest.approx(0.97)
            assert (cf_b.generation, cf_b.value_flags) == (0, 0)  # a fresh boot, and equal to flash
            # the next boot, by the device's own count (not by an uptime against the wall clock, which a
            # loaded machine stretches): hs_fw_host counts its boot id on at each REBOOT
            assert info.boot_id == ((old_boot + 1) % 2**32 or 1), (old_boot, info.boot_id)
    finally:
        assert stop_fw_host(proc) == 0
    # a second process, and the image the Python store writes, load the same way
    flashlib.save(flashlib.FileFlash(flash_file), SCHEMA_HASH, {PARAMS_BY_NAME["gyro_avg_len"].id: 13})
    path, proc = start_fw_host(fw_host_binary, flash=flash_file)
    try:
        with _session(path) as s:
            assert _get(s, "gyro_avg_len").value_bits == 13
            assert _get(s, "cf_b").value_bits == PARAMS_BY_NAME["cf_b"].default_bits  # missing: default
            assert _status(s).flash_slot == 1
    finally:
        assert stop_fw_host(proc) == 0


def test_load_defaults(fw_device: str) -> None:
    with _session(fw_device) as s:
        assert _set(s, "accel_median_len", 9).generation == 1
        assert _set(s, "gyro_bias_x_dps", 0.25).generation == 2
        ack = s.request(LoadDefaults())
        assert isinstance(ack, Ack) and (ack.result, ack.detail) == (ResultCode.OK, 3)
        for name in ("accel_median_len", "gyro_bias_x_dps"):
            value = _get(s, name)
            assert value.value_bits == PARAMS_BY_NAME[name].default_bits and value.value_flags == 0
        again = s.request(LoadDefaults())
        assert isinstance(again, Ack) and again.detail == 3  # nothing changed: no generation step
        s.request(TxnBegin(txn_id=7))
        busy = s.request(LoadDefaults())
        assert isinstance(busy, Ack) and busy.result == ResultCode.BUSY


@pytest.mark.slow
def test_streams_at_the_sample_rate_without_gaps(fw_device: str) -> None:
    log = StreamLog()
    with _session(fw_device, log) as s:
        s.request(StreamStart(streams=3))
        log.wait_samples(300)
        log.wait(lambda lg: len(lg.statuses) >= 2, 30.0, "two STATUS frames")
        r = _set(s, "sample_rate_divider", 5)
        assert r.result == ResultCode.OK
        log.wait(lambda lg: sum(x.param_generation == 1 for x in lg.samples) >= 100, 30.0, "200 Hz samples")
        samples = list(log.samples)
        statuses = list(log.statuses)
    seqs = [x.sample_seq for x in samples]
    assert_paced_across_a_divider_change(samples)
    assert all(st.uptime_ms % 1000 == 0 for st in statuses)  # at every whole second of uptime
    assert all(st.status_flags & StatusFlag.SAMPLING and st.samples_dropped == 0 for st in statuses)
    assert statuses[-1].samples_produced >= seqs[0]


def test_device_time_follows_the_wall_clock(fw_device: str) -> None:
    """Each uptime is read between two wall-clock readings, so the device's interval must lie between the
    shortest and the longest wall interval those allow, whatever a loaded machine does to the round trips
    (a fixed tolerance around one wall interval would fail when a reply is slow)."""
    with _session(fw_device) as s:
        t0_before = time.monotonic()
        first = _status(s).uptime_ms
        t0_after = time.monotonic()
        time.sleep(2.0)  # the interval being measured, not a synchronisation
        t1_before = time.monotonic()
        last = _status(s).uptime_ms
        t1_after = time.monotonic()
    device_s = (last - first) / 1000
    # uptime_ms is whole milliseconds, truncated: 1 ms either way
    assert t1_before - t0_after - 0.001 <= device_s <= t1_after - t0_before + 0.001, (
        device_s,
        t1_before - t0_after,
        t1_after - t0_before,
    )


@pytest.mark.slow
def test_pipe_input_ends_and_the_device_keeps_answering(fw_host_binary: Path) -> None:
    block = paper_records(200)
    records = np.hstack([block.gyro_raw_lsb, block.accel_raw_lsb, block.temp_raw_lsb[:, None]]).astype("<i2")
    path, proc = start_fw_host(fw_host_binary, sensors=records.tobytes())
    log = StreamLog()
    try:
        with _session(path, log) as s:
            s.request(StreamStart(streams=3))
            log.wait(lambda lg: any(x.sample_seq == 199 for x in lg.samples), 30.0, "the last record's sample")
            n = len(log.statuses)
            log.wait(lambda lg: len(lg.statuses) >= n + 2, 30.0, "two more STATUS frames")
            assert _status(s).samples_produced == 200  # no more samples after the pipe ended
            last = log.samples[-1]
            assert last.sample_seq == 199 and last.gyro_raw_lsb == tuple(block.gyro_raw_lsb[199].tolist())
    finally:
        assert stop_fw_host(proc) == 0


def test_host_closing_the_pty_does_not_stop_the_device(fw_host_binary: Path, tmp_path: Path) -> None:
    link = tmp_path / "ttyIMU"
    path, proc = start_fw_host(fw_host_binary, link=link)
    try:
        assert path == str(link) and os.readlink(link).startswith("/dev/pts/")
        for _ in range(3):
            with _session(path) as s:
                assert _set(s, "gyro_avg_len", 6).result == ResultCode.OK
            assert proc.poll() is None
    finally:
        assert stop_fw_host(proc) == 0  # SIGTERM: a clean exit
    assert not link.exists()


def _cross_check(build: Path, tmp_path: Path, *, fault: bool) -> tuple[float, int]:
    """Largest pitch/roll difference between the C device and the Python chain on the same raw counts."""
    n = 3000
    block = paper_records(n)
    sensors = write_sensor_file(tmp_path / "paper.rec", block.gyro_raw_lsb, block.accel_raw_lsb, block.temp_raw_lsb)
    d = {spec.name: from_bits(spec.type, spec.default_bits) for spec in PARAM_SPECS}
    params = FilterParams(
        b=float(d["cf_b"]),
        gyro_median_len=int(d["gyro_median_len"]),
        gyro_avg_len=int(d["gyro_avg_len"]),
        accel_median_len=int(d["accel_median_len"]),
        accel_avg_len=int(d["accel_avg_len"]),
        ts_s=int(d["sample_rate_divider"]) / 1000.0,
    )
    ref = run_chain(params, block.gyro_raw_lsb, block.accel_raw_lsb)
    path, proc = start_fw_host(build, sensors=sensors, speed=10.0, fault_filter=fault)
    log = StreamLog()
    try:
        with _session(path, log) as s:
            s.request(StreamStart(streams=1))
            log.wait(lambda lg: bool(lg.samples) and lg.samples[-1].sample_seq >= n - 1, 60.0, "3000 samples")
            samples = [x for x in log.samples if x.sample_seq < n]
    finally:
        assert stop_fw_host(proc) == 0
    assert len(samples) > n // 2
    seq = np.array([x.sample_seq for x in samples])
    # the device read record sample_seq for sample sample_seq
    assert np.array_equal(np.array([x.gyro_raw_lsb for x in samples]), block.gyro_raw_lsb[seq])
    assert np.array_equal(np.array([x.accel_raw_lsb for x in samples]), block.accel_raw_lsb[seq])
    assert np.array_equal(np.array([x.temp_raw_lsb for x in samples]), block.temp_raw_lsb[seq])
    pitch = np.array([x.pitch_deg for x in samples], dtype=np.float64)
    roll = np.array([x.roll_deg for x in samples], dtype=np.float64)
    worst = max(
        float(np.max(np.abs(pitch - ref.pitch_deg[seq].astype(np.float64)))),
        float(np.max(np.abs(roll - ref.roll_deg[seq].astype(np.float64)))),
    )
    return worst, len(samples)


@pytest.mark.slow
def test_c_device_filter_matches_the_python_chain(fw_host_binary: Path, tmp_path: Path) -> None:
    worst, count = _cross_check(fw_host_binary, tmp_path, fault=False)
    assert worst < 1e-3
    SUMMARY.append(
        f"C firmware device (hs_fw_host) vs Python chain on {count} streamed samples: "
        f"largest pitch/roll difference {worst:.2g} deg (tolerance 1e-3)"
    )


@pytest.mark.slow
def test_a_wrong_device_filter_is_caught(fw_host_binary: Path, tmp_path: Path) -> None:
    worst, _ = _cross_check(fw_host_binary, tmp_path, fault=True)
    assert worst > 1e-2  # b - 0.01 is far outside the tolerance
