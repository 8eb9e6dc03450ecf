"""Where a pass puts the samples it finds (the Sink protocol): Rows fills one pair of arrays for load_capture,
Pending keeps each chunk's own for a CaptureStream, Counted only counts them for verify_capture."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from hilstation.log import layout
from hilstation.log.reader.sample_record import PAYLOAD_AT, PAYLOAD_VOID, SAMPLE_RECORD_STEP


class Sink(Protocol):
    """Takes the sample records of a chunk: add, rows of a record's bytes each; add_at, the records that start at
    offsets `at` of data. receive_time_in_publish: a capture on the device's clock (the receive time is in
    publish_time, not log_time)."""

    def add(self, records: npt.NDArray[np.uint8], *, receive_time_in_publish: bool = False) -> None: ...

    def add_at(self, data: bytes, at: npt.NDArray[np.int64], *, receive_time_in_publish: bool = False) -> None: ...


class Pending:
    """A stream's sink: each chunk's samples in arrays of their own, until the stream hands them on."""

    def __init__(self) -> None:
        self.chunks: list[tuple[npt.NDArray[Any], npt.NDArray[np.int64]]] = []

    def add(self, records: npt.NDArray[np.uint8], *, receive_time_in_publish: bool = False) -> None:
        rows = Rows(records.shape[0])
        rows.add(records, receive_time_in_publish=receive_time_in_publish)
        self.chunks.append(rows.result())

    def add_at(self, data: bytes, at: npt.NDArray[np.int64], *, receive_time_in_publish: bool = False) -> None:
        rows = Rows(at.size)
        rows.add_at(data, at, receive_time_in_publish=receive_time_in_publish)
        self.chunks.append(rows.result())


class Rows:
    """The samples (SAMPLE_DTYPE) and their log times (int64 ns), filled chunk by chunk in record order into
    arrays allocated once for `capacity` rows (grown only past a bound a damaged header got wrong)."""

    def __init__(self, capacity: int) -> None:
        self.n = 0
        self._allocate(capacity)

    def _allocate(self, capacity: int) -> None:
        self.samples = np.empty(capacity, dtype=layout.SAMPLE_DTYPE)
        self.host_ns = np.empty(capacity, dtype=np.int64)
        # byte views of the same memory, one row per sample: what a run's columns are copied into
        self._sample_bytes = self.samples.view(np.uint8).reshape(-1, layout.SAMPLE_BYTES)
        self._host_bytes = self.host_ns.view(np.uint8).reshape(-1, 8)

    def add(self, records: npt.NDArray[np.uint8], *, receive_time_in_publish: bool = False) -> None:
        """Copy out the payload and receive time columns of sample records (one record's bytes a row): the
        receive time is the log_time, or the publish_time of a capture on the device's clock. (Slicing the
        columns of a chunk's hundred records is 5% faster on a stream than gathering them as add_at does.)"""
        at = 8 if receive_time_in_publish else 16  # log_time sits 16 bytes before the payload, publish_time 8
        payload = PAYLOAD_AT  # where the payload starts in a sample record
        stop = self.n + records.shape[0]
        if stop > self.samples.size:
            self._grow(stop)
        self._sample_bytes[self.n : stop] = records[:, payload : payload + layout.SAMPLE_BYTES]
        # after channel_id u16 and sequence u32: log_time u64, publish_time u64, then the payload
        self._host_bytes[self.n : stop] = records[:, payload - at : payload - at + 8]
        self.n = stop

    def add_at(self, data: bytes, at: npt.NDArray[np.int64], *, receive_time_in_publish: bool = False) -> None:
        """Copy out the sample records that start at offsets `at` of data, gathered straight into the rows
        (one gather for the payloads, one for the receive times): the payload, and the receive time (the
        log_time, or the publish_time of a capture on the device's clock)."""
        stop = self.n + at.size
        if stop > self.samples.size:
            self._grow(stop)
        payload = PAYLOAD_AT  # where the payload starts in a sample record
        time_at = payload - (8 if receive_time_in_publish else 16)
        size = len(data) - SAMPLE_RECORD_STEP + 1  # every offset a whole record can start at
        payloads = np.ndarray((size,), dtype=PAYLOAD_VOID, buffer=data, offset=payload, strides=(1,))
        times = np.ndarray((size,), dtype="<i8", buffer=data, offset=time_at, strides=(1,))
        # fancy indexing copies each element with one memcpy; np.take(..., out=) took 0.3 us an element
        self.samples.view(PAYLOAD_VOID)[self.n : stop] = payloads[at]
        self.host_ns[self.n : stop] = times[at]
        self.n = stop

    def _grow(self, need: int) -> None:
        samples, host_ns = self.samples, self.host_ns
        self._allocate(max(need, samples.size * 3 // 2, 1024))
        self.samples[: self.n] = samples[: self.n]
        self.host_ns[: self.n] = host_ns[: self.n]

    def result(self) -> tuple[npt.NDArray[Any], npt.NDArray[np.int64]]:
        """The rows filled (views while the bound was close; copies where a damaged bound left much unused)."""
        if self.n < 0.9 * self.samples.size:
            return self.samples[: self.n].copy(), self.host_ns[: self.n].copy()
        return self.samples[: self.n], self.host_ns[: self.n]


class Counted:
    """A sink that only counts the samples handed to it (verify_capture: every chunk read, nothing kept)."""

    def __init__(self) -> None:
        self.n = 0

    def add(self, records: npt.NDArray[np.uint8], *, receive_time_in_publish: bool = False) -> None:
        self.n += records.shape[0]

    def add_at(self, data: bytes, at: npt.NDArray[np.int64], *, receive_time_in_publish: bool = False) -> None:
        self.n += at.size
