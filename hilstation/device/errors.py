"""Errors of a device session: each says which board and what happened."""

from __future__ import annotations

from hilstation.errors import HilstationError
from hilstation.protocol.messages import NackReason


class DeviceError(HilstationError):
    """Something went wrong talking to a board."""

    exit_code = 4


class DeviceTimeoutError(DeviceError):
    """The board did not answer a request, even after the retries.

    Example: the wrong port, a board held in reset, a baud-rate mismatch.
    """


class LinkLostError(DeviceError):
    """The port failed mid-session (USB unplugged, board reset, pty closed)."""


class ProtocolMismatchError(DeviceError):
    """The board speaks another protocol major version or has another parameter schema.

    Example: firmware built from an older params.toml; the message names both versions.
    """


class DeviceNackError(DeviceError):
    """The board refused a frame outright (NACK), as opposed to answering with a result code."""

    def __init__(self, request: str, reason: NackReason, detail: int) -> None:
        super().__init__(f"the board refused {request}: {reason.name.lower().replace('_', ' ')}")
        self.request = request
        self.reason = reason
        self.detail = detail


class PushError(DeviceError):
    """A push did not complete; the message says what happened and what the board runs now."""

    exit_code = 6


class DeviceClaimError(DeviceError):
    """The board claims (DEVICE_INFO) or streams what no board of its schema can mean; the message names the
    field and its value (hilstation.protocol.plausible, docs/device-claims.md).

    Example: sample_period_us = 0, gyro_lsb_per_dps = nan, a sample_seq 2^31 ahead of the device's clock.
    """

    def __init__(self, message: str, field: str, value: int | float, *, in_stream: bool) -> None:
        super().__init__(message)
        self.field = field
        self.value = value
        self.in_stream = in_stream  # False: refused at the handshake; True: a stream fault
