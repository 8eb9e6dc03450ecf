"""What the history answers: every board with its flags (`boards`), one board's timeline (`timeline`).

A board is flagged "bias-moved" when, on some axis, its gyro bias moved between its previous calibration and its
last by more than the two estimates' intervals allow, |b2 - b1| > sqrt(h1^2 + h2^2) (h: the 95 % half-widths),
and "stale" when its last calibration is older than the limit (days) the caller sets, or it has none.
"""

from __future__ import annotations

import calendar
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import sqlalchemy as sa

from hilstation.errors import UsageError
from hilstation.history import DEFAULT_STALE_DAYS, schema

Triple = tuple[float | None, float | None, float | None]


@dataclass(frozen=True)
class CalibrationPoint:
    """One calibration of a board: when (updated_utc), the record's path, per axis (x, y, z) the gyro bias (deg/s)
    and its 95 % half-width, ARW (deg/sqrt(h)), bias instability (deg/h), RRW (deg/h/sqrt(h)); the accelerometer
    offsets (g); the temperature range (degC); and per axis whether the bias moved beyond the intervals since the
    previous calibration (None: the first, or a figure missing)."""

    updated_utc: str
    record_path: str
    bias_dps: Triple
    bias_ci95_dps: Triple
    arw_deg_per_sqrt_h: Triple
    bias_instability_deg_per_h: Triple
    rrw_deg_per_h_per_sqrt_h: Triple
    accel_offset_g: Triple
    temp_min_degc: float | None
    temp_max_degc: float | None
    temp_mean_degc: float | None
    moved: tuple[bool | None, bool | None, bool | None]


@dataclass(frozen=True)
class BoardSummary:
    """One board as `hilstation boards` lists it; flags: "bias-moved", "stale" (module docstring)."""

    uid: str
    board_name: str
    gyro_part: str | None
    accel_part: str | None
    first_seen_utc: str
    last_seen_utc: str
    last_calibrated_utc: str | None
    last_pushed_utc: str | None
    calibrations: int
    flags: tuple[str, ...]


@dataclass(frozen=True)
class PushPoint:
    """One push: when, its outcome, whether it was saved to flash, what it pushed (the push log's fields)."""

    pushed_utc: str
    outcome: str
    saved: bool
    what: dict[str, Any] | None


@dataclass(frozen=True)
class CapturePoint:
    """One capture: its start (UTC), path, sha256, device time span (s), samples and lost samples."""

    started_utc: str | None
    path: str
    sha256: str
    device_span_s: float | None
    samples: int | None
    lost_samples: int | None


@dataclass(frozen=True)
class Timeline:
    """A board's history in time order: its summary, calibrations, pushes and captures."""

    board: BoardSummary
    calibrations: tuple[CalibrationPoint, ...]
    pushes: tuple[PushPoint, ...]
    captures: tuple[CapturePoint, ...]


def moved_beyond(b1: float | None, h1: float | None, b2: float | None, h2: float | None) -> bool | None:
    """Whether two bias estimates (deg/s) with 95 % half-widths h1, h2 differ by more than sqrt(h1^2 + h2^2); None
    when a figure is missing."""
    if b1 is None or h1 is None or b2 is None or h2 is None:
        return None
    return abs(b2 - b1) > math.hypot(h1, h2)


def _epoch_s(utc: str) -> float | None:
    try:
        return float(calendar.timegm(time.strptime(utc, "%Y-%m-%dT%H:%M:%SZ")))
    except ValueError:
        return None


def _triple(row: Any, pattern: str) -> Triple:
    x, y, z = (row._mapping[pattern.format(a)] for a in schema.AXES)
    return (x, y, z)


def _moved(prev: Any, cur: Any) -> tuple[bool | None, bool | None, bool | None]:
    b1, h1 = _triple(prev, "gyro_bias_{}_dps"), _triple(prev, "gyro_bias_{}_ci95_dps")
    b2, h2 = _triple(cur, "gyro_bias_{}_dps"), _triple(cur, "gyro_bias_{}_ci95_dps")
    x, y, z = (moved_beyond(b1[i], h1[i], b2[i], h2[i]) for i in range(3))
    return (x, y, z)


def _flags(last_two: Sequence[Any], stale_days: float, now_s: float) -> tuple[str, ...]:
    flags = []
    if len(last_two) == 2 and any(_moved(last_two[1], last_two[0])):
        flags.append("bias-moved")
    last = _epoch_s(last_two[0].updated_utc) if last_two else None
    if last is None or now_s - last > stale_days * 86400.0:
        flags.append("stale")
    return tuple(flags)


_BIAS_COLUMNS = [f"gyro_bias_{a}_dps" for a in schema.AXES] + [f"gyro_bias_{a}_ci95_dps" for a in schema.AXES]


def board_summaries(
    conn: sa.Connection, *, stale_days: float = DEFAULT_STALE_DAYS, uid: str | None = None, now_s: float | None = None
) -> list[BoardSummary]:
    """Every board (or the one uid), by uid: last calibrated and pushed (UTC), its count of calibrations, flags.
    Four queries whatever the number of boards (the last two calibrations of each through a window function)."""
    b, c, p = schema.boards, schema.calibrations, schema.pushes
    now = time.time() if now_s is None else now_s
    where_b = [b.c.uid == uid] if uid is not None else []
    boards = conn.execute(sa.select(b).where(*where_b).order_by(b.c.uid)).all()
    counts = dict(
        conn.execute(
            sa.select(c.c.uid, sa.func.count()).where(*([c.c.uid == uid] if uid else [])).group_by(c.c.uid)
        ).all()
    )
    pushed = dict(
        conn.execute(
            sa.select(p.c.uid, sa.func.max(p.c.pushed_utc)).where(*([p.c.uid == uid] if uid else [])).group_by(p.c.uid)
        ).all()
    )
    rank = sa.func.row_number().over(partition_by=c.c.uid, order_by=(c.c.updated_utc.desc(), c.c.id.desc()))
    ranked = (
        sa.select(c.c.uid, c.c.updated_utc, *(c.c[n] for n in _BIAS_COLUMNS), rank.label("rank"))
        .where(*([c.c.uid == uid] if uid else []))
        .subquery()
    )
    last_two: dict[str, list[Any]] = {}
    for row in conn.execute(sa.select(ranked).where(ranked.c.rank <= 2).order_by(ranked.c.uid, ranked.c.rank)):
        last_two.setdefault(row.uid, []).append(row)
    out = []
    for row in boards:
        mine = last_two.get(row.uid, [])
        out.append(
            BoardSummary(
                uid=row.uid,
                board_name=row.board_name,
                gyro_part=row.gyro_part,
                accel_part=row.accel_part,
                first_seen_utc=row.first_seen_utc,
                last_seen_utc=row.last_seen_utc,
                last_calibrated_utc=mine[0].updated_utc if mine else None,
                last_pushed_utc=pushed.get(row.uid),
                calibrations=int(counts.get(row.uid, 0)),
                flags=_flags(mine, stale_days, now),
            )
        )
    return out


def board_timeline(
    conn: sa.Connection, uid: str, *, stale_days: float = DEFAULT_STALE_DAYS, now_s: float | None = None
) -> Timeline:
    """The board's timeline (calibrations, pushes, captures in time order); UsageError if the history has no such
    board."""
    found = board_summaries(conn, stale_days=stale_days, uid=uid, now_s=now_s)
    if not found:
        raise UsageError(f"the history has no board {uid}")
    c, p, k = schema.calibrations, schema.pushes, schema.captures
    cols = [col for col in c.c if col.name not in ("record_json",)]
    rows = conn.execute(sa.select(*cols).where(c.c.uid == uid).order_by(c.c.updated_utc, c.c.id)).all()
    points = []
    for i, row in enumerate(rows):
        points.append(
            CalibrationPoint(
                updated_utc=row.updated_utc,
                record_path=row.record_path,
                bias_dps=_triple(row, "gyro_bias_{}_dps"),
                bias_ci95_dps=_triple(row, "gyro_bias_{}_ci95_dps"),
                arw_deg_per_sqrt_h=_triple(row, "arw_{}_deg_per_sqrt_h"),
                bias_instability_deg_per_h=_triple(row, "bias_instability_{}_deg_per_h"),
                rrw_deg_per_h_per_sqrt_h=_triple(row, "rrw_{}_deg_per_h_per_sqrt_h"),
                accel_offset_g=_triple(row, "accel_offset_{}_g"),
                temp_min_degc=row.temp_min_degc,
                temp_max_degc=row.temp_max_degc,
                temp_mean_degc=row.temp_mean_degc,
                moved=_moved(rows[i - 1], row) if i else (None, None, None),
            )
        )
    pushes = tuple(
        PushPoint(r.pushed_utc, r.outcome, bool(r.saved), r.what_json)
        for r in conn.execute(sa.select(p).where(p.c.uid == uid).order_by(p.c.pushed_utc, p.c.id))
    )
    captures = tuple(
        CapturePoint(r.started_utc, r.path, r.sha256, r.device_span_s, r.samples, r.lost_samples)
        for r in conn.execute(sa.select(k).where(k.c.uid == uid).order_by(k.c.started_utc, k.c.id))
    )
    return Timeline(found[0], tuple(points), pushes, captures)
