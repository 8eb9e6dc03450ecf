"""What the page prints for a value: words and numbers to their precision, never a Python repr (None, True,
a 17-digit float, a list's brackets). A parameter's value is printed as the board holds it: its type in
firmware_proto/params.toml (an f32 to its shortest round-trip digits, an integer as is)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from hilstation.errors import SchemaError
from hilstation.protocol import PARAMS_BY_NAME
from hilstation.protocol.paramspec import format_bits, to_bits

MISSING = "\u2013"  # an en dash: the record or the log holds no value here


def number(value: float, spec: str = ".5g") -> str:
    """A float to spec's digits; a value that is not finite in words."""
    if math.isnan(value):
        return "not a number"
    if math.isinf(value):
        return "infinite" if value > 0 else "minus infinite"
    return format(value, spec)


def plain(value: Any, *, missing: str = MISSING, spec: str = ".5g") -> str:
    """Any value of a record or a log as words and numbers: None as missing, a bool as yes/no, a float to spec's
    digits, a list as its items separated by commas, a mapping as "key value" pairs separated by semicolons."""
    if value is None:
        return missing
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return number(value, spec)
    if isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        return "; ".join(f"{k} {plain(v, missing=missing, spec=spec)}" for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return ", ".join(plain(v, missing=missing, spec=spec) for v in value)
    return str(value)


def param_value(name: str, value: Any) -> str:
    """A parameter's value as the board holds it (its schema type: an f32 to its shortest round-trip digits);
    a name the schema does not know, or a value its type cannot hold, as plain() prints it."""
    spec = PARAMS_BY_NAME.get(name)
    if spec is None or isinstance(value, bool) or not isinstance(value, (int, float)):
        return plain(value)
    try:
        if not math.isfinite(value):  # an int past a float's range raises OverflowError here
            return plain(value)
        return format_bits(spec.type, to_bits(spec.type, value))
    except (SchemaError, OverflowError, ValueError):
        return plain(value)


def param_unit(name: str) -> str:
    """The parameter's unit in the schema ("" for a name it does not know)."""
    spec = PARAMS_BY_NAME.get(name)
    return "" if spec is None else spec.unit
