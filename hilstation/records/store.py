"""Reading and atomically writing calibration records (`calibration/<device uid>.json`).

A record is written to a temporary file beside it and renamed over the old one, so a crash, a full disk
or a bad value half-way never leaves a truncated record: the previous one stays whole.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from hilstation.calib.record_model import CalibrationRecord
from hilstation.errors import UsageError
from hilstation.user_files import parse_json


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def default_record_path(device_uid: str) -> Path:
    return Path("calibration") / f"{device_uid}.json"


def read_record(path: Path, *, missing_ok: bool = False) -> CalibrationRecord:
    """The record at path; a new, empty one if it does not exist and missing_ok. A file that is not a record
    is refused (CalibrationRecord.from_json: one UsageError line naming the file and the key)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        if missing_ok:
            return CalibrationRecord()
        raise UsageError(f"no calibration record at {path}") from None
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror or exc}") from None
    record = parse_json(data, source=str(path), what="a calibration record")
    return CalibrationRecord.from_json(record, source=str(path))


def write_record(path: Path, record: CalibrationRecord) -> None:
    """Replace path with record, atomically (the old file stays whole if anything fails)."""
    write_json_atomic(path, record.to_json())


def write_json_atomic(path: Path, doc: dict[str, Any]) -> None:
    """Replace path with doc as indented JSON, atomically (a snapshot; a record through write_record)."""
    write_text_atomic(path, json.dumps(doc, indent=1) + "\n")


def write_text_atomic(path: Path, text: str) -> None:
    """Replace path with text: written beside it, fsynced, renamed over it."""
    write_bytes_atomic(path, text.encode())


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Replace path with data: written beside it, fsynced, renamed over it."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise UsageError(f"cannot write {path}: {exc.strerror or exc}") from None
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; a record is an ordinary file
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise UsageError(f"cannot write {path}: {exc.strerror or exc}; the previous file is unchanged") from None
