"""The board's two-slot parameter store (PROTOCOL.md 5.4) behind a small flash interface.

Image: magic u32 | save_counter u32 | schema_hash u32 | count u16 | count x (id u16, value_bits u32) |
crc32 u32 (over everything before it), little-endian, in a sector that reads 0xFF where erased. A save
programs the slot not holding the newest valid image, so a power cut mid-save leaves the newest valid
image untouched. Boot loads the valid image with the higher counter.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from hilstation.errors import HilstationError
from hilstation.protocol.crc import crc32

MAGIC = 0x46435348  # "HSCF" little-endian
SECTOR_BYTES = 4096  # an LPC1768 small sector
SLOTS = 2
_HEAD = struct.Struct("<IIIH")
_ENTRY = struct.Struct("<HI")
_CRC = struct.Struct("<I")


class FlashError(HilstationError):
    """The flash file cannot be read or written."""


@dataclass(frozen=True, slots=True)
class FlashImage:
    save_counter: int
    schema_hash: int
    values: dict[int, int]  # parameter id -> value bits


def encode_image(image: FlashImage) -> bytes:
    body = _HEAD.pack(MAGIC, image.save_counter, image.schema_hash, len(image.values))
    body += b"".join(_ENTRY.pack(pid, bits) for pid, bits in sorted(image.values.items()))
    return body + _CRC.pack(crc32(body))


def decode_image(sector: bytes) -> FlashImage | None:
    """The image in a sector, or None when it is erased, torn or corrupt."""
    if len(sector) < _HEAD.size + _CRC.size:
        return None
    magic, counter, schema, count = _HEAD.unpack_from(sector)
    end = _HEAD.size + count * _ENTRY.size
    if magic != MAGIC or end + _CRC.size > len(sector):
        return None
    (stored,) = _CRC.unpack_from(sector, end)
    if crc32(sector[:end]) != stored:
        return None
    values = dict(_ENTRY.unpack_from(sector, _HEAD.size + i * _ENTRY.size) for i in range(count))
    return FlashImage(counter, schema, values)


class FlashStore(Protocol):
    """Two erasable sectors."""

    def read(self, slot: int) -> bytes: ...

    def program(self, slot: int, data: bytes, *, cut_after: int | None = None) -> None:
        """Erase the slot's sector and write data; cut_after simulates power loss after that many bytes."""
        ...


class MemoryFlash:
    """Flash in RAM: survives a simulated reboot, not the process."""

    def __init__(self) -> None:
        self._sectors = [b"\xff" * SECTOR_BYTES for _ in range(SLOTS)]

    def read(self, slot: int) -> bytes:
        return self._sectors[slot]

    def program(self, slot: int, data: bytes, *, cut_after: int | None = None) -> None:
        written = data if cut_after is None else data[:cut_after]
        self._sectors[slot] = written + b"\xff" * (SECTOR_BYTES - len(written))


class FileFlash:
    """Flash in a file of two sectors: survives reboots and processes, like the board's own flash."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            if not path.exists() or path.stat().st_size != SECTOR_BYTES * SLOTS:
                path.write_bytes(b"\xff" * SECTOR_BYTES * SLOTS)
        except OSError as exc:
            raise FlashError(f"cannot use {path} as the simulated flash: {exc.strerror}") from exc

    def read(self, slot: int) -> bytes:
        try:
            with self.path.open("rb") as f:
                f.seek(slot * SECTOR_BYTES)
                return f.read(SECTOR_BYTES)
        except OSError as exc:
            raise FlashError(f"cannot read the simulated flash {self.path}: {exc.strerror}") from exc

    def program(self, slot: int, data: bytes, *, cut_after: int | None = None) -> None:
        written = data if cut_after is None else data[:cut_after]
        try:
            with self.path.open("r+b") as f:
                f.seek(slot * SECTOR_BYTES)
                f.write(written + b"\xff" * (SECTOR_BYTES - len(written)))
                f.flush()
                os.fsync(f.fileno())
        except OSError as exc:
            raise FlashError(f"cannot write the simulated flash {self.path}: {exc.strerror}") from exc


def load_newest(store: FlashStore, schema_hash: int) -> tuple[int, FlashImage] | None:
    """(slot, image) of the valid image with the highest counter for this schema, or None."""
    best: tuple[int, FlashImage] | None = None
    for slot in range(SLOTS):
        image = decode_image(store.read(slot))
        if image is None or image.schema_hash != schema_hash:
            continue
        if best is None or image.save_counter > best[1].save_counter:
            best = (slot, image)
    return best


def save(store: FlashStore, schema_hash: int, values: dict[int, int], *, cut: bool = False) -> tuple[int, FlashImage]:
    """Write values to the slot not holding the newest image; (slot, image) written. cut: tear the write."""
    newest = load_newest(store, schema_hash)
    slot = 0 if newest is None else 1 - newest[0]
    counter = 1 if newest is None else newest[1].save_counter + 1
    image = FlashImage(counter, schema_hash, dict(values))
    data = encode_image(image)
    store.program(slot, data, cut_after=len(data) // 2 if cut else None)
    return slot, image


def state_dir(kind: str) -> Path:
    """Where a kind of board ("sim", "emu") keeps its flash between processes: $XDG_STATE_HOME/hilstation/KIND/."""
    base = Path(os.environ.get("XDG_STATE_HOME") or Path.home() / ".local" / "state")
    return base / "hilstation" / kind


def default_flash_path(device_uid: bytes) -> Path:
    """Where a simulated board keeps its flash between processes: $XDG_STATE_HOME/hilstation/sim/."""
    return state_dir("sim") / f"{device_uid.hex()}.flash"
