"""Telling a new boot from the old one (hilstation/device/boot.py, PROTOCOL.md 6.4)."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from hilstation.device.boot import BootMark, is_new_boot, seq_restarted
from hilstation.protocol.messages import DeviceInfo

ids = st.integers(1, 0xFFFFFFFF)
uptimes = st.integers(0, 0xFFFFFFFF)
seqs = st.none() | st.integers(0, 0xFFFF)


marks = st.builds(BootMark, ids, uptimes, seqs)


@given(marks, marks)
def test_boot_ids_alone_decide_when_both_sides_have_them(before: BootMark, now: BootMark) -> None:
    # whatever the uptimes and frame counters say (an old boot's reply right after the ACK looks fresh)
    assert is_new_boot(before, now) == (before.boot_id != now.boot_id)


@given(uptimes, uptimes, st.integers(0, 0xFFFF))
def test_a_1_0_board_is_judged_by_its_uptime_and_frame_counter(up_before: int, up_now: int, seq: int) -> None:
    before, now = BootMark(0, up_before, seq), BootMark(0, up_now, seq)
    assert is_new_boot(before, now) == (up_now < up_before)


def test_a_restarted_frame_counter_is_a_new_boot_a_wrapped_one_is_not() -> None:
    assert seq_restarted(500, 3)
    assert not seq_restarted(0xFFF0, 3)  # an old run wrapping past 65535
    assert not seq_restarted(3, 500) and not seq_restarted(None, 0) and not seq_restarted(5, None)
    assert is_new_boot(BootMark(0, 10_000, 500), BootMark(0, 20_000, 1))  # uptime on, counter restarted
    assert not is_new_boot(BootMark(0, 10_000, 500), BootMark(0, 10_050, 502))


def test_a_1_1_host_against_a_1_0_board_falls_back() -> None:
    # one side without an id (a 1.0 board, or a board updated to 1.1 by this very reboot)
    assert is_new_boot(BootMark(0, 9_000, 700), BootMark(0xABCD, 400, 1))
    assert not is_new_boot(BootMark(0xABCD, 400, 1), BootMark(0, 500, 3))


def test_the_mark_of_a_device_info() -> None:
    info = DeviceInfo(boot_id=7, uptime_ms=1234)
    assert BootMark.of(info, 9) == BootMark(7, 1234, 9)
    assert BootMark.of(DeviceInfo(), 9, uptime_ms=55) == BootMark(0, 55, 9)
