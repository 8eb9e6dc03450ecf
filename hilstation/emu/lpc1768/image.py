"""What the LPC1768's boot ROM checks of an image before it runs it (pure: no emulator needed, so `hilstation
flash` checks an image with it too)."""

from __future__ import annotations

import struct

from hilstation.emu.mmio import EmulatorError

FLASH_BYTES = 512 * 1024


def check_image(image: bytes) -> None:
    """UM10360 32.3.1.1: the first eight words sum to zero (word 7 holds the checksum); otherwise the boot ROM
    stays in its ISP mode and the board never answers. And the image must fit the 512 KiB of flash."""
    if len(image) < 32:
        raise EmulatorError(f"the image is {len(image)} bytes: too short to hold a vector table")
    if len(image) > FLASH_BYTES:
        raise EmulatorError(f"the image is {len(image)} bytes: more than the LPC1768's 512 KiB of flash")
    if sum(struct.unpack_from("<8I", image)) & 0xFFFFFFFF:
        raise EmulatorError(
            "the vector table's checksum (word 7) is wrong: the boot ROM would stay in ISP mode (UM10360 32.3.1.1);"
            " the .bin `make lpc1768-bin` writes has it"
        )
