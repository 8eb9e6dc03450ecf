"""Fills in the LPC1768 boot ROM's vector checksum of a raw image, in place.

The boot ROM starts user code only when the first eight words of the vector table sum to 0 (UM10360 32.3.1.1):
word 7 (reserved) is set to the two's complement of the sum of words 0-6. The mbed's drag-and-drop
programming copies the file as it is, so the image must carry it.

    python3 gen/lpc_checksum.py build/hs_fw_lpc1768.bin
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path


def fill_checksum(image: bytes) -> bytes:
    """The image with word 7 set so that words 0-7 (little-endian uint32) sum to 0 modulo 2**32."""
    if len(image) < 32:
        raise ValueError(f"{len(image)} bytes: too short for a Cortex-M vector table (32 bytes at least)")
    words = struct.unpack_from("<7I", image)
    check = (-sum(words)) & 0xFFFFFFFF
    return image[:28] + struct.pack("<I", check) + image[32:]


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: lpc_checksum.py IMAGE.bin", file=sys.stderr)
        return 2
    path = Path(argv[1])
    try:
        path.write_bytes(fill_checksum(path.read_bytes()))
    except (OSError, ValueError) as e:
        print(f"lpc_checksum.py: {path}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
