"""The simulated board's firmware, driven only through sim:// as a host would drive the real board."""

from __future__ import annotations

import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hilstation.filters import FilterParams, run_chain
from hilstation.protocol import (
    PARAM_SPECS,
    PARAMS_BY_NAME,
    SCHEMA_HASH,
    Header,
    encode_frame,
    encode_message,
    encode_payload,
    staged_crc,
    to_bits,
)
from hilstation.protocol.messages import (
    REBOOT_MAGIC,
    Ack,
    Capability,
    DeviceInfo,
    Hello,
    LoadDefaults,
    Log,
    NackReason,
    ParamDescribe,
    ParamDescription,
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
    StreamStop,
    TxnAbort,
    TxnBegin,
    TxnCommit,
    TxnResult,
)
from tests.sim.client import Client
from tests.sim.conftest import sim_url

ID = {name: spec.id for name, spec in PARAMS_BY_NAME.items()}


def f32_bits(x: float) -> int:
    return int(struct.unpack("<I", struct.pack("<f", x))[0])


def set_param(c: Client, name: str, value: float) -> ParamSetResult:
    spec = PARAMS_BY_NAME[name]
    reply = c.request(ParamSet(param_id=spec.id, param_type=spec.type, value_bits=to_bits(spec.type, value)))
    assert isinstance(reply, ParamSetResult)
    return reply


def get_param(c: Client, name: str) -> ParamValue:
    reply = c.request(ParamGet(param_id=ID[name]))
    assert isinstance(reply, ParamValue)
    return reply


def wait_for_boot(c: Client, *, since: int | None = None, timeout_s: float = 10.0) -> Log:
    """Read until the boot banner: after a REBOOT's ACK the old firmware may still answer for a moment."""
    start = len(c.seen.logs) if since is None else since
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        c.poll()
        banners = [log for log in c.seen.logs[start:] if "parameters from" in log.text]
        if banners:
            return banners[-1]
    raise TimeoutError("no boot banner")


def reconnect(url: str) -> Client:
    c = Client(url)
    for _ in range(50):  # the board takes boot_ms to answer after a reboot
        try:
            c.request(Hello(proto_major=1), timeout_s=0.2, retries=0)
            return c
        except TimeoutError:
            continue
    raise TimeoutError("board did not come back")


# -- handshake ---------------------------------------------------------------------------------------


def test_handshake_describes_the_board(client: Client, url: str) -> None:
    info = client.request(Hello(proto_major=1))
    assert isinstance(info, DeviceInfo)
    assert (info.proto_major, info.proto_minor) == (1, 2)
    assert info.boot_id != 0 and 300 <= info.uptime_ms < 60_000  # 1.1: this boot, and how long it has run
    assert info.schema_hash == SCHEMA_HASH
    assert info.sample_period_us == 10_000
    assert info.gyro_lsb_per_dps == 14.375 and info.accel_lsb_per_g == 256.0
    assert (info.gyro_chip_id, info.accel_chip_id) == (0x69, 0xE5)
    assert info.capabilities & Capability.SIMULATED and info.capabilities & Capability.TRANSACTIONS
    assert info.param_count == len(PARAM_SPECS)
    assert info.board_name.startswith("mbed-LPC1768")
    again = Client(url).request(Hello(proto_major=1))
    assert isinstance(again, DeviceInfo) and again.device_uid == info.device_uid  # same board, same id


def test_other_seed_is_another_board(tmp_path: Path) -> None:
    a = Client(sim_url(tmp_path, seed=1, name="a")).request(Hello(proto_major=1))
    b = Client(sim_url(tmp_path, seed=2, name="a")).request(Hello(proto_major=1))
    assert isinstance(a, DeviceInfo) and isinstance(b, DeviceInfo)
    assert a.device_uid != b.device_uid


def test_requests_before_hello_are_refused(url: str) -> None:
    c = Client(url)
    nack = c.expect_nack(StreamStart(streams=1))
    assert nack.reason == NackReason.WRONG_STATE
    assert isinstance(c.request(Hello(proto_major=1)), DeviceInfo)
    assert isinstance(c.request(StreamStart(streams=1)), Ack)


# -- every message type ------------------------------------------------------------------------------


def test_every_request_gets_its_documented_reply(client: Client) -> None:
    cases = [
        (StreamStart(streams=3), Ack),
        (StreamStop(streams=3), Ack),
        (StatusRequest(), Status),
        (ParamDescribe(index=0), ParamDescription),
        (ParamGet(param_id=1), ParamValue),
        (ParamSet(param_id=1, param_type=ParamType.F32, value_bits=f32_bits(0.98)), ParamSetResult),
        (TxnBegin(txn_id=7), TxnResult),
        (TxnAbort(txn_id=7), TxnResult),
        (TxnCommit(txn_id=7, staged_crc=0), TxnResult),
        (Save(), SaveResult),
        (LoadDefaults(), Ack),
        (Reboot(magic=REBOOT_MAGIC), Ack),
    ]
    for msg, reply_type in cases:
        reply = client.request(msg)
        assert isinstance(reply, reply_type), (msg, reply)


def test_streams_samples_and_status(streaming: Client) -> None:
    samples = streaming.pump_samples(350)
    seqs = [s.sample_seq for s in samples]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    times = np.diff([s.device_time_us for s in samples])
    assert set(times.tolist()) == {10_000}
    assert samples[0].sample_flags & SampleFlag.FILTER_RESET or samples[0].sample_seq > 0
    assert len(streaming.seen.statuses) >= 3
    st = streaming.seen.statuses[-1]
    assert st.status_flags & StatusFlag.SAMPLING
    assert st.samples_produced >= seqs[-1] - 100 and st.samples_dropped == 0
    assert st.uptime_ms % 1000 == 0  # at every whole second of uptime
    assert st.tx_highwater_bytes <= 2048
    streaming.request(StreamStop(streams=3))
    before = len(streaming.seen.samples)
    streaming.poll()
    streaming.poll()
    assert len(streaming.seen.samples) - before == 0


def test_stream_mask_is_checked(client: Client) -> None:
    reply = client.request(StreamStart(streams=0x80))
    assert isinstance(reply, Ack) and reply.result == ResultCode.BAD_ARGUMENT
    reply = client.request(StreamStart(streams=1))
    assert isinstance(reply, Ack) and reply.result == ResultCode.OK and reply.detail == 1


def test_device_filter_matches_the_host_chain(streaming: Client) -> None:
    samples = streaming.pump_samples(1500)
    gyro = np.array([s.gyro_raw_lsb for s in samples])
    accel = np.array([s.accel_raw_lsb for s in samples])
    device_pitch = np.array([s.pitch_deg for s in samples])
    host = run_chain(FilterParams(), gyro, accel)
    settled = slice(500, None)  # 5 s: the host started mid-stream, the windows and the CF have forgotten that
    assert np.max(np.abs(host.pitch_deg[settled] - device_pitch[settled])) < 1e-3


# -- parameters --------------------------------------------------------------------------------------


def test_describe_matches_the_schema(client: Client) -> None:
    for index, spec in enumerate(PARAM_SPECS):
        d = client.request(ParamDescribe(index=index))
        assert isinstance(d, ParamDescription)
        assert (d.result, d.param_id, d.name, d.unit, d.param_type) == (0, spec.id, spec.name, spec.unit, spec.type)
        assert (d.min_bits, d.max_bits, d.default_bits) == (spec.min_bits, spec.max_bits, spec.default_bits)
    past = client.request(ParamDescribe(index=len(PARAM_SPECS)))
    assert isinstance(past, ParamDescription) and past.result == ResultCode.UNKNOWN_PARAM


def test_parameter_validation_and_result_codes(client: Client) -> None:
    ok = set_param(client, "gyro_median_len", 7)
    assert (ok.result, ok.value_bits, ok.staged) == (ResultCode.OK, 7, 0)
    gen = ok.generation
    assert get_param(client, "gyro_median_len").value_bits == 7
    high = set_param(client, "gyro_median_len", 32)
    assert (high.result, high.value_bits, high.generation) == (ResultCode.OUT_OF_RANGE, 7, gen)
    nan = client.request(ParamSet(param_id=ID["cf_b"], param_type=ParamType.F32, value_bits=0x7FC00000))
    assert isinstance(nan, ParamSetResult) and nan.result == ResultCode.OUT_OF_RANGE
    ro = client.request(ParamSet(param_id=ID["base_rate_hz"], param_type=ParamType.U32, value_bits=500))
    assert isinstance(ro, ParamSetResult) and (ro.result, ro.value_bits) == (ResultCode.READ_ONLY, 1000)
    wrong = client.request(ParamSet(param_id=ID["cf_b"], param_type=ParamType.U32, value_bits=1))
    assert isinstance(wrong, ParamSetResult) and (wrong.result, wrong.param_type) == (ResultCode.WRONG_TYPE, 1)
    unknown = client.request(ParamSet(param_id=999, param_type=ParamType.U32, value_bits=1))
    assert isinstance(unknown, ParamSetResult) and (unknown.result, unknown.param_type) == (ResultCode.UNKNOWN_PARAM, 0)
    missing = client.request(ParamGet(param_id=999))
    assert isinstance(missing, ParamValue) and missing.result == ResultCode.UNKNOWN_PARAM
    same = set_param(client, "gyro_median_len", 7)
    assert same.generation == gen  # an unchanged value is no new generation


def test_change_takes_effect_between_samples(streaming: Client) -> None:
    streaming.pump_samples(50)
    result = set_param(streaming, "cf_b", 0.5)
    after = streaming.pump_samples(20)
    new = [s for s in streaming.seen.samples if s.param_generation == result.generation]
    old = [s for s in streaming.seen.samples if s.param_generation < result.generation]
    assert new and old
    assert max(s.sample_seq for s in old) + 1 == min(s.sample_seq for s in new)  # one boundary, no mixing
    assert after[-1].param_generation == result.generation


def test_window_change_restarts_the_filter(streaming: Client) -> None:
    streaming.pump_samples(20)
    result = set_param(streaming, "accel_avg_len", 9)
    first = next(s for s in streaming.pump_samples(20) if s.param_generation == result.generation)
    assert first.sample_flags & SampleFlag.FILTER_RESET


def test_divider_changes_the_rate(streaming: Client) -> None:
    set_param(streaming, "sample_rate_divider", 5)
    samples = streaming.pump_samples(50)[10:]
    assert set(np.diff([s.device_time_us for s in samples]).tolist()) == {5_000}
    info = streaming.request(Hello(proto_major=1))
    assert isinstance(info, DeviceInfo) and info.sample_period_us == 5_000


# -- transactions ------------------------------------------------------------------------------------


def staged_of(*pairs: tuple[str, float]) -> dict[int, tuple[ParamType, int]]:
    return {ID[n]: (PARAMS_BY_NAME[n].type, to_bits(PARAMS_BY_NAME[n].type, v)) for n, v in pairs}


def test_transaction_applies_all_at_once(streaming: Client) -> None:
    streaming.pump_samples(20)
    assert isinstance(r := streaming.request(TxnBegin(txn_id=42)), TxnResult) and r.result == ResultCode.OK
    gen0 = get_param(streaming, "cf_b").generation
    for name, value in (("cf_b", 0.99), ("gyro_avg_len", 3), ("gyro_bias_y_dps", 0.0042)):
        staged = set_param(streaming, name, value)
        assert staged.result == ResultCode.OK and staged.staged == 1
    value = get_param(streaming, "cf_b")
    assert value.value_bits == f32_bits(0.985) and value.value_flags & 1  # active unchanged, a new value staged
    wrong = streaming.request(TxnCommit(txn_id=42, staged_crc=0x12345678))
    assert isinstance(wrong, TxnResult) and wrong.result == ResultCode.CRC_MISMATCH
    crc = staged_crc(staged_of(("cf_b", 0.99), ("gyro_avg_len", 3), ("gyro_bias_y_dps", 0.0042)))
    assert wrong.staged_crc == crc  # the device says what it staged
    done = streaming.request(TxnCommit(txn_id=42, staged_crc=crc))
    assert isinstance(done, TxnResult) and (done.result, done.staged_count) == (ResultCode.OK, 3)
    assert done.generation == gen0 + 1  # one step for the whole set
    assert get_param(streaming, "cf_b").value_bits == f32_bits(0.99)
    again = streaming.request(TxnCommit(txn_id=42, staged_crc=crc))
    assert isinstance(again, TxnResult) and again.result == ResultCode.OK and again.generation == done.generation
    samples = streaming.pump_samples(10)
    assert samples[-1].param_generation == done.generation


def test_transaction_rules(client: Client) -> None:
    assert isinstance(r := client.request(TxnBegin(txn_id=0)), TxnResult) and r.result == ResultCode.BAD_ARGUMENT
    assert isinstance(r := client.request(TxnBegin(txn_id=5)), TxnResult) and r.result == ResultCode.OK
    assert isinstance(r := client.request(TxnBegin(txn_id=5)), TxnResult) and r.result == ResultCode.OK
    assert isinstance(r := client.request(TxnBegin(txn_id=6)), TxnResult) and r.result == ResultCode.TRANSACTION_OPEN
    assert isinstance(r := client.request(Save()), SaveResult) and r.result == ResultCode.BUSY
    assert isinstance(r := client.request(LoadDefaults()), Ack) and r.result == ResultCode.BUSY
    set_param(client, "cf_b", 0.9)
    assert isinstance(r := client.request(TxnAbort(txn_id=5)), TxnResult) and r.result == ResultCode.OK
    assert get_param(client, "cf_b").value_bits == f32_bits(0.985)
    assert isinstance(r := client.request(TxnAbort(txn_id=5)), TxnResult) and r.result == ResultCode.NO_TRANSACTION
    assert isinstance(r := client.request(TxnCommit(txn_id=9, staged_crc=0)), TxnResult)
    assert r.result == ResultCode.NO_TRANSACTION


def test_abandoned_transaction_times_out(streaming: Client) -> None:
    streaming.request(TxnBegin(txn_id=3))
    set_param(streaming, "cf_b", 0.9)
    streaming.pump_samples(700)  # 7 s of device time without a request
    assert any("transaction aborted" in log.text for log in streaming.seen.logs)
    assert isinstance(r := streaming.request(TxnCommit(txn_id=3, staged_crc=0)), TxnResult)
    assert r.result == ResultCode.NO_TRANSACTION


def test_identical_retry_is_answered_not_redone(client: Client) -> None:
    frame = encode_message(ParamSet(param_id=ID["gyro_avg_len"], param_type=ParamType.U32, value_bits=9), seq=777)
    client.send_raw(frame)
    client.send_raw(frame)
    replies: list[ParamSetResult] = []
    for _ in range(20):
        replies += [r.message for r in client.poll() if isinstance(r.message, ParamSetResult)]  # type: ignore[misc]
        if len(replies) == 2:
            break
    assert len(replies) == 2 and replies[0] == replies[1]
    assert get_param(client, "gyro_avg_len").generation == replies[0].generation


# -- flash -------------------------------------------------------------------------------------------


def test_save_survives_reboot_and_unsaved_changes_do_not(client: Client, url: str) -> None:
    set_param(client, "cf_b", 0.975)
    status = client.request(StatusRequest())
    assert isinstance(status, Status) and status.status_flags & StatusFlag.PARAMS_DIRTY
    saved = client.request(Save())
    assert isinstance(saved, SaveResult) and saved.result == ResultCode.OK and saved.save_counter == 1
    assert not get_param(client, "cf_b").value_flags & 2
    set_param(client, "gyro_median_len", 9)  # not saved
    assert isinstance(r := client.request(Reboot(magic=REBOOT_MAGIC)), Ack) and r.result == ResultCode.OK
    banner = wait_for_boot(client)
    assert "flash slot A (save 1)" in banner.text
    nack = client.expect_nack(StatusRequest())  # a rebooted board wants a new HELLO
    assert nack.reason == NackReason.WRONG_STATE
    c2 = reconnect(url)
    assert get_param(c2, "cf_b").value_bits == f32_bits(0.975)
    assert get_param(c2, "gyro_median_len").value_bits == 5


def test_reboot_needs_the_magic(client: Client) -> None:
    reply = client.request(Reboot(magic=1))
    assert isinstance(reply, Ack) and reply.result == ResultCode.BAD_ARGUMENT
    assert isinstance(client.request(StatusRequest()), Status)  # still up, no reboot


def test_saves_alternate_slots(client: Client) -> None:
    slots = []
    for i, b in enumerate((0.97, 0.96, 0.95)):
        set_param(client, "cf_b", b)
        r = client.request(Save())
        assert isinstance(r, SaveResult) and r.save_counter == i + 1
        slots.append(r.slot)
    assert slots == [0, 1, 0]


def test_power_cut_during_save_keeps_the_previous_parameters(tmp_path: Path) -> None:
    url = sim_url(tmp_path, power_cut_on_save=2)
    c = reconnect(url)
    set_param(c, "cf_b", 0.97)
    assert isinstance(r := c.request(Save()), SaveResult) and r.result == ResultCode.OK
    set_param(c, "cf_b", 0.91)
    logs_before = len(c.seen.logs)
    with pytest.raises(TimeoutError):
        c.request(Save(), timeout_s=0.3, retries=0)  # the power went: no reply
    assert "flash slot A (save 1)" in wait_for_boot(c, since=logs_before).text  # B is torn; A still holds 0.97
    c2 = reconnect(url)
    assert get_param(c2, "cf_b").value_bits == f32_bits(0.97)


def test_saved_parameters_survive_a_new_process(tmp_path: Path) -> None:
    flash = tmp_path / "board.flash"
    script = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).resolve().parents[2])!r})\n"
        "from tests.sim.client import Client\n"
        "from tests.sim.test_firmware_protocol import set_param\n"
        "from hilstation.protocol.messages import Hello, Save\n"
        f"c = Client('sim://?speed=max&name=proc&flash={flash}')\n"
        "c.request(Hello(proto_major=1)); set_param(c, 'accel_offset_z_g', 0.0123); c.request(Save())\n"
    )
    subprocess.run([sys.executable, "-c", script], check=True, timeout=60)
    c = reconnect(f"sim://?speed=max&name=proc&flash={flash}")
    assert get_param(c, "accel_offset_z_g").value_bits == f32_bits(0.0123)


def test_load_defaults(client: Client) -> None:
    set_param(client, "gyro_bias_x_dps", 1.5)
    reply = client.request(LoadDefaults())
    assert isinstance(reply, Ack) and reply.result == ResultCode.OK
    assert get_param(client, "gyro_bias_x_dps").value_bits == 0
    assert reply.detail == get_param(client, "cf_b").generation


# -- bad input ---------------------------------------------------------------------------------------


def test_bad_frames_are_nacked_or_counted(client: Client) -> None:
    unknown = client.request_raw_nack(bytes([1, 0x7E, 0, 50, 0, 0, 0]))
    assert unknown.reason == NackReason.UNKNOWN_TYPE and unknown.request_type == 0x7E
    version = client.request_raw_nack(bytes([2, 0x01, 0, 51, 0, 0, 0]) + encode_payload(Hello(proto_major=2)))
    assert version.reason == NackReason.BAD_VERSION and version.detail == 0x0102
    not_request = client.expect_nack(Log(text="hi"))
    assert not_request.reason == NackReason.NOT_A_REQUEST
    client.send_raw(b"\x13\x37garbage" + bytes(range(1, 200)) + b"\x00" + b"\x55" * 400 + b"\x00")
    status = client.request(StatusRequest())
    assert isinstance(status, Status)
    assert status.rx_framing_errors >= 1 and status.rx_oversize == 1 and status.nacks_sent >= 3
    assert status.rx_bad_version == 1 and status.rx_unknown_type == 1


def test_random_garbage_never_wedges_the_board(client: Client) -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        client.send_raw(rng.integers(0, 256, 5000, dtype=np.uint8).tobytes())
    client.send_raw(b"\x00")
    assert isinstance(client.request(Hello(proto_major=1)), DeviceInfo)


def test_header_of_replies(client: Client) -> None:
    client.send_raw(encode_frame(Header(msg_type=0x22, seq=4242), encode_payload(ParamGet(param_id=1))))
    for _ in range(50):
        replies = [r for r in client.poll() if isinstance(r.message, ParamValue)]
        if replies:
            assert replies[0].header.ack_seq == 4242 and replies[0].header.is_reply
            return
    pytest.fail("no reply")


def test_fresh_board_runs_the_paper_configuration(client: Client) -> None:
    for name in ("gyro_median_len", "gyro_avg_len", "accel_median_len", "accel_avg_len"):
        assert get_param(client, name).value_bits == 5
    assert get_param(client, "cf_b").value_bits == f32_bits(0.985)
    status = client.request(StatusRequest())
    assert isinstance(status, Status) and status.flash_slot == 255  # nothing saved yet: defaults


# -- thermal compensation (protocol 1.2) ------------------------------------------------------------


def test_a_board_outside_its_thermal_range_flags_every_such_sample_and_counts_them(streaming: Client) -> None:
    # the paper board at about 25 degC, calibrated (say) over 0..20 degC: every sample is outside; widened to
    # 40 degC none is, and the counter stays
    set_param(streaming, "thermal_t_max_c", 20.0)
    set_param(streaming, "gyro_tc1_x_dps_per_c", 0.1)
    before = streaming.pump_samples(50)
    assert not any(s.sample_flags & SampleFlag.THERMAL_CLIPPED for s in before)  # not enabled yet
    set_param(streaming, "thermal_enable", 1)
    first = len(streaming.seen.samples)
    streaming.pump_samples(200)
    flagged = [
        s for s in streaming.seen.samples[first:] if s.param_generation == streaming.seen.samples[-1].param_generation
    ]
    assert flagged and all(s.sample_flags & SampleFlag.THERMAL_CLIPPED for s in flagged)
    status = streaming.request(StatusRequest())
    assert isinstance(status, Status) and status.status_flags & StatusFlag.OUT_OF_CAL
    assert status.samples_out_of_cal >= len(flagged)
    counted = status.samples_out_of_cal
    set_param(streaming, "thermal_t_max_c", 40.0)
    later = streaming.pump_samples(100)[-50:]
    assert not any(s.sample_flags & SampleFlag.THERMAL_CLIPPED for s in later)
    status = streaming.request(StatusRequest())
    assert isinstance(status, Status) and not status.status_flags & StatusFlag.OUT_OF_CAL
    assert counted <= status.samples_out_of_cal <= counted + 100  # only what came before the widening


@pytest.mark.parametrize(("protocol", "size"), [("1.1", 54), ("1.2", 58)])
def test_status_has_the_layout_of_the_protocol_the_board_speaks(tmp_path: Path, protocol: str, size: int) -> None:
    c = Client(sim_url(tmp_path, protocol=protocol))
    try:
        info = c.request(Hello(proto_major=1))
        assert isinstance(info, DeviceInfo) and f"{info.proto_major}.{info.proto_minor}" == protocol
        c.keep_raw = True
        status = c.request(StatusRequest())
        assert isinstance(status, Status) and status.samples_out_of_cal == 0
        frames = [f for f in bytes(c.raw).split(b"\x00") if f]
        assert len(encode_frame(Header(0x19, 0, 0), b"\x00" * size)) - 1 in {len(f) for f in frames}
    finally:
        c.close()
