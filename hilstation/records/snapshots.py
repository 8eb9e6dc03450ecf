"""Rollback points: the parameters a board ran before a push, and the log of pushes.

calibration/snapshots/<device uid>/<UTC time, ns>-<kind>.json   one per push (kind: before-push, before-rollback)
calibration/snapshots/<device uid>/push-log.jsonl           one line per push attempt and its outcome
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hilstation.errors import UsageError
from hilstation.protocol import PARAMS_BY_ID, PARAMS_BY_NAME, SCHEMA_HASH, from_bits
from hilstation.records.store import write_json_atomic
from hilstation.user_files import parse_json

SNAPSHOT_FORMAT = "hilstation.snapshot"


def snapshot_dir(root: Path, device_uid: str) -> Path:
    return root / "snapshots" / device_uid


def _stamp(ns: int) -> str:
    """UTC time with nanoseconds, fixed width: file names sort in time order (two pushes in one second too)."""
    return time.strftime("%Y%m%dT%H%M%S", time.gmtime(ns // 10**9)) + f".{ns % 10**9:09d}Z"


def write_snapshot(
    root: Path, device_uid: str, bits: Mapping[int, int], *, generation: int, port: str, kind: str
) -> Path:
    """Write the board's values as a rollback point; returns its path."""
    folder = snapshot_dir(root, device_uid)
    now_ns = time.time_ns()
    path = folder / f"{_stamp(now_ns)}-{kind}.json"
    while path.exists():  # the same nanosecond: take the next one, so names still sort in the order taken
        now_ns += 1
        path = folder / f"{_stamp(now_ns)}-{kind}.json"
    doc: dict[str, Any] = {
        "format": SNAPSHOT_FORMAT,
        "kind": kind,
        "device_uid": device_uid,
        "taken_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "port": port,
        "parameter_schema_hash": f"0x{SCHEMA_HASH:08X}",
        "generation": generation,
        "parameters": {PARAMS_BY_ID[pid].name: from_bits(PARAMS_BY_ID[pid].type, b) for pid, b in sorted(bits.items())},
        "bits": {PARAMS_BY_ID[pid].name: f"0x{b:08X}" for pid, b in sorted(bits.items())},
    }
    write_json_atomic(path, doc)
    return path


def latest_snapshot(root: Path, device_uid: str, *, kind: str = "before-push") -> Path:
    folder = snapshot_dir(root, device_uid)
    found = sorted(folder.glob(f"*-{kind}.json")) if folder.is_dir() else []
    if not found:
        raise UsageError(f"no {kind} snapshot of board {device_uid} in {folder}: nothing to roll back to")
    return found[-1]


def read_snapshot(path: Path) -> tuple[str, dict[str, int], int | None]:
    """(device uid, parameter name -> value bits, schema hash) of a snapshot file."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise UsageError(f"cannot read the snapshot {path}: {exc.strerror or exc}") from None
    doc = parse_json(data, source=str(path), what="a hilstation snapshot")
    if not isinstance(doc, dict) or doc.get("format") != SNAPSHOT_FORMAT:
        raise UsageError(f"{path} is not a hilstation snapshot")
    try:
        bits = {name: int(text, 16) for name, text in doc["bits"].items()}
        schema = int(doc["parameter_schema_hash"], 16)
    except (KeyError, TypeError, ValueError) as exc:
        raise UsageError(f"{path}: damaged snapshot ({exc})") from None
    unknown = sorted(set(bits) - set(PARAMS_BY_NAME))
    if unknown:
        raise UsageError(f"{path}: unknown parameters {', '.join(unknown)}")
    return str(doc.get("device_uid", "")), bits, schema


def append_log(root: Path, device_uid: str, entry: Mapping[str, Any]) -> Path:
    """Append one JSON line to the board's push log (never rewrites earlier lines)."""
    path = snapshot_dir(root, device_uid) / "push-log.jsonl"
    line = json.dumps({"utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), **entry}, sort_keys=True)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("a") as f:
            f.write(line + "\n")
    except OSError as exc:
        raise UsageError(f"cannot append to {path}: {exc.strerror or exc}") from None
    return path
