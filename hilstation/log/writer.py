"""Writing a capture: MCAP with the layout of docs/log-format.md, flushed and synced every second.

A killed process or a power cut loses at most the last second: every second the open chunk is closed,
written and fsynced, and a reader recovers every complete chunk of a file that was cut. A write error
(disk full, file-size limit, unplugged drive) raises CaptureIOError; what was flushed before stays
readable.

The file is written under its own name from the start (a killed capture leaves a readable file there), so
each flush and the close also check that the path still names the open file: a file deleted with its folder
would otherwise take the samples with it when the process exits while the capture said "complete". A deleted
file stops the capture at the next flush (CaptureIOError); a file moved or renamed (it still has a name) is
finished and then reported with its new name (CaptureIOError at close, exit 5 either way).
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from pathlib import Path
from typing import IO, Any

import numpy as np
import numpy.typing as npt

from hilstation import __version__
from hilstation.errors import HilstationError
from hilstation.log import layout, schemas
from hilstation.log.mcap_writer import MESSAGE_OVERHEAD, McapWriter

FLUSH_INTERVAL_S = 1.0
# An accelerated capture receives minutes of samples per wall-clock second: flush by volume too, which
# also bounds the memory of the open chunk.
FLUSH_BYTES = 256 << 10

_JSON_SCHEMAS = {  # topic -> its JSON schema (log/schemas.py)
    layout.STATUS_TOPIC: schemas.status_schema(),
    layout.EVENT_TOPIC: schemas.event_schema(),
    layout.LOG_TOPIC: schemas.log_schema(),
    schemas.FOXGLOVE_LOG_TOPIC: schemas.foxglove_log_schema(),  # the device log again, for Foxglove's Log panel
}


class CaptureIOError(HilstationError):
    """The capture file cannot be created or written.

    Example: the disk filled up mid-run; the message says how much of the run the file still holds.
    """

    exit_code = 5


class CaptureWriter:
    """One capture file. Call close() (or use as a context manager) to write its index and summary."""

    def __init__(
        self,
        path: Path,
        *,
        raw_frames: bool = False,
        overwrite: bool = False,
        flush_interval_s: float | None = FLUSH_INTERVAL_S,
        data_crc: bool = True,
    ) -> None:
        """flush_interval_s: close the open chunk at least this often (wall time); None flushes by volume only,
        which makes the file's bytes depend on its content alone (a conversion, whose source still exists).
        data_crc: the data section's CRC in the data end record (what `info` checks the metadata with; a
        function of the bytes, so a conversion's bytes still depend on its content alone); False writes 0, as
        files made before it did (the tests make such files to check how they are read)."""
        self.path = path
        self._flush_interval_s = flush_interval_s
        self.samples_written = 0
        self._flushed_samples = 0  # samples on disk: written before the last flush that succeeded
        self._last_flush = time.monotonic()
        self._unflushed = 0
        self._failed: OSError | None = None
        try:
            self._file: IO[bytes] = path.open("wb" if overwrite else "xb")
        except FileExistsError:
            raise CaptureIOError(f"{path} exists; choose another name or pass --force to replace it") from None
        except OSError as exc:
            raise CaptureIOError(f"cannot create {path}: {exc.strerror}") from exc
        opened = os.fstat(self._file.fileno())
        self._identity = (opened.st_dev, opened.st_ino)  # what self.path must go on naming (_check_path)
        self._moved_to: str | None = None
        self._writer = McapWriter(self._file, chunk_size=64 << 20, data_crc=data_crc)
        try:
            self._guard(self._start, raw_frames)
        except CaptureIOError:
            self.close()  # removes the file: it holds no sample
            raise

    def _start(self, raw_frames: bool) -> None:
        w = self._writer
        w.start(profile=layout.PROFILE, library=f"hilstation {__version__}")
        sample_schema = w.register_schema(layout.SAMPLE_SCHEMA_NAME, "ros2msg", layout.SAMPLE_SCHEMA.encode())
        self.sample_channel = w.register_channel(layout.SAMPLE_TOPIC, "cdr", sample_schema)
        self._json_channels: dict[str, int] = {}
        for topic, schema in _JSON_SCHEMAS.items():
            schema_id = w.register_schema(schema["title"], "jsonschema", json.dumps(schema).encode())
            self._json_channels[topic] = w.register_channel(topic, "json", schema_id)
        self.raw_channel = w.register_channel(layout.RAW_TOPIC, "hilstation-wire", 0) if raw_frames else None

    def _guard(self, fn: Any, *args: Any) -> Any:
        if self._failed is not None:
            raise self._error(self._failed)
        try:
            return fn(*args)
        except OSError as exc:
            self._failed = exc
            raise self._error(exc) from exc

    def _error(self, exc: OSError) -> CaptureIOError:
        why = exc.strerror or exc
        if self._flushed_samples == 0:
            return CaptureIOError(
                f"writing {self.path} failed ({why}) before any sample was on disk; the file holds no samples "
                "and is removed"
            )
        return CaptureIOError(
            f"writing {self.path} failed ({why}) after {self.samples_written} samples; the file keeps the "
            f"{self._flushed_samples} flushed before (to about a second before the failure), and "
            "`hilstation info` reads it"
        )

    @property
    def failed(self) -> bool:
        """A write failed; the file holds what was flushed before."""
        return self._failed is not None

    # -- records ------------------------------------------------------------------------------------

    def metadata(self, name: str, values: dict[str, Any]) -> None:
        """A metadata record; values are stored as strings (non-strings as JSON)."""
        data = {k: v if isinstance(v, str) else json.dumps(v) for k, v in values.items()}
        self._guard(self._writer.add_metadata, name, data)

    def sample(
        self, payload: bytes, *, host_time_ns: int, device_time_us: int, seq: int, device_log_time_ns: int | None = None
    ) -> None:
        """A sample. Its MCAP log_time is the host's receive time and publish_time the device time; with
        device_log_time_ns (a capture on the device's clock, docs/log-format.md) log_time is that and
        publish_time the receive time."""
        log_ns, publish_ns = (
            (host_time_ns, device_time_us * 1000) if device_log_time_ns is None else (device_log_time_ns, host_time_ns)
        )
        self._guard(self._writer.add_message, self.sample_channel, log_ns, payload, publish_ns, seq & 0xFFFFFFFF)
        self.samples_written += 1
        self._unflushed += len(payload) + MESSAGE_OVERHEAD

    def samples(
        self,
        payloads: npt.NDArray[np.uint8],
        *,
        host_time_ns: int,
        device_time_us: npt.NDArray[np.int64],
        seq: npt.NDArray[np.int64],
        device_log_time_ns: npt.NDArray[np.int64] | None = None,
    ) -> None:
        """Samples received together: payloads (n, SAMPLE_BYTES), the others (n,). The same records as
        sample() for each, with one receive time."""
        n = len(payloads)
        host = np.full(n, host_time_ns, dtype=np.int64)
        log_ns, publish_ns = (host, device_time_us * 1000) if device_log_time_ns is None else (device_log_time_ns, host)
        self._guard(self._writer.add_messages, self.sample_channel, log_ns, publish_ns, seq & 0xFFFFFFFF, payloads)
        self.samples_written += n
        self._unflushed += n * (layout.SAMPLE_BYTES + MESSAGE_OVERHEAD)

    def json(self, topic: str, record: dict[str, Any], *, host_time_ns: int, log_time_ns: int | None = None) -> None:
        """A JSON message (status, event, log); every one carries host_time_ns. Its MCAP log_time is that, or
        log_time_ns (a capture on the device's clock)."""
        data = json.dumps({**record, "host_time_ns": host_time_ns}, separators=(",", ":")).encode()
        log_ns = host_time_ns if log_time_ns is None else log_time_ns
        self._guard(self._writer.add_message, self._json_channels[topic], log_ns, data, host_time_ns)
        self._unflushed += len(data) + MESSAGE_OVERHEAD

    def raw(self, data: bytes, *, host_time_ns: int) -> None:
        if self.raw_channel is not None:
            self._guard(self._writer.add_message, self.raw_channel, host_time_ns, data, host_time_ns)

    # -- durability ---------------------------------------------------------------------------------

    def flush_if_due(self, now_s: float | None = None) -> bool:
        """Close the open chunk and fsync if it holds FLUSH_BYTES or the flush interval has passed; True if it did."""
        if self._unflushed < FLUSH_BYTES:
            if self._flush_interval_s is None:
                return False
            now = time.monotonic() if now_s is None else now_s
            if now - self._last_flush < self._flush_interval_s:
                return False
        self.flush()
        return True

    def flush(self) -> None:
        def do() -> None:
            self._writer.flush()
            os.fsync(self._file.fileno())

        self._guard(do)
        self._flushed_samples = self.samples_written
        self._unflushed = 0
        self._last_flush = time.monotonic()
        self._check_path()

    def _check_path(self) -> None:
        """CaptureIOError when the path no longer names the open file and the file has no name left (deleted,
        or its folder removed): its samples go when the process ends. A file moved or renamed is noted
        (moved_to) and finished: close() reports it."""
        if self._path_names_the_file():
            return
        if os.fstat(self._file.fileno()).st_nlink > 0:  # still named somewhere: moved, renamed or hard-linked
            self._moved_to = self._current_name()
            return
        self._failed = FileNotFoundError(2, "deleted")
        raise CaptureIOError(
            f"{self.path} was deleted while recording (the file or its folder was removed) after "
            f"{self.samples_written} samples: they are in no file now; the capture stopped"
        )

    def _path_names_the_file(self) -> bool:
        try:
            st = os.stat(self.path)
        except OSError:
            return False
        return (st.st_dev, st.st_ino) == self._identity

    def _current_name(self) -> str:
        """The open file's name now (Linux: /proc/self/fd), or 'another name' where it cannot be told."""
        try:
            return os.readlink(f"/proc/self/fd/{self._file.fileno()}")
        except OSError:
            return "another name"

    def close(self) -> None:
        """Write the index and summary and close the file (after an I/O error: just close it)."""
        try:
            if self._failed is None:
                self._guard(self._writer.finish)
                self._guard(os.fsync, self._file.fileno())
                self._check_path()
                if self._moved_to is not None and not self._path_names_the_file():
                    raise CaptureIOError(
                        f"{self.path} no longer names the capture: the file was moved to {self._moved_to} while "
                        f"recording; it is complete there ({self.samples_written} samples)"
                    )
        finally:
            with contextlib.suppress(OSError):  # the error that matters was raised by the write that failed
                self._file.close()
            if self._failed is not None and self._flushed_samples == 0 and self._path_names_the_file():
                with contextlib.suppress(OSError):  # a file with no sample on disk is no capture: not left behind
                    self.path.unlink()

    def __enter__(self) -> CaptureWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
