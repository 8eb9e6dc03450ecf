"""Who the simulated board says it is: its unique id, the id of each boot, and its DEVICE_INFO (PROTOCOL.md
4.1), with the parts and scales of the board it models (an mbed LPC1768 with an ITG-3200 and an ADXL345)."""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass

from hilstation import __version__
from hilstation.protocol import PARAM_SPECS, PROTOCOL_MAJOR, SCHEMA_HASH, encode_payload
from hilstation.protocol.messages import Capability, DeviceInfo, MsgType, SensorPart
from hilstation.sim.options import InfoValue

FW_VERSION = tuple(int(p) for p in __version__.split(".")[:3])
GYRO_LSB_PER_DPS = 14.375  # ITG-3200 datasheet, sensitivity scale factor
ACCEL_LSB_PER_G = 256.0  # ADXL345 datasheet, full resolution 3.9 mg/LSB
TEMP_LSB_PER_DEGC = 280.0  # ITG-3200 datasheet, temperature sensitivity
TEMP_OFFSET_DEGC = 35.0 + 13200.0 / 280.0  # ITG-3200: -13200 LSB at 35 degC
DEVICE_INFO_1_0_BYTES = 80  # DEVICE_INFO as protocol 1.0 laid it out: without boot_id and uptime_ms
CAPABILITIES = (
    Capability.TRANSACTIONS
    | Capability.FLASH_SAVE
    | Capability.DEVICE_FILTER
    | Capability.TEMPERATURE
    | Capability.LOG_FRAMES
    | Capability.REBOOT
    | Capability.SIMULATED
)


def boot_id(uid: bytes, boot: int) -> int:
    """DEVICE_INFO.boot_id of a board's boot number `boot` (1, 2, ...): never 0, different for every boot.

    Real firmware derives it from what survives a reset (PROTOCOL.md 6.4); the simulation hashes its own
    boot count, so the same seed gives the same bytes."""
    value = int.from_bytes(hashlib.sha256(uid + boot.to_bytes(8, "little")).digest()[:4], "little")
    return value or 1


def device_uid(name: str, seed: int) -> bytes:
    """A stable 16-byte unique id for a simulated board (the LPC1768's IAP serial number is 4 words)."""
    return hashlib.sha256(f"hilstation-sim|{name}|{seed}".encode()).digest()[:16]


@dataclass(frozen=True, slots=True)
class RawPayload:
    """A payload sent as given (a 1.0 firmware's shorter DEVICE_INFO), where a Message would encode today's."""

    TYPE: MsgType
    data: bytes


def device_info(
    uid: bytes,
    minor: int,
    *,
    sample_period_us: int,
    tx_buffer_bytes: int,
    boot_id: int,
    uptime_ms: int,
    overrides: tuple[tuple[str, InfoValue], ...] = (),
) -> DeviceInfo | RawPayload:
    """The DEVICE_INFO a firmware of protocol 1.`minor` answers HELLO with (a 1.0 one: its shorter layout).
    overrides: fields the info= option changes (a board that lies, for testing hosts)."""
    info = DeviceInfo(
        proto_major=PROTOCOL_MAJOR,
        proto_minor=minor,
        fw_major=FW_VERSION[0],
        fw_minor=FW_VERSION[1],
        fw_patch=FW_VERSION[2],
        device_uid=uid,
        gyro_part=SensorPart.ITG3200,
        accel_part=SensorPart.ADXL345,
        gyro_chip_id=0x69,
        accel_chip_id=0xE5,
        sample_period_us=sample_period_us,
        schema_hash=SCHEMA_HASH,
        capabilities=int(CAPABILITIES),
        param_count=len(PARAM_SPECS),
        tx_buffer_bytes=tx_buffer_bytes,
        gyro_lsb_per_dps=GYRO_LSB_PER_DPS,
        accel_lsb_per_g=ACCEL_LSB_PER_G,
        temp_lsb_per_degc=TEMP_LSB_PER_DEGC,
        temp_offset_degc=TEMP_OFFSET_DEGC,
        board_name="mbed-LPC1768-sim",
        fw_build=int.from_bytes(hashlib.sha256(__version__.encode()).digest()[:4], "little"),
        boot_id=boot_id,
        uptime_ms=uptime_ms,
    )
    if overrides:
        info = dataclasses.replace(info, **dict(overrides))  # type: ignore[arg-type]  # a lie, for hosts
    if minor >= 1:
        return info
    return RawPayload(MsgType.DEVICE_INFO, encode_payload(info)[:DEVICE_INFO_1_0_BYTES])  # the 1.0 layout
