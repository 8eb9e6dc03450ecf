"""Fixtures: a board of each implementation on a pty, and calibration records to push."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from hilstation.protocol import SCHEMA_HASH
from tests.loop.boards import Board

KINDS = ["sim", "fw-host"]

TUNED = {
    "cf_b": 0.99,
    "gyro_median_len": 1,
    "gyro_avg_len": 7,
    "accel_median_len": 3,
    "accel_avg_len": 9,
    "gyro_bias_x_dps": -0.0037571,
    "gyro_bias_y_dps": 0.0040423,
    "gyro_bias_z_dps": 0.0066665,
    "accel_offset_x_g": 0.0268933,
    "accel_offset_y_g": -0.00029,
    "accel_offset_z_g": 0.0012,
}


@pytest.fixture(scope="session")
def fw_host_binary(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from tests.fw.device import fw_host_build

    return fw_host_build(tmp_path_factory) / "hs_fw_host"


@pytest.fixture
def make_board(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Callable[..., Board]]:
    started: list[Board] = []

    def make(kind: str, **opts: object) -> Board:
        binary = request.getfixturevalue("fw_host_binary") if kind == "fw-host" else None
        board = Board(kind, tmp_path, fw_host=binary, **opts)  # type: ignore[arg-type]
        board.start()
        started.append(board)
        return board

    yield make
    for board in started:
        board.stop()


def write_record(path: Path, parameters: dict[str, object], **extra: object) -> Path:
    record = {
        "format": "hilstation.calibration",
        "version": 1,
        "device_uid": "any",
        "parameter_schema_hash": f"0x{SCHEMA_HASH:08X}",
        "parameters": parameters,
    }
    record.update(extra)
    path.write_text(json.dumps(record))
    return path
