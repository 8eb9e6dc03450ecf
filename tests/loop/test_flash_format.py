"""PROTOCOL.md 5.4, the two-slot flash image, byte for byte on both devices (the simulated board keeps its
flash in the same file format as hs_fw_host's --flash): what a save writes, which slot it picks, which one a
boot loads, and what "differs from flash" means on blank flash."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable

import pytest

from hilstation.device import DeviceSession
from hilstation.protocol import PARAM_SPECS, PARAMS_BY_NAME, SCHEMA_HASH, to_bits
from hilstation.protocol.messages import (
    ParamFlag,
    ParamGet,
    ParamValue,
    Save,
    SaveResult,
    Status,
    StatusFlag,
    StatusRequest,
)
from hilstation.sim import flash as flashlib
from tests.loop.boards import Board
from tests.loop.conftest import KINDS

SECTOR = 4096
PERSISTENT = sorted(s.id for s in PARAM_SPECS if s.flags & ParamFlag.PERSIST)


def _status(s: DeviceSession) -> Status:
    st = s.request(StatusRequest())
    assert isinstance(st, Status)
    return st


@pytest.mark.parametrize("kind", KINDS)
def test_blank_flash_then_the_first_save_byte_for_byte(kind: str, make_board: Callable[..., Board]) -> None:
    board = make_board(kind)
    with DeviceSession(board.path) as s:
        st = _status(s)
        # no valid image: defaults and FLASH_ERROR, but nothing "differs from flash" (what a boot would load)
        assert st.status_flags & StatusFlag.FLASH_ERROR and not st.status_flags & StatusFlag.PARAMS_DIRTY
        assert st.flash_slot == 255
        for spec in PARAM_SPECS:
            v = s.request(ParamGet(param_id=spec.id))
            assert isinstance(v, ParamValue) and not v.value_flags & 2, spec.name
        saved = s.request(Save(), timeout_s=2.0)
        assert isinstance(saved, SaveResult) and (saved.slot, saved.save_counter) == (0, 1)  # neither valid: A, 1
        active = {}
        for pid in PERSISTENT:
            v = s.request(ParamGet(param_id=pid))
            assert isinstance(v, ParamValue)
            active[pid] = v.value_bits
    data = board.flash.read_bytes()
    assert len(data) == 2 * SECTOR and data[SECTOR:] == b"\xff" * SECTOR  # slot B untouched
    magic, counter, schema, count = struct.unpack_from("<IIIH", data)
    assert data[:4] == b"HSCF" and magic == 0x46435348
    assert (counter, schema, count) == (1, SCHEMA_HASH, len(PERSISTENT))
    entries = [struct.unpack_from("<HI", data, 14 + 6 * i) for i in range(count)]
    assert entries == [(pid, active[pid]) for pid in PERSISTENT]  # every PERSIST parameter, ascending id
    end = 14 + 6 * count
    (crc,) = struct.unpack_from("<I", data, end)
    assert crc == zlib.crc32(data[:end])  # over magic .. the last entry
    assert data[end + 4 : SECTOR] == b"\xff" * (SECTOR - end - 4)
    assert saved.image_crc == crc


@pytest.mark.parametrize("kind", KINDS)
def test_equal_counters_load_slot_a_and_bad_entries_keep_defaults(kind: str, make_board: Callable[..., Board]) -> None:
    board = make_board(kind)
    board.stop()
    avg, b = PARAMS_BY_NAME["gyro_avg_len"], PARAMS_BY_NAME["cf_b"]
    image_a = flashlib.encode_image(
        flashlib.FlashImage(5, SCHEMA_HASH, {avg.id: 7, b.id: to_bits(b.type, 2.0), 999: 1})  # b out of range
    )
    image_b = flashlib.encode_image(flashlib.FlashImage(5, SCHEMA_HASH, {avg.id: 9}))
    pad = lambda img: img + b"\xff" * (SECTOR - len(img))  # noqa: E731
    board.flash.write_bytes(pad(image_a) + pad(image_b))
    board.start()
    with DeviceSession(board.path) as s:
        got = {pid: s.request(ParamGet(param_id=pid)) for pid in (avg.id, b.id)}
        st = _status(s)
    assert st.flash_slot == 0 and not st.status_flags & StatusFlag.FLASH_ERROR  # a tie: slot A
    assert isinstance(got[avg.id], ParamValue) and got[avg.id].value_bits == 7
    assert isinstance(got[b.id], ParamValue) and got[b.id].value_bits == b.default_bits  # out of range: default
