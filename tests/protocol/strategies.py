"""Hypothesis strategies for every message class, built from its FIELDS layout."""

from __future__ import annotations

from typing import Any

from hypothesis import strategies as st

from hilstation.protocol import MESSAGE_CLASSES, Message
from hilstation.protocol.frame import Header
from hilstation.protocol.layout import INT_RANGES, FieldSpec
from hilstation.protocol.messages import FrameFlag


def _text(max_bytes: int) -> st.SearchStrategy[str]:
    # NUL ends a fixed-size string on the wire, so it cannot round-trip inside one
    chars = st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",))
    return st.text(chars, max_size=max_bytes).filter(lambda s: len(s.encode("utf-8")) <= max_bytes)


def _scalar(kind: str) -> st.SearchStrategy[Any]:
    if kind == "f32":
        return st.floats(width=32, allow_nan=False)
    lo, hi = INT_RANGES[kind]
    return st.integers(lo, hi)


def field_strategy(spec: FieldSpec) -> st.SearchStrategy[Any]:
    if spec.kind == "bytes":
        return st.binary(min_size=spec.size, max_size=spec.size)
    if spec.kind in ("str", "vstr"):
        return _text(spec.size)
    if spec.count > 1:
        return st.tuples(*[_scalar(spec.kind)] * spec.count)
    return _scalar(spec.kind)


def message_strategy(cls: type[Message]) -> st.SearchStrategy[Message]:
    return st.builds(cls, **{f.name: field_strategy(f) for f in cls.FIELDS})


any_message: st.SearchStrategy[Message] = st.one_of(*[message_strategy(c) for c in MESSAGE_CLASSES.values()])


@st.composite
def headers_for(draw: st.DrawFn, msg: Message) -> Header:
    return Header(
        msg_type=msg.TYPE,
        seq=draw(st.integers(0, 65535)),
        ack_seq=draw(st.integers(0, 65535)),
        flags=FrameFlag(draw(st.integers(0, 3))),
    )
