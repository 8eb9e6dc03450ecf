"""Reading one JSON object of a user's file once, typed, and writing it back as it was (pure: no I/O).

`Fields` wraps an object of a parsed file: each getter returns its value typed, None where the key is absent
or null, and raises UsageError on a value of the wrong type with one line naming the file and the key's
path ("r.json: stationary.gyro.x.bias_dps 'high' is not a number"). What the getters leave is kept
(`Fields.kept`): the keys no field holds (a newer writer's, a user's own), the keys that were absent and the
order they came in. `emit` writes an object back with them, so a record read and written again keeps every
key, gains no null for what an older hilstation did not write, and keeps its order.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from hilstation.errors import UsageError

JsonValue = Any  # what json.loads gives: None, bool, int, float, str, list or dict of these
Span = tuple[int, int]  # [start, stop) sample indices


@dataclass(frozen=True)
class Kept:
    """What a read keeps for the write: keys no field holds, keys that were absent, the keys' order."""

    extra: Mapping[str, JsonValue] = field(default_factory=dict)
    absent: frozenset[str] = frozenset()
    order: tuple[str, ...] = ()


def _shown(value: object) -> str:
    """A value as an error line quotes it: its repr when short, else its type."""
    text = repr(value)
    return text if len(text) <= 40 else f"a {type(value).__name__}"


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_index(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


class Fields:
    """One JSON object, read a key at a time. source: the file (for messages); where: the object's key path
    in it ("" for the top level)."""

    def __init__(self, obj: object, *, source: str, where: str) -> None:
        if not isinstance(obj, dict):
            raise UsageError(f"{source}: {where} is {type(obj).__name__}, not an object of name: value")
        self._obj: dict[str, JsonValue] = obj
        self.source = source
        self.where = where
        self._asked: set[str] = set()
        self._absent: set[str] = set()

    def path(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def wrong(self, key: str, value: object, what: str) -> UsageError:
        return UsageError(f"{self.source}: {self.path(key)} {_shown(value)} is not {what}")

    def get(self, key: str) -> JsonValue:
        """The value as parsed (a passive payload), None if absent."""
        self._asked.add(key)
        if key not in self._obj:
            self._absent.add(key)
            return None
        return self._obj[key]

    def number(self, key: str) -> float | None:
        """A JSON number (an integer stays one, so that it is written back as it was)."""
        value = self.get(key)
        if value is not None and not _is_number(value):
            raise self.wrong(key, value, "a number")
        return value  # type: ignore[no-any-return]

    def integer(self, key: str) -> int | None:
        value = self.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            raise self.wrong(key, value, "a whole number")
        return value

    def text(self, key: str) -> str | None:
        value = self.get(key)
        if value is not None and not isinstance(value, str):
            raise self.wrong(key, value, "a string")
        return value

    def flag(self, key: str) -> bool | None:
        value = self.get(key)
        if value is not None and not isinstance(value, bool):
            raise self.wrong(key, value, "true or false")
        return value

    def numbers(self, key: str, count: int | None = None) -> tuple[float, ...] | None:
        """A list of numbers (of count of them, when given)."""
        value = self.get(key)
        if value is None:
            return None
        if not isinstance(value, list) or not all(_is_number(v) for v in value) or len(value) != (count or len(value)):
            raise self.wrong(key, value, f"a list of {count or 'any'} numbers")
        return tuple(value)

    def maybe_numbers(self, key: str) -> tuple[float | None, ...] | None:
        """A list of numbers and nulls (a per-axis figure that one axis may lack)."""
        value = self.get(key)
        if value is None:
            return None
        if not isinstance(value, list) or not all(v is None or _is_number(v) for v in value):
            raise self.wrong(key, value, "a list of numbers")
        return tuple(value)

    def pair(self, key: str) -> tuple[float, float] | None:
        got = self.numbers(key, 2)
        return None if got is None else (got[0], got[1])

    def texts(self, key: str) -> tuple[str, ...] | None:
        value = self.get(key)
        if value is None:
            return None
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.wrong(key, value, "a list of strings")
        return tuple(value)

    def spans(self, key: str) -> tuple[Span, ...] | None:
        """A list of [start, stop] sample indices."""
        value = self.get(key)
        if value is None:
            return None
        ok = isinstance(value, list) and all(
            isinstance(s, list) and len(s) == 2 and all(_is_index(i) for i in s) for s in value
        )
        if not ok:
            raise self.wrong(key, value, "a list of [start, stop] sample indices")
        return tuple((s[0], s[1]) for s in value)

    def span(self, key: str) -> Span | None:
        """One [start, stop] of sample indices."""
        value = self.get(key)
        if value is None:
            return None
        if not (isinstance(value, list) and len(value) == 2 and all(_is_index(i) for i in value)):
            raise self.wrong(key, value, "[start, stop] sample indices")
        return (value[0], value[1])

    def object(self, key: str) -> Fields | None:
        value = self.get(key)
        return None if value is None else Fields(value, source=self.source, where=self.path(key))

    def objects(self, key: str) -> dict[str, Fields]:
        """An object whose every value is an object (per axis, per term); {} if absent."""
        inner = self.object(key)
        if inner is None:
            return {}
        return {name: Fields(v, source=self.source, where=inner.path(name)) for name, v in inner._obj.items()}

    def names(self) -> tuple[str, ...]:
        """The object's keys, in the file's order."""
        return tuple(self._obj)

    def kept(self) -> Kept:
        """What the write needs of the read: call after every getter."""
        extra = {k: v for k, v in self._obj.items() if k not in self._asked}
        return Kept(extra, frozenset(self._absent), tuple(self._obj))


def _empty(value: object) -> bool:
    return value is None or (isinstance(value, Mapping | tuple) and not value)


def emit(values: Mapping[str, JsonValue], kept: Kept) -> dict[str, JsonValue]:
    """The JSON object of values (field name -> JSON value) with what the read kept: a key that was absent
    and is still empty stays absent, the extra keys are added, and the keys come in the order read (new
    ones after, in values' order)."""
    out = {k: v for k, v in values.items() if not (k in kept.absent and _empty(v))}
    out.update({k: v for k, v in kept.extra.items() if k not in out})
    if kept.order:
        rank = {k: i for i, k in enumerate(kept.order)}
        out = dict(sorted(out.items(), key=lambda kv: rank.get(kv[0], len(rank))))
    return out
