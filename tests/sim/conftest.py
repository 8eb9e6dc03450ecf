"""Fixtures for the simulated board: unique board names, flash files in tmp, a connected client."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from pathlib import Path

import pytest

from hilstation.protocol.messages import Hello, StreamStart
from tests.helpers import unplug_all
from tests.sim.client import Client

_names = itertools.count()


def sim_url(tmp_path: Path, **opts: object) -> str:
    """A sim:// URL for a fresh board whose flash lives in tmp_path."""
    opts.setdefault("speed", "max")
    opts.setdefault("flash", str(tmp_path / "flash.bin"))
    opts.setdefault("name", f"test{next(_names)}")
    query = "&".join(f"{k}={v}" for k, v in opts.items())
    return f"sim://?{query}"


@pytest.fixture
def url(tmp_path: Path) -> str:
    return sim_url(tmp_path)


@pytest.fixture
def client(url: str) -> Iterator[Client]:
    c = Client(url)
    c.request(Hello(proto_major=1))
    yield c
    c.close()


@pytest.fixture
def streaming(client: Client) -> Client:
    client.request(StreamStart(streams=3))
    return client


@pytest.fixture(autouse=True)
def _fresh_bench() -> Iterator[None]:
    yield
    unplug_all()
