"""Talking to a board: the device session (handshake, reader thread, requests, streams)."""

from hilstation.device.errors import (
    DeviceClaimError,
    DeviceError,
    DeviceNackError,
    DeviceTimeoutError,
    LinkLostError,
    ProtocolMismatchError,
    PushError,
)
from hilstation.device.session import DeviceSession

__all__ = [
    "DeviceClaimError",
    "DeviceError",
    "DeviceNackError",
    "DeviceSession",
    "DeviceTimeoutError",
    "LinkLostError",
    "ProtocolMismatchError",
    "PushError",
]
