"""Finding a USB serial board again after it was unplugged (its /dev path may change)."""

from __future__ import annotations

import os
from dataclasses import dataclass

from serial.tools import list_ports


@dataclass(frozen=True, slots=True)
class UsbIdentity:
    """What the OS says about a USB serial port, where it says anything."""

    serial_number: str | None
    vid: int | None
    pid: int | None

    def describe(self) -> str:
        if self.vid is None:
            return "no USB identity"
        return f"USB {self.vid:04x}:{self.pid or 0:04x} serial {self.serial_number or '?'}"


def identity_of(port: str) -> UsbIdentity | None:
    """The USB identity of a device path, or None (URLs, ptys, non-USB ports)."""
    if "://" in port:
        return None
    real = os.path.realpath(port)
    for info in list_ports.comports():
        if os.path.realpath(info.device) == real and info.vid is not None:
            return UsbIdentity(info.serial_number, info.vid, info.pid)
    return None


def find_again(port: str, identity: UsbIdentity | None) -> str:
    """The port to reopen: the device with the same USB serial number (or VID:PID), else the same path."""
    if identity is None or identity.vid is None:
        return port
    candidates = [p for p in list_ports.comports() if p.vid == identity.vid and p.pid == identity.pid]
    if identity.serial_number:
        candidates = [p for p in candidates if p.serial_number == identity.serial_number]
    return candidates[0].device if len(candidates) == 1 else port


MBED_VID = 0x0D28  # ARM mbed / DAPLink interface firmware (the LPC1768's USB serial)


@dataclass(frozen=True, slots=True)
class SerialPortInfo:
    """One serial port the OS lists: its path and what USB says about it (None where nothing)."""

    device: str
    description: str
    vid: int | None
    pid: int | None
    serial_number: str | None
    manufacturer: str | None

    @property
    def vid_pid(self) -> str:
        return "" if self.vid is None else f"{self.vid:04x}:{self.pid or 0:04x}"

    @property
    def is_mbed(self) -> bool:
        return self.vid == MBED_VID or "mbed" in f"{self.description} {self.manufacturer or ''}".lower()


def serial_ports() -> list[SerialPortInfo]:
    """The serial ports pyserial lists, USB ones first, then by path."""
    found = [
        SerialPortInfo(p.device, p.description or "", p.vid, p.pid, p.serial_number, p.manufacturer)
        for p in list_ports.comports()
    ]
    return sorted(found, key=lambda p: (p.vid is None, p.device))
