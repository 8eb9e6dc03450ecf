"""A capture as loaded: its samples and receive times, its metadata (Described: the device, its scales), its
STATUS, event and log messages, and what the pass over the file could not read (Damage)."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, overload

import numpy as np
import numpy.typing as npt

from hilstation.errors import HilstationError
from hilstation.log import layout
from hilstation.log.capture_events import CaptureEvent


class CaptureFormatError(HilstationError):
    """A file that is not a (readable) hilstation capture.

    Example: a ROS 2 bag passed to `hilstation info`, or a file that is not MCAP at all.
    """

    exit_code = 2


class DamagedCaptureError(HilstationError):
    """A capture some of whose data could not be read (a damaged chunk, a malformed record, a record cut by the
    file's end), read by a command the user did not allow to go on without it (--allow-damaged).

    Example: `hilstation convert run.mcap ...` on a file with one flipped bit in a chunk.
    """

    exit_code = 3


@dataclass(frozen=True)
class Damage:
    """What a pass over a capture could not read, counted: damaged_chunks (a CRC or decompression failed, or a
    header no writer makes), malformed_records (inner lengths that do not fit), torn_tail_bytes (a record cut by
    the end of the file that may have held data: a write failed or the disk filled; 0 when the file ends on a
    record boundary or in an index record), and what was read: samples_read in chunks_read chunks. finished:
    the data end record was met (False: the capture did not finish, killed or cut)."""

    damaged_chunks: int = 0
    malformed_records: int = 0
    torn_tail_bytes: int = 0
    samples_read: int = 0
    chunks_read: int = 0
    finished: bool = True
    data_crc_failed: bool = False  # the data section fails its CRC (checked when asked: data_crc=True)
    messages_unread: int = 0  # the summary's message count less the messages read (load_capture of a whole file)

    @property
    def skipped(self) -> bool:
        """Some of the file's data was not read, or cannot be trusted: what a command must say, and refuse
        unless allowed."""
        return bool(
            self.damaged_chunks
            or self.malformed_records
            or self.torn_tail_bytes
            or self.data_crc_failed
            or self.messages_unread
        )

    def describe(self) -> str:
        """One phrase: what was skipped and what was read ('' when nothing was skipped)."""
        if not self.skipped:
            return ""
        parts = []
        if self.damaged_chunks:
            parts.append(f"{self.damaged_chunks} damaged chunk(s)")
        if self.malformed_records:
            parts.append(f"{self.malformed_records} malformed record(s)")
        if self.torn_tail_bytes:
            parts.append(f"the file's last {self.torn_tail_bytes} bytes (a record cut short or its length damaged)")
        if self.messages_unread and not parts:  # a record read as another kind: its messages are what is missing
            parts.append(f"{self.messages_unread} of the messages the summary counts (a record's opcode damaged)")
        read = f"{self.samples_read} samples read from {self.chunks_read} chunk(s)"
        crc = (
            "the data section fails its CRC outside the chunks (a metadata, schema or channel record: what the "
            "file says of the device and its scales cannot be trusted)"
        )
        if not parts:
            return f"{crc}; {read}"
        return f"{' and '.join(parts)} skipped; {read}" + (f"; {crc}" if self.data_crc_failed else "")


def accept_damage(path: Path | str, damage: Damage | None, *, allow_damaged: bool) -> None:
    """DamagedCaptureError when the pass skipped data (damage.skipped) and the user did not allow it; the one
    check every command that reads samples makes before it uses them."""
    if damage is not None and damage.skipped and not allow_damaged:
        raise DamagedCaptureError(f"{path}: {damage.describe()}; pass --allow-damaged to go on with what was read")


class Described:
    """What a capture's metadata records say: the device, its parameters, its scales and sample period.
    Needs `path` and `metadata` (record name -> its string values)."""

    path: Path
    metadata: dict[str, dict[str, str]]

    def meta(self, name: str) -> dict[str, Any]:
        """A metadata record with JSON values decoded where they are JSON."""
        return decode_meta(self.metadata.get(name, {}))

    @property
    def device(self) -> dict[str, Any]:
        return self.meta(layout.META_DEVICE)

    @property
    def parameters(self) -> dict[str, Any]:
        return self.meta(layout.META_PARAMETERS)

    def scale(self, key: str) -> float:
        """A scale of the device record (gyro_lsb_per_dps, accel_lsb_per_g, temp_lsb_per_degc): a finite
        number above 0, or CaptureFormatError saying which is missing or wrong."""
        value = self.device.get(key)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise CaptureFormatError(f"{self.path}: the device record has no {key}")
        if not math.isfinite(value) or value <= 0:
            raise CaptureFormatError(f"{self.path}: the device record's {key} is {value!r}, not a number above 0")
        return float(value)

    @property
    def has_temperature(self) -> bool:
        """False when the samples carry no die temperature (an imported recording without one)."""
        return bool(self.meta("hilstation.source").get("temperature", True))

    @property
    def temp_offset_degc(self) -> float:
        """The device record's temperature at raw 0 (degC; 0 when it has none), or CaptureFormatError."""
        offset = self.device.get("temp_offset_degc", 0.0)
        if isinstance(offset, bool) or not isinstance(offset, int | float) or not math.isfinite(offset):
            raise CaptureFormatError(f"{self.path}: the device record's temp_offset_degc is {offset!r}, not a number")
        return float(offset)

    @property
    def sample_period_s(self) -> float:
        """The device record's sample_period_us in seconds (10 ms when it has none)."""
        value = self.device.get("sample_period_us", 10_000)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
            raise CaptureFormatError(f"{self.path}: the device record's sample_period_us is {value!r}, not above 0")
        return float(value) / 1e6


@dataclass(frozen=True)
class Capture(Described):
    """A capture in memory. Sample arrays have one row per received sample, in arrival order."""

    path: Path
    samples: npt.NDArray[Any]  # SAMPLE_DTYPE rows (raw counts, device time, flags, the board's pitch/roll)
    host_time_ns: npt.NDArray[np.int64]  # when the host received each sample (ns since the Unix epoch)
    metadata: dict[str, dict[str, str]]
    statuses: Sequence[dict[str, Any]] = field(default_factory=list)  # STATUS records, parsed when first read
    events: list[CaptureEvent] = field(default_factory=list)  # log/capture_events.py
    logs: list[dict[str, Any]] = field(default_factory=list)
    channels: dict[str, int] = field(default_factory=dict)  # topic -> message count
    truncated: str | None = None  # what was cut, for a file that did not end properly
    damage: Damage = field(default_factory=Damage)  # what was skipped, counted

    # -- arrays in units ----------------------------------------------------------------------------

    @property
    def device_span_s(self) -> float:
        """Device time covered, in seconds: the sum of forward steps (a board restart starts a new clock)."""
        t = self.samples["device_time_us"].astype(np.int64)
        if t.size < 2:
            return 0.0
        steps = np.diff(t)
        steps[self._new_boot[1:]] = 0  # the step into a new boot's first sample is no device time
        return float(steps[steps > 0].sum()) / 1e6

    @property
    def _new_boot(self) -> npt.NDArray[np.bool_]:
        """Samples the capture marked as the first of a new boot (HOST_NEW_BOOT)."""
        return np.asarray((self.samples["host_flags"] & layout.HOST_NEW_BOOT) != 0, dtype=np.bool_)

    @property
    def time_s(self) -> npt.NDArray[np.float64]:
        """Device time of each sample, seconds since the first sample."""
        t = self.samples["device_time_us"].astype(np.float64)
        return (t - t[0]) / 1e6 if t.size else t

    # in units: computed in place on one new array (a second whole-length temporary is 69 MB a day per axis)

    @property
    def gyro_dps(self) -> npt.NDArray[np.float64]:
        """Gyro rate in deg/s, shape (N, 3)."""
        out = self.samples["gyro_raw_lsb"].astype(np.float64)
        out /= self.scale("gyro_lsb_per_dps")
        return out

    @property
    def accel_g(self) -> npt.NDArray[np.float64]:
        """Specific force in g, shape (N, 3)."""
        out = self.samples["accel_raw_lsb"].astype(np.float64)
        out /= self.scale("accel_lsb_per_g")
        return out

    @property
    def temp_degc(self) -> npt.NDArray[np.float64]:
        """Die temperature in degC, shape (N,)."""
        out = self.samples["temp_raw_lsb"].astype(np.float64)
        out /= self.scale("temp_lsb_per_degc")
        out += self.temp_offset_degc
        return out

    @property
    def lost_before(self) -> npt.NDArray[np.int64]:
        """Samples lost just before each received one (0 mostly), from the sequence numbers."""
        if self.samples.size == 0:
            return np.zeros(0, dtype=np.int64)
        return np.concatenate([np.zeros(1, dtype=np.int64), *self._lost_blocks()])

    @property
    def lost_samples(self) -> int:
        return sum(int(block.sum()) for block in self._lost_blocks())

    def _lost_blocks(self, size: int = 1 << 20) -> Iterator[npt.NDArray[np.int64]]:
        """lost_before of samples 1.. in blocks of `size`: a day of samples is 8.6 million, and each whole-length
        temporary of the computation would be 69 MB."""
        seq, boot = self.samples["sample_seq"], self.samples["host_flags"]
        for start in range(1, self.samples.size, size):
            stop = min(start + size, self.samples.size)
            yield lost_steps(seq[start - 1 : stop - 1], seq[start:stop], boot[start:stop])


def lost_steps(
    before_seq: npt.NDArray[np.integer], seq: npt.NDArray[np.integer], host_flags: npt.NDArray[np.integer]
) -> npt.NDArray[np.int64]:
    """Samples lost just before each sample of seq (B,), given the sequence number of the sample received
    before each (B,) and each one's host flags (B,)."""
    here = seq.astype(np.int64)
    before = before_seq.astype(np.int64)
    diff = here - before
    # the u32 counter wrapping (from near 2^32 to near 0) is loss-counted; any other step back is a restart
    wrap = (diff < 0) & (before > (1 << 32) - (1 << 20)) & (here < (1 << 20))
    step = np.where(wrap, diff + (1 << 32), diff)
    new_boot = (host_flags & layout.HOST_NEW_BOOT) != 0  # a new boot's counter is not loss
    return np.asarray(np.where((step > 0) & ~new_boot, step - 1, 0), dtype=np.int64)


def decode_meta(values: dict[str, str]) -> dict[str, Any]:
    """A metadata record's values, JSON decoded where they are JSON (the writer stores non-strings as JSON)."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        try:
            out[key] = json.loads(value)
        except (ValueError, RecursionError):  # nested past the parser's depth: a damaged or hostile record
            out[key] = value
    return out


class JsonRecords(Sequence[dict[str, Any]]):
    """JSON message payloads parsed on first access, each into a dict with host_time_ns (its log time) when it
    has none; a payload that is not a JSON object is left out, as the eager reader left it out."""

    def __init__(self, raw: list[tuple[bytes, int]]) -> None:
        self._raw = raw
        self._parsed: list[dict[str, Any]] | None = None

    def _records(self) -> list[dict[str, Any]]:
        if self._parsed is None:
            out = []
            for payload, log_time in self._raw:
                try:
                    record = json.loads(payload)
                except (ValueError, RecursionError):
                    continue
                if isinstance(record, dict):
                    record.setdefault("host_time_ns", log_time)
                    out.append(record)
            self._parsed, self._raw = out, []
        return self._parsed

    @overload
    def __getitem__(self, index: int) -> dict[str, Any]: ...
    @overload
    def __getitem__(self, index: slice) -> Sequence[dict[str, Any]]: ...
    def __getitem__(self, index: int | slice) -> dict[str, Any] | Sequence[dict[str, Any]]:
        return self._records()[index]

    def __len__(self) -> int:
        return len(self._records())
