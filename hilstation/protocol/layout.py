"""Field layout descriptions used by the generated message classes (no I/O)."""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Direction(enum.Enum):
    """Who sends a message."""

    HOST = "host"  # host -> device: a request
    DEVICE = "device"  # device -> host: a reply or a stream frame


@dataclass(frozen=True, slots=True)
class FieldSpec:
    """One payload field.

    kind: u8 u16 u32 u64 i16 i32 f32 (scalars, `count` > 1 for a fixed array), bytes or str (fixed
    `size` bytes; str is UTF-8, NUL-padded), vstr (u8 length then up to `size` UTF-8 bytes).
    """

    name: str
    kind: str
    count: int = 1
    size: int = 0


# The value range of each integer field kind (inclusive): what encodes, what a schema allows.
INT_RANGES = {
    "u8": (0, 2**8 - 1),
    "u16": (0, 2**16 - 1),
    "u32": (0, 2**32 - 1),
    "u64": (0, 2**64 - 1),
    "i16": (-(2**15), 2**15 - 1),
    "i32": (-(2**31), 2**31 - 1),
}
