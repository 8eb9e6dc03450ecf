"""Our MCAP constants (log/mcap_format.py, shared by the writer and the reader) are the specification's, as the
mcap library has them."""

from __future__ import annotations

from mcap.opcode import Opcode
from mcap.stream_reader import MAGIC_SIZE
from mcap.writer import MCAP0_MAGIC

from hilstation.log.mcap_format import MAGIC, Op


def test_the_opcodes_are_the_libraries() -> None:
    ours = {name: value for name, value in vars(Op).items() if name.isupper()}
    assert ours == {op.name: op.value for op in Opcode}


def test_the_magic_is_the_libraries() -> None:
    assert MAGIC == MCAP0_MAGIC and len(MAGIC) == MAGIC_SIZE
