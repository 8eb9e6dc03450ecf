"""The capture browser's data: a capture's traces on its sample clock, its events, and the Allan deviation of
any span of it (no drawing here: hilstation/plots/viewer.py draws)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hilstation.calib.allan import AllanCurve, allan_curves
from hilstation.errors import UsageError
from hilstation.log.events import EventMark, event_marks, sample_clock_s
from hilstation.log.reader import Damage, accept_damage, load_capture

F64 = npt.NDArray[np.float64]
MIN_ALLAN_SAMPLES = 20  # a span shorter than this has no Allan deviation worth drawing


@dataclass(frozen=True)
class CaptureView:
    """A capture in units, every sample: t_s (N,) on the sample clock (s); gyro_dps, accel_g (N, 3); the board's
    pitch_deg, roll_deg (N,); temp_degc (N,) or None when the source had no temperature; marks: its events."""

    path: Path
    board: str
    ts_s: float
    t_s: F64
    gyro_dps: F64
    accel_g: F64
    pitch_deg: F64
    roll_deg: F64
    temp_degc: F64 | None
    marks: tuple[EventMark, ...]
    lost_samples: int
    truncated: str | None
    damage: Damage = field(default_factory=Damage)  # what reading the capture skipped (allowed by the caller)

    @property
    def samples(self) -> int:
        return int(self.t_s.size)

    def span(self, t0_s: float, t1_s: float) -> tuple[int, int]:
        """The sample index range [start, stop) of the received samples between t0_s and t1_s."""
        lo, hi = sorted((t0_s, t1_s))
        return int(np.searchsorted(self.t_s, lo)), int(np.searchsorted(self.t_s, hi, side="right"))

    def gyro_allan(self, t0_s: float, t1_s: float) -> list[AllanCurve]:
        """The Allan deviation (deg/s) of each gyro axis over the span, taus log-spaced to a quarter of it; []
        for a span of fewer than MIN_ALLAN_SAMPLES samples. The samples are taken as they were received (a gap
        inside the span is closed up)."""
        start, stop = self.span(t0_s, t1_s)
        if stop - start < MIN_ALLAN_SAMPLES:
            return []
        return allan_curves(self.gyro_dps[start:stop], self.ts_s)


def load_view(path: Path, *, allow_damaged: bool = False) -> CaptureView:
    """The whole capture, in units (raises UsageError for a file that is not a capture, or holds no samples)."""
    c = load_capture(path, data_crc=True)
    accept_damage(path, c.damage, allow_damaged=allow_damaged)
    if c.samples.size == 0:
        raise UsageError(f"{path} holds no samples")
    clock = sample_clock_s(c)
    temp = c.temp_degc if c.meta("hilstation.source").get("temperature", True) else None
    return CaptureView(
        path,
        str(c.device.get("board_name", "?")),
        c.sample_period_s,
        clock,
        c.gyro_dps,
        c.accel_g,
        c.samples["pitch_deg"].astype(np.float64),
        c.samples["roll_deg"].astype(np.float64),
        temp,
        tuple(event_marks(c, clock)),
        c.lost_samples,
        c.truncated,
        c.damage,
    )
