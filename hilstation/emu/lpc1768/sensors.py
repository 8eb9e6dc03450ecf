"""The I2C slaves: the ITG-3200 and ADXL345 register models of fw/models/sensor_models.c (the ones the driver
tests and the QEMU board read), built as a shared library (`make -C firmware_proto emu-models`) and called
one transfer at a time; and the sensor feed they measure from.

The feed is `hilstation sensor-feed` records (7 little-endian int16: gyro x y z, accel x y z, the ITG-3200's
temperature raw), one per sample, rewound at its end, as hs_fw_host --sensors and the QEMU board read them.
A part measures the next record when the firmware starts a burst read of the gyro's data registers (TEMP_OUT
first, 0x1B): one record per sample the firmware reads, whatever its timing. Without a feed: a level board
at rest (accel 0 0 256, temperature raw -16000), as the QEMU board.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hilstation.emu.mmio import EmulatorError
from hilstation.sim.feed import RECORD

ITG3200_ADDR = 0x69  # AD0 high: the paper board
ADXL345_ADDR = 0x53  # ALT low
GYRO_DATA_REG = 0x1B
AT_REST = (0, 0, 0, 0, 0, 256, -16000)


class SensorFeed:
    """The records, in order and rewound at the end; `taken` counts the records measured."""

    def __init__(self, path: Path | None) -> None:
        self.records = np.empty(0, dtype=RECORD)
        if path is not None:
            try:
                data = path.read_bytes()
            except OSError as exc:
                raise EmulatorError(f"cannot read the sensor feed {path}: {exc.strerror or exc}") from None
            if not data or len(data) % RECORD.itemsize:
                raise EmulatorError(f"{path}: not a whole number of {RECORD.itemsize}-byte sensor-feed records")
            self.records = np.frombuffer(data, dtype=RECORD)
        self.taken = 0

    def next(self) -> tuple[int, ...]:
        if not len(self.records):
            self.taken += 1
            return AT_REST
        r = self.records[self.taken % len(self.records)]
        self.taken += 1
        return (*(int(v) for v in r["gyro"]), *(int(v) for v in r["accel"]), int(r["temp"]))


def _library(path: Path) -> ctypes.CDLL:
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        raise EmulatorError(
            f"cannot load the sensor models {path} (make -C firmware_proto emu-models): {exc}"
        ) from None
    p, u8, size = ctypes.c_void_p, ctypes.c_uint8, ctypes.c_size_t
    i16x3 = ctypes.c_int16 * 3
    signatures = {
        "hs_bench_bus_new": ([], p),
        "hs_bench_bus_free": ([p], None),
        "hs_bench_bus_measure": ([p, i16x3, i16x3, ctypes.c_int16], None),
        "hs_bench_bus_write": ([p, u8, ctypes.c_char_p, size], ctypes.c_int),
        "hs_bench_bus_write_read": ([p, u8, u8, ctypes.c_char_p, size], ctypes.c_int),
        "hs_bench_bus_answers": ([p, u8], ctypes.c_int),
        "hs_bench_bus_nacks_data": ([p, u8], ctypes.c_int),
        "hs_bench_bus_fault": ([p, u8, ctypes.c_int, ctypes.c_int], ctypes.c_int),
        "hs_bench_bus_illegal_writes": ([p], ctypes.c_uint),
    }
    for name, (args, result) in signatures.items():
        fn = getattr(lib, name)
        fn.argtypes, fn.restype = args, result
    return lib


class SensorBus:
    """Both parts on the wire, as the C models answer; the transfers the I2C1 model assembles."""

    def __init__(self, library: Path, feed: SensorFeed) -> None:
        self.lib = _library(library)
        self.feed = feed
        self.on_sample: Callable[[], None] = lambda: None  # the firmware began to read a sample
        self._bus = self.lib.hs_bench_bus_new()
        if not self._bus:
            raise EmulatorError("the sensor models could not be allocated")

    def close(self) -> None:
        if self._bus:
            self.lib.hs_bench_bus_free(self._bus)
            self._bus = None

    def answers(self, addr: int) -> bool:
        return bool(self.lib.hs_bench_bus_answers(self._bus, addr))

    def nacks_data(self, addr: int) -> bool:
        return bool(self.lib.hs_bench_bus_nacks_data(self._bus, addr))

    def fault(self, addr: int, *, absent: bool = False, nack_writes: bool = False) -> None:
        if self.lib.hs_bench_bus_fault(self._bus, addr, int(absent), int(nack_writes)) != 0:
            raise EmulatorError(f"no sensor at I2C address 0x{addr:02X}")

    def illegal_writes(self) -> int:
        return int(self.lib.hs_bench_bus_illegal_writes(self._bus))

    def write(self, addr: int, data: bytes) -> int:
        """START, addr+W, data, STOP: the model's status (0 OK)."""
        return int(self.lib.hs_bench_bus_write(self._bus, addr, data, len(data)))

    def read(self, addr: int, reg: int, n: int) -> bytes:
        """START, addr+W, reg, repeated START, addr+R, n bytes: what the part sends."""
        if addr == ITG3200_ADDR and reg == GYRO_DATA_REG:
            self.on_sample()
            r = self.feed.next()
            i16x3 = ctypes.c_int16 * 3
            self.lib.hs_bench_bus_measure(self._bus, i16x3(*r[0:3]), i16x3(*r[3:6]), r[6])
        dst = ctypes.create_string_buffer(n)
        status = self.lib.hs_bench_bus_write_read(self._bus, addr, reg, dst, n)
        if status != 0:
            raise EmulatorError(f"sensor model at 0x{addr:02X} refused a read it had acknowledged ({status})")
        return dst.raw
