"""Opening the board history and writing to it: SQLite in the user's data folder by default, PostgreSQL for a lab.

`open_history(None)` opens $HILSTATION_DB when it is set, else the SQLite file $XDG_DATA_HOME/hilstation/history.db
(~/.local/share/hilstation/history.db when XDG_DATA_HOME is unset or relative), created readable by its owner only,
in WAL mode with a busy timeout so that several processes write at once without losing a row. A
`postgresql://user@host/db` URL takes its credentials from libpq's own files (PGPASSFILE, a service file) or the
environment; a password in the URL works but is never shown: `redacted(url)` wherever a URL is printed.

Every write is one transaction. The schema is brought to the newest migration on open.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import socket
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import sqlalchemy as sa
from sqlalchemy.dialects import postgresql as pg_dialect
from sqlalchemy.dialects import sqlite as sqlite_dialect

from hilstation import __version__
from hilstation.errors import UsageError
from hilstation.history import DEFAULT_STALE_DAYS, schema
from hilstation.history.queries import (
    BoardSummary,
    Timeline,
    board_summaries,
    board_timeline,
)

ENV_VAR = "HILSTATION_DB"
# how long a writer waits for another's transaction before it gives up (SQLite's busy handler)
BUSY_TIMEOUT_MS = 30_000
_MIGRATIONS = Path(__file__).resolve().parent / "migrations"
# one number for every hilstation process: the PostgreSQL advisory lock that serialises schema upgrades
_MIGRATION_LOCK_KEY = 0x48495354


def now_utc() -> str:
    """The current time as the history stores it: ISO 8601 UTC to the second, "2026-12-25T14:40:27Z"."""
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def default_db_path() -> Path:
    """$XDG_DATA_HOME/hilstation/history.db, or ~/.local/share/hilstation/history.db when XDG_DATA_HOME is unset or
    not absolute (the XDG base directory specification ignores a relative one)."""
    base = os.environ.get("XDG_DATA_HOME", "")
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".local" / "share"
    return root / "hilstation" / "history.db"


def redacted(url: str | sa.URL) -> str:
    """The URL as it may be shown: its password replaced by ***."""
    try:
        parsed = sa.make_url(url) if isinstance(url, str) else url
    except sa.exc.ArgumentError:
        return "<a database URL that cannot be parsed>"
    return parsed.render_as_string(hide_password=True)


def _scrub(text: str, url: sa.URL) -> str:
    """text with the URL's password taken out (a driver's error message may quote its connection string)."""
    if url.password:
        text = text.replace(str(url.password), "***")
    return " ".join(text.split())


def _sqlite_file(url: sa.URL) -> Path | None:
    return Path(url.database) if url.database and url.database != ":memory:" else None


def _prepare_sqlite_file(path: Path) -> None:
    """The folder (0700) and the database file, created readable and writable by its owner only: a history holds
    a lab's data. SQLite gives its -wal and -shm files the database file's permissions."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o600)
        os.close(fd)
    except OSError as exc:
        raise UsageError(f"cannot open the history database {path}: {exc.strerror or exc}") from None


def _engine(url: sa.URL) -> sa.Engine:
    if url.get_backend_name() == "sqlite":
        engine = sa.create_engine(url, connect_args={"timeout": BUSY_TIMEOUT_MS / 1000})

        @sa.event.listens_for(engine, "connect")
        def _on_connect(dbapi_connection: Any, _record: Any) -> None:
            # the driver's own transaction handling off: SQLAlchemy's begin (below) takes the write lock at once,
            # so two writers queue on the busy timeout instead of one failing on a lock upgrade
            dbapi_connection.isolation_level = None
            cursor = dbapi_connection.cursor()
            cursor.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")
            cursor.execute("PRAGMA journal_mode = WAL")
            cursor.execute("PRAGMA foreign_keys = ON")
            cursor.close()

        @sa.event.listens_for(engine, "begin")
        def _on_begin(conn: sa.Connection) -> None:
            conn.exec_driver_sql("BEGIN IMMEDIATE")

        return engine
    if url.get_backend_name() == "postgresql":
        if url.get_driver_name() in ("", "psycopg2", "postgresql") or url.drivername == "postgresql":
            url = url.set(drivername="postgresql+psycopg")
        return sa.create_engine(url, pool_pre_ping=True)
    raise UsageError(f"the history database must be sqlite:/// or postgresql://, not {redacted(url)}")


def _migrate(engine: sa.Engine) -> None:
    """Upgrade the schema to the newest migration, in one transaction that holds the database's write lock (SQLite's
    BEGIN IMMEDIATE, PostgreSQL's advisory lock): two processes opening a new database at once create it once."""
    from alembic import command  # noqa: PLC0415 (alembic loads its script machinery: only when opening)
    from alembic.config import Config  # noqa: PLC0415 (as above)

    config = Config()
    config.set_main_option("script_location", str(_MIGRATIONS))
    with engine.begin() as conn:
        if conn.dialect.name == "postgresql":
            conn.execute(sa.text("SELECT pg_advisory_xact_lock(:k)"), {"k": _MIGRATION_LOCK_KEY})
        config.attributes["connection"] = conn
        command.upgrade(config, "head")


def resolve_url(url: str | None) -> str:
    """The URL the history opens: url, else $HILSTATION_DB, else the SQLite file of default_db_path()."""
    if url:
        return url
    return os.environ.get(ENV_VAR) or f"sqlite:///{default_db_path()}"


def open_history(url: str | None = None) -> History:
    """The history at url (None: $HILSTATION_DB, else the default SQLite file), its schema upgraded to the newest
    migration. A database that cannot be opened is one UsageError line naming the redacted URL."""
    text = resolve_url(url)
    try:
        parsed = sa.make_url(text)
    except sa.exc.ArgumentError:
        raise UsageError(f"not a database URL: {redacted(text)}") from None
    if parsed.get_backend_name() == "sqlite" and (path := _sqlite_file(parsed)) is not None:
        _prepare_sqlite_file(path)
    engine = _engine(parsed)
    try:
        _migrate(engine)
    except (sa.exc.SQLAlchemyError, OSError) as exc:
        engine.dispose()
        detail = _scrub(str(getattr(exc, "orig", None) or exc), parsed)
        raise UsageError(f"cannot open the history database {redacted(parsed)}: {detail}") from None
    except ModuleNotFoundError as exc:
        engine.dispose()
        raise UsageError(
            f"cannot open the history database {redacted(parsed)}: {exc.name} is not installed"
            " (pip install 'hilstation[postgres]')"
        ) from None
    return History(engine, parsed)


@dataclass(frozen=True)
class RebuildCounts:
    """What rebuild found in a folder: rows new to the database (a file already in it adds none) and files
    skipped (not a capture or a record, or unreadable)."""

    captures: int
    calibrations: int
    pushes: int
    skipped: tuple[str, ...]


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes, hex."""
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _get(doc: Any, *keys: str) -> Any:
    for k in keys:
        if not isinstance(doc, Mapping):
            return None
        doc = doc.get(k)
    return doc


def _text(value: Any) -> str | None:
    return None if value is None else str(value)


def _num(value: Any) -> float | None:
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


def calibration_columns(record_json: Mapping[str, Any]) -> dict[str, Any]:
    """The queryable columns of a calibration record (docs/calibration-record.md): the stationary estimate's gyro
    bias (deg/s) and its 95 % half-width, ARW (deg/sqrt(h)), bias instability (deg/h), RRW (deg/h/sqrt(h)) per axis,
    the accelerometer offsets (g; the tumble fit's when the record has one, else the single-position offsets) and
    the temperature range and mean (degC). None where the record does not hold the figure."""
    cols: dict[str, Any] = {}
    gyro = _get(record_json, "stationary", "gyro")
    params = _get(record_json, "parameters") or {}
    for a in schema.AXES:
        axis = _get(gyro, a) or {}
        bias = _num(axis.get("bias_dps"))
        cols[f"gyro_bias_{a}_dps"] = bias if bias is not None else _num(params.get(f"gyro_bias_{a}_dps"))
        cols[f"gyro_bias_{a}_ci95_dps"] = _num(axis.get("bias_ci95_dps"))
        cols[f"arw_{a}_deg_per_sqrt_h"] = _num(axis.get("arw_deg_per_sqrt_h"))
        cols[f"bias_instability_{a}_deg_per_h"] = _num(axis.get("bias_instability_deg_per_h"))
        cols[f"rrw_{a}_deg_per_h_per_sqrt_h"] = _num(axis.get("rrw_deg_per_h_per_sqrt_h"))
    single = _get(record_json, "stationary", "accel_single_position", "offset_g")
    for i, a in enumerate(schema.AXES):
        offset = _num(params.get(f"accel_offset_{a}_g"))
        if offset is None and isinstance(single, list) and len(single) == 3:
            offset = _num(single[i])
        cols[f"accel_offset_{a}_g"] = offset
    temp = _get(record_json, "stationary", "temperature") or {}
    span = temp.get("range_degc") if isinstance(temp, Mapping) else None
    lo, hi = (_num(span[0]), _num(span[1])) if isinstance(span, list) and len(span) == 2 else (None, None)
    cols["temp_min_degc"], cols["temp_max_degc"] = lo, hi
    mean = _num(temp.get("mean_degc")) if isinstance(temp, Mapping) else None
    cols["temp_mean_degc"] = mean if mean is not None else (None if lo is None or hi is None else (lo + hi) / 2)
    return cols


class History:
    """A board history database: its writers (one transaction each) and queries (hilstation.history.queries)."""

    def __init__(self, engine: sa.Engine, url: sa.URL) -> None:
        self.engine = engine
        self.url = url
        self.host = socket.gethostname()

    def __enter__(self) -> History:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.engine.dispose()

    @property
    def shown_url(self) -> str:
        """The database's URL as it may be printed (no password)."""
        return redacted(self.url)

    def _provenance(self) -> dict[str, str]:
        return {"hilstation_version": __version__, "host": self.host, "written_utc": now_utc()}

    @contextlib.contextmanager
    def transaction(self) -> Iterator[sa.Connection]:
        """One transaction (committed when the block ends, rolled back on an exception); a database error is one
        UsageError line naming the redacted URL."""
        try:
            with self.engine.begin() as conn:
                yield conn
        except sa.exc.SQLAlchemyError as exc:
            detail = _scrub(str(getattr(exc, "orig", None) or exc), self.url)
            raise UsageError(f"the history database {self.shown_url}: {detail}") from None

    def _insert_new(self, conn: sa.Connection, table: sa.Table, row: Mapping[str, Any]) -> bool:
        """Insert row unless it collides with a unique key already there (the same file read again); True if new."""
        insert = pg_dialect.insert if conn.dialect.name == "postgresql" else sqlite_dialect.insert
        # RETURNING, not rowcount: a driver may count -1 for a statement it cannot count
        key = next(iter(table.primary_key.columns))
        result = conn.execute(insert(table).values(**row).on_conflict_do_nothing().returning(key))
        return result.first() is not None

    def _touch_board(
        self,
        conn: sa.Connection,
        uid: str,
        seen_utc: str,
        *,
        board_name: str | None = None,
        gyro_part: str | None = None,
        accel_part: str | None = None,
    ) -> None:
        """The board's row: created when new, its first and last seen widened to seen_utc, its name and parts
        filled in where they were unknown."""
        b = schema.boards
        self._insert_new(
            conn,
            b,
            {
                "uid": uid,
                "board_name": board_name or "",
                "gyro_part": gyro_part,
                "accel_part": accel_part,
                "first_seen_utc": seen_utc,
                "last_seen_utc": seen_utc,
            },
        )
        conn.execute(sa.update(b).where(b.c.uid == uid, b.c.first_seen_utc > seen_utc).values(first_seen_utc=seen_utc))
        conn.execute(sa.update(b).where(b.c.uid == uid, b.c.last_seen_utc < seen_utc).values(last_seen_utc=seen_utc))
        for column, value in (("board_name", board_name), ("gyro_part", gyro_part), ("accel_part", accel_part)):
            if value:
                col = b.c[column]
                conn.execute(
                    sa.update(b).where(b.c.uid == uid, sa.or_(col.is_(None), col == "")).values({column: value})
                )

    def add_capture(self, path: Path, info: Mapping[str, Any], *, sha256: str | None = None) -> bool:
        """A capture file, from its capture_info (hilstation.log.summary): its board, device time span (s), samples,
        lost samples, the parameters in force, its start (UTC). One row per content (sha256; computed from the
        file when not given): True if the capture was new."""
        device = info.get("device") or {}
        uid = str(device.get("device_uid") or "")
        if not uid:
            raise UsageError(f"{path}: the capture names no board (no device_uid)")
        started = _get(info, "capture", "started_utc")
        digest = sha256 or file_sha256(path)
        with self.transaction() as conn:
            self._touch_board(
                conn,
                uid,
                str(started or now_utc()),
                board_name=_text(device.get("board_name")),
                gyro_part=_text(device.get("gyro_part")),
                accel_part=_text(device.get("accel_part")),
            )
            return self._insert_new(
                conn,
                schema.captures,
                {
                    "uid": uid,
                    "path": str(Path(path).resolve()),
                    "sha256": digest,
                    "device_span_s": _num(info.get("duration_s")),
                    "samples": info.get("samples"),
                    "lost_samples": info.get("lost_samples"),
                    "parameters_json": info.get("parameters"),
                    "started_utc": started,
                    **self._provenance(),
                },
            )

    def add_calibration(
        self, record_path: Path, record_json: Mapping[str, Any], *, capture_sha256: str | None = None
    ) -> bool:
        """A calibration record as written (its JSON, docs/calibration-record.md), with its figures as columns
        (calibration_columns). One row per record path and updated_utc: True if new."""
        uid = str(record_json.get("device_uid") or "")
        updated = str(record_json.get("updated_utc") or "")
        if not uid or not updated:
            raise UsageError(f"{record_path}: the record has no device_uid or updated_utc")
        with self.transaction() as conn:
            self._touch_board(conn, uid, updated, board_name=record_json.get("board"))
            return self._insert_new(
                conn,
                schema.calibrations,
                {
                    "uid": uid,
                    "record_path": str(Path(record_path).resolve()),
                    "updated_utc": updated,
                    "record_json": dict(record_json),
                    "capture_sha256": capture_sha256,
                    **calibration_columns(record_json),
                    **self._provenance(),
                },
            )

    def add_tuning(
        self,
        uid: str,
        *,
        winner_label: str | None,
        cf_b: float | None,
        windows: Mapping[str, int] | None,
        objective: float | None,
        tuning_json: Mapping[str, Any] | None = None,
    ) -> None:
        """A tuning's winner: its label, complementary filter b, pre-filter windows (samples), objective."""
        with self.transaction() as conn:
            self._touch_board(conn, uid, now_utc())
            conn.execute(
                sa.insert(schema.tunings).values(
                    uid=uid,
                    winner_label=winner_label,
                    cf_b=cf_b,
                    windows_json=dict(windows) if windows is not None else None,
                    objective=objective,
                    tuning_json=dict(tuning_json) if tuning_json is not None else None,
                    **self._provenance(),
                )
            )

    def add_push(
        self, uid: str, *, what: Mapping[str, Any] | None, outcome: str, saved: bool, pushed_utc: str | None = None
    ) -> bool:
        """A push (what: its parameters and details, as the push log holds them; outcome; saved to flash). One row
        per board, time and outcome (a push log line read again adds none): True if new."""
        when = pushed_utc or now_utc()
        with self.transaction() as conn:
            self._touch_board(conn, uid, when)
            return self._insert_new(
                conn,
                schema.pushes,
                {
                    "uid": uid,
                    "what_json": dict(what) if what is not None else None,
                    "outcome": outcome,
                    "saved": bool(saved),
                    "pushed_utc": when,
                    **self._provenance(),
                },
            )

    def add_verification(self, uid: str, *, max_error_deg: float | None, passed: bool) -> None:
        """A verification: the largest pitch/roll difference between board and host chain (deg), passed or not."""
        with self.transaction() as conn:
            self._touch_board(conn, uid, now_utc())
            conn.execute(
                sa.insert(schema.verifications).values(
                    uid=uid, max_error_deg=max_error_deg, passed=bool(passed), **self._provenance()
                )
            )

    def rebuild(self, folder: Path) -> RebuildCounts:
        """Scan folder (recursively) for captures (*.mcap), calibration records (*.json whose format is
        hilstation.calibration) and push logs (snapshots/<uid>/push-log.jsonl) and write their rows; a file already
        in the database adds none, so the database deleted and rebuilt from the same files has the same rows."""
        from hilstation.log.summary import capture_info  # noqa: PLC0415 (the capture reader: only for a rebuild)

        if not folder.is_dir():
            raise UsageError(f"no folder {folder}")
        skipped: list[str] = []
        n_captures = n_calibrations = n_pushes = 0
        by_name: dict[str, str] = {}  # a capture's file name -> its sha256, for the records that name it
        for path in sorted(folder.rglob("*.mcap")):
            try:
                info = capture_info(path)
                digest = file_sha256(path)
                n_captures += self.add_capture(path, info, sha256=digest)
                by_name[path.name] = digest
            except (UsageError, OSError, ValueError) as exc:
                skipped.append(f"{path}: {exc}")
            except Exception as exc:
                skipped.append(f"{path}: {exc}")
        for path in sorted(folder.rglob("*.json")):
            try:
                doc = json.loads(path.read_bytes())
            except (OSError, ValueError):
                skipped.append(f"{path}: not JSON")
                continue
            if not isinstance(doc, dict) or doc.get("format") != "hilstation.calibration":
                continue  # a snapshot, a tuning report, another tool's file: not a record
            source = _get(doc, "stationary", "source", "capture")
            sha = by_name.get(Path(str(source)).name) if source else None
            n_calibrations += self.add_calibration(path, doc, capture_sha256=sha)
        for path in sorted(folder.rglob("push-log.jsonl")):
            n_pushes += self._rebuild_push_log(path, skipped)
        return RebuildCounts(n_captures, n_calibrations, n_pushes, tuple(skipped))

    def _rebuild_push_log(self, path: Path, skipped: list[str]) -> int:
        uid = path.parent.name  # calibration/snapshots/<uid>/push-log.jsonl (records.snapshots.append_log)
        added = 0
        for n, line in enumerate(path.read_text().splitlines(), 1):
            try:
                entry = json.loads(line)
            except ValueError:
                skipped.append(f"{path}:{n}: not JSON")
                continue
            if not isinstance(entry, dict) or "utc" not in entry or "outcome" not in entry:
                skipped.append(f"{path}:{n}: not a push log line")
                continue
            what = {k: v for k, v in entry.items() if k not in ("utc", "outcome", "saved")}
            added += self.add_push(
                uid,
                what=what,
                outcome=str(entry["outcome"]),
                saved=bool(entry.get("saved")),
                pushed_utc=str(entry["utc"]),
            )
        return added

    def boards(self, *, stale_days: float = DEFAULT_STALE_DAYS) -> list[BoardSummary]:
        """Every board, by uid: last calibrated, last pushed, calibration count, flags (hilstation.history.queries);
        stale_days: the age (days) beyond which a last calibration is flagged stale."""
        with self.transaction() as conn:
            return board_summaries(conn, stale_days=stale_days)

    def timeline(self, uid: str, *, stale_days: float = DEFAULT_STALE_DAYS) -> Timeline:
        """The board's calibrations (bias with intervals, noise, offsets), pushes and captures, in time order."""
        with self.transaction() as conn:
            return board_timeline(conn, uid, stale_days=stale_days)
