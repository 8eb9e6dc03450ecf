"""The one exception hierarchy of hilstation.

Every error a user can cause or meet derives from HilstationError; the CLI prints its message on one
line and exits non-zero (tracebacks only with --debug). Messages are built from the values that were
wrong, so the line alone says what to fix.
"""

from __future__ import annotations


class HilstationError(Exception):
    """Base of every hilstation error."""

    exit_code = 1


class UsageError(HilstationError):
    """The command line or an input file asks for something impossible.

    Example: a duration of "ten minutes", a grid file with b = 1.5.
    """

    exit_code = 2


class InternalError(HilstationError):
    """A state the code rules out was reached: a bug in hilstation, not in what it was given.

    Raised where an `assert` would guard library state (asserts vanish under `python -O`); the message names
    the state, for the report.
    """


class ProtocolError(HilstationError):
    """Something on the wire or in a message cannot be encoded or decoded."""


class EncodeError(ProtocolError):
    """A message cannot be encoded: a field out of its type's range, a string too long.

    Example: a SAMPLE with gyro_raw_lsb = (40000, 0, 0) (does not fit an i16).
    """


class MalformedPayloadError(ProtocolError):
    """A payload that passed the CRC cannot be decoded (a string length past the end)."""


class SchemaError(ProtocolError):
    """A parameter value does not fit the schema (unknown name, wrong type, out of range)."""
