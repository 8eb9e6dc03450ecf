"""The firmware's transmit buffer: frames go in whole or not at all, and nothing ever blocks."""

from __future__ import annotations

from collections.abc import Callable

from hilstation.protocol import MAX_FRAME

# Room always left for one maximum-size reply (COBS worst case plus delimiter), PROTOCOL.md 6.3
REPLY_RESERVE = MAX_FRAME + 2


class TxBuffer:
    """A byte FIFO of fixed capacity, with its high-water mark."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self._data = bytearray()
        self.highwater = 0
        # set while the UART sends into nothing (an outage at speed=max): each frame leaves at once and only
        # its length is told (the link counts it lost), so a day-long outage needs no byte of it kept
        self.sink: Callable[[int], None] | None = None

    def __len__(self) -> int:
        return len(self._data)

    @property
    def free(self) -> int:
        return self.capacity - len(self._data)

    def offer(self, frame: bytes, *, reserve: int = 0) -> bool:
        """Queue the frame if it fits with `reserve` bytes to spare; False (caller counts a drop) if not."""
        if self.sink is not None:
            self.sink(len(frame))
            return True
        if len(frame) + reserve > self.free:
            return False
        self._data += frame
        self.highwater = max(self.highwater, len(self._data))
        return True

    def offer_frames(self, frames: bytes, frame_bytes: int, *, reserve: int = 0) -> int:
        """Frames of frame_bytes each, concatenated: offer() each in turn, with no sink set (frames nobody
        sees are not framed: the firmware tells the sink their bytes); returns how many were queued (the
        first ones: once one does not fit, none after it does)."""
        count = len(frames) // frame_bytes
        fit = min(count, max(0, (self.free - reserve) // frame_bytes))
        if fit:
            self._data += frames[: fit * frame_bytes]
            self.highwater = max(self.highwater, len(self._data))
        return fit

    def take(self, n: int) -> bytes:
        """Up to n bytes from the front."""
        out = bytes(self._data[:n])
        del self._data[:n]
        return out

    def clear(self) -> None:
        self._data.clear()
