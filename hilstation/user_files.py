"""Parsing the JSON and TOML files a user hands hilstation (records, snapshots, grids, profiles, logs).

Python's parsers recurse once a nesting level: a file nested a thousand deep raises RecursionError, which no
`except ValueError` catches and which came out as a traceback (issue 31). Every reader of a user's JSON or
TOML goes through here and gets one UsageError naming the file and what is wrong with it. NaN and Infinity
literals and huge numbers parse as Python's json does (the checks of each file's content judge their values).
"""

from __future__ import annotations

import json
import tomllib
from typing import Any

from hilstation.errors import UsageError

_TOO_DEEP = "nested too deeply (Python's parser stops near 1,000 levels)"


def parse_json(data: bytes | str, *, source: str, what: str) -> Any:
    """The JSON value of data, or UsageError: "<source> is not <what> (...)"."""
    try:
        text = data.decode("utf-8") if isinstance(data, bytes) else data
        return json.loads(text)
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
        return json.loads(data)
    except (ValueError, RecursionError):
        return None


def parse_toml(text: str, *, source: str, what: str) -> dict[str, Any]:
    """The TOML document text, or UsageError: "<source> is not <what> (...)"."""
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise UsageError(f"{source} is not {what} (TOML {_TOO_DEEP})") from None
    except (tomllib.TOMLDecodeError, ValueError) as exc:
        raise UsageError(f"{source} is not {what} (not TOML: {exc})") from None
