"""A time the board was gone during a capture, as the recorder tells it (pure)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Outage:
    """A time the board was gone during a capture: host clock, ns since the Unix epoch; end_ns None when the
    capture ended before it came back."""

    start_ns: int
    end_ns: int | None
    reason: str

    def to_json(self) -> dict[str, object]:
        """As the capture's summary metadata holds it."""
        return {"start_ns": self.start_ns, "end_ns": self.end_ns, "reason": self.reason}
