"""The flash workflow: the LPC1768 image onto the mbed's USB drive, then the board waited for and asked who it is.

The mbed's interface chip shows a USB drive; a .bin copied onto it is programmed into the LPC1768 and the
target reset (then, on most interface firmware, the drive and the serial port come back). What can be checked
first is: the image (the boot ROM's checksum: a wrong one leaves the board in ISP mode, silent), the drive (an
mbed's holds MBED.HTM). The copy is written under a name the interface does not take (.part) and renamed once
complete, so a half-written image is never programmed. With the port given, the board must answer HELLO with a
new boot_id (a reset happened) before the timeout; FAIL.TXT on the drive (the interface's report) is an error.
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass
from pathlib import Path

from hilstation.bench.progress import ProgressFn, Step, ignore_progress
from hilstation.device import DeviceError, DeviceSession
from hilstation.emu.lpc1768.image import check_image
from hilstation.emu.mmio import EmulatorError
from hilstation.errors import HilstationError, UsageError
from hilstation.transport import PortError

MBED_MARKER = "MBED.HTM"  # on every mbed interface drive
HELLO_S = 1.0  # each attempt while the board comes back
POLL_S = 0.25


@dataclass(frozen=True)
class FlashRequest:
    image: Path
    drive: Path
    port: str | None = None
    timeout_s: float = 60.0
    any_drive: bool = False


@dataclass(frozen=True)
class BoardSeen:
    """Who answered: name, uid (hex), firmware version, boot_id."""

    board_name: str
    uid: str
    firmware: str
    boot_id: int


@dataclass(frozen=True)
class FlashResult:
    written: Path
    image_bytes: int
    before: BoardSeen | None  # the board before the copy (None: no port, or it did not answer)
    after: BoardSeen | None  # after (None: no port given)
    back_after_s: float | None


class FlashError(HilstationError):
    """The image was refused, the drive is not an mbed's, or the board did not come back."""


def _seen(port: str, timeout_s: float) -> BoardSeen | None:
    try:
        with DeviceSession(port, handshake_timeout_s=timeout_s) as session:
            info = session.info
            return BoardSeen(
                info.board_name, info.device_uid.hex(), f"{info.fw_major}.{info.fw_minor}.{info.fw_patch}", info.boot_id
            )
    except (DeviceError, PortError, OSError):
        return None  # not there (re-enumerating, rebooting) or not answering yet


def _write(drive: Path, image: Path, data: bytes) -> Path:
    target = drive / image.name
    part = drive / (image.name + ".part")
    try:
        with part.open("wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        part.replace(target)
        fd = os.open(drive, os.O_RDONLY)
        try:
            os.fsync(fd)  # the rename on the drive, not only in the page cache
        finally:
            os.close(fd)
    except OSError as exc:
        with contextlib.suppress(OSError):
            part.unlink()
        raise UsageError(f"cannot write {target}: {exc.strerror or exc}") from None
    return target


def flash(req: FlashRequest, progress: ProgressFn = ignore_progress) -> FlashResult:
    try:
        data = req.image.read_bytes()
    except OSError as exc:
        raise UsageError(
            f"cannot read {req.image}: {exc.strerror or exc} (make -C firmware_proto lpc1768-bin)"
        ) from None
    try:
        check_image(data)
    except EmulatorError as exc:
        raise FlashError(f"{req.image}: {exc}; nothing was copied") from None
    if not req.drive.is_dir():
        raise UsageError(f"no drive at {req.drive} (is the mbed plugged in and its drive mounted?)")
    if not req.any_drive and not (req.drive / MBED_MARKER).exists():
        raise UsageError(f"{req.drive} has no {MBED_MARKER}: not an mbed's drive (--any-drive to copy anyway)")
    before = _seen(req.port, HELLO_S) if req.port else None
    with contextlib.suppress(OSError):
        (req.drive / "FAIL.TXT").unlink()  # a report of an earlier copy
    progress(Step("copy", f"copying {req.image.name} ({len(data):,} B) to {req.drive}", figures={"bytes": len(data)}))
    written = _write(req.drive, req.image, data)
    start = time.monotonic()
    if req.port is None:
        return FlashResult(written, len(data), None, None, None)
    progress(Step("wait", f"waiting for the board on {req.port}"))
    deadline = start + req.timeout_s
    while time.monotonic() < deadline:
        fail = req.drive / "FAIL.TXT"
        if fail.exists():
            raise FlashError(
                f"the interface did not program {written.name}: {fail.read_text(errors='replace').strip()}"
            )
        after = _seen(req.port, HELLO_S)
        if after is not None and (before is None or after.boot_id != before.boot_id):
            return FlashResult(written, len(data), before, after, time.monotonic() - start)
        time.sleep(POLL_S)  # the board is away while it is programmed and reset
    raise FlashError(
        f"{written} was copied, but the board on {req.port} did not come back with a new boot within "
        f"{req.timeout_s:.0f} s: press its reset button (older interface firmware does not reset it), then probe it"
    )
