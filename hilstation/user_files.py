"""Parsing the JSON and TOML files a user hands hilstation (records, snapshots, grids, profiles, logs).

Python's parsers recurse once a nesting level: a file nested a thousand deep raises RecursionError, which no
`except ValueError` catches and which came out as a traceback (issue 31). Every reader of a user's JSON or
TOML goes through here and gets one UsageError naming the file and what is wrong with it. NaN and Infinity
literals and huge numbers parse as Python's json does (the checks of each file's content judge their values).

A value that parses is also held to MAX_DEPTH levels of nesting: what reads it next (a record's checks, the
report's text) recurses too, and a file nested 900 deep that the parser took still overflowed the stack there.
No file hilstation writes comes near (a record is six levels deep).
"""

from __future__ import annotations

import json
import tomllib
from typing import Any

from hilstation.errors import UsageError

MAX_DEPTH = 64  # levels of nesting (arrays and objects) a user's file may have
_TOO_DEEP = f"nested more than {MAX_DEPTH} levels deep"


def nesting_depth(value: Any, limit: int = MAX_DEPTH) -> int:
    """Levels of lists and dicts in value (a scalar: 0), counted without recursion; the count stops at
    limit + 1 (all a caller refusing past limit needs)."""
    depth = 0
    level: list[Any] = [value]
    while level and depth <= limit:
        children: list[Any] = []
        for item in level:
            if isinstance(item, dict):
                children.extend(item.values())
            elif isinstance(item, list):
                children.extend(item)
        if not children and not any(isinstance(item, dict | list) for item in level):
            break
        depth += 1
        level = children
    return depth


def _shallow(value: Any) -> Any:
    """value, or RecursionError when it is nested past MAX_DEPTH (handled as the parser's own)."""
    if nesting_depth(value) > MAX_DEPTH:
        raise RecursionError
    return value


def parse_json(data: bytes | str, *, source: str, what: str) -> Any:
    """The JSON value of data, or UsageError: "<source> is not <what> (...)"."""
    try:
        text = data.decode("utf-8") if isinstance(data, bytes) else data
        return _shallow(json.loads(text))
    except UnicodeDecodeError as exc:
        raise UsageError(f"{source} is not {what} (not UTF-8 text: byte {exc.start})") from None
    except RecursionError:
        raise UsageError(f"{source} is not {what} (JSON {_TOO_DEEP})") from None
    except ValueError as exc:  # JSONDecodeError, and an integer of more than 4,300 digits
        raise UsageError(f"{source} is not {what} (not JSON: {exc})") from None


def try_json(data: bytes | str) -> Any:
    """The JSON value of data, or None for anything that is not (a log line, a damaged record: left out or
    shown as text by the caller)."""
    try:
        return _shallow(json.loads(data))
    except (ValueError, RecursionError):
        return None


def parse_toml(text: str, *, source: str, what: str) -> dict[str, Any]:
    """The TOML document text, or UsageError: "<source> is not <what> (...)"."""
    try:
        return dict(_shallow(tomllib.loads(text)))
    except RecursionError:
        raise UsageError(f"{source} is not {what} (TOML {_TOO_DEEP})") from None
    except (tomllib.TOMLDecodeError, ValueError) as exc:
        raise UsageError(f"{source} is not {what} (not TOML: {exc})") from None
