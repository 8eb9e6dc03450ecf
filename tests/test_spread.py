"""tests/conftest.py's spread_waiting: the tests that mostly wait on a clock are placed evenly among the others,
each group in its own order, none lost or repeated."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import pytest

from tests.conftest import spread_waiting


@dataclass(frozen=True)
class _Item:
    name: str
    waits: bool
    module: str = "tests/test_a.py"

    @property
    def nodeid(self) -> str:
        return f"{self.module}::{self.name}"

    def get_closest_marker(self, name: str) -> object | None:
        return True if name == "waits" and self.waits else None


@pytest.mark.parametrize(("others", "waiting"), [(10, 3), (100, 7), (7, 7), (2, 5), (5, 0), (0, 4), (1, 1)])
def test_waiting_tests_are_spread_evenly_and_kept_in_order(others: int, waiting: int) -> None:
    items = [_Item(f"o{i}", False) for i in range(others)] + [_Item(f"w{i}", True) for i in range(waiting)]
    out = spread_waiting(items)  # type: ignore[arg-type]
    assert sorted(out, key=lambda i: i.name) == sorted(items, key=lambda i: i.name)  # the same items, once each
    # one module: each kept in its order
    assert [i for i in out if i.waits] == items[others:] and [i for i in out if not i.waits] == items[:others]
    if waiting <= others and waiting:
        at = [k for k, i in enumerate(out) if i.waits]
        assert all(b - a >= others // waiting for a, b in itertools.pairwise(at)), at  # never bunched
        assert at[0] <= others // waiting + 1 and len(out) - 1 - at[-1] <= others // waiting + 1, at  # end to end


def test_the_waiting_tests_of_several_modules_take_turns() -> None:
    others = [_Item(f"o{i}", False) for i in range(30)]
    a = [_Item(f"a{i}", True, "tests/test_a.py") for i in range(4)]
    b = [_Item(f"b{i}", True, "tests/test_b.py") for i in range(2)]
    out = spread_waiting([*others, *a, *b])  # type: ignore[list-item]
    assert [i.name for i in out if i.waits] == ["a0", "b0", "a1", "b1", "a2", "a3"]
