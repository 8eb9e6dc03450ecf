"""The board history's fixtures: a SQLite file in a temporary folder (HILSTATION_DB points there, never the user's
data folder) and a real PostgreSQL server, started once per worker from Debian's `postgresql` package (initdb and
pg_ctl in a temporary folder, a unix socket, no network) and stopped at the end."""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import subprocess
import tempfile
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
import sqlalchemy as sa


def _missing(why: str) -> None:
    """No PostgreSQL to test against: a failure in CI (tools/test.sh installs it, so its absence is a broken
    machine, not a choice), a skip that says why on a developer's machine without Debian's postgresql."""
    if os.environ.get("CI"):
        pytest.fail(f"{why}: CI must run the PostgreSQL tests")
    pytest.skip(f"{why}; CI runs these tests")


@pytest.fixture(autouse=True)
def _history_in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Every test's default history is a file in its own folder: the user's real data folder is never touched."""
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    db = tmp_path / "history.db"
    monkeypatch.setenv("HILSTATION_DB", f"sqlite:///{db}")
    return db


def _pg_bin(name: str) -> str | None:
    found = shutil.which(name)
    if found:
        return found
    candidates = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    return candidates[-1] if candidates else None


@pytest.fixture(scope="session")
def postgres_server() -> Iterator[str]:
    """A PostgreSQL server on a unix socket in a temporary folder; yields its socket folder. initdb refuses to run
    as root: as root, the server runs as the `postgres` user (Debian's package makes it) or `nobody`."""
    initdb, pg_ctl = _pg_bin("initdb"), _pg_bin("pg_ctl")
    if initdb is None or pg_ctl is None:
        _missing("PostgreSQL's initdb/pg_ctl are not installed (tools/test.sh installs Debian's postgresql)")
    root = Path(tempfile.mkdtemp(prefix="hilstation-pg-"))
    data, sock = root / "data", root / "sock"
    sock.mkdir()
    prefix: list[str] = []
    if os.geteuid() == 0:
        user = next((u for u in ("postgres", "nobody") if _has_user(u)), None)
        if user is None or shutil.which("runuser") is None:
            _missing("running as root with no postgres/nobody user (or runuser) to run PostgreSQL as")
        os.chmod(root, 0o755)  # the server's user reaches its folders; root reaches the socket anyway
        entry = pwd.getpwnam(user)
        os.chown(sock, entry.pw_uid, entry.pw_gid)
        data.mkdir(mode=0o700)
        os.chown(data, entry.pw_uid, entry.pw_gid)
        prefix = ["runuser", "-u", user, "--"]
    try:  # a server that failed to start is stopped (if it half-started) and its folder removed too
        subprocess.run(
            [*prefix, initdb, "-D", str(data), "-A", "trust", "-U", "postgres"], check=True, capture_output=True
        )
        subprocess.run(
            [
                *prefix,
                pg_ctl,
                "-D",
                str(data),
                "-o",
                f"-k {sock} -c listen_addresses=''",
                "-l",
                str(data / "server.log"),
                "-w",
                "start",
            ],
            check=True,
            capture_output=True,
        )
        yield str(sock)
    finally:
        subprocess.run([*prefix, pg_ctl, "-D", str(data), "-w", "-m", "fast", "stop"], check=False, capture_output=True)
        shutil.rmtree(root, ignore_errors=True)


def _has_user(name: str) -> bool:
    try:
        pwd.getpwnam(name)
    except KeyError:
        return False
    return True


@pytest.fixture
def postgres_url(postgres_server: str) -> str:
    """A new, empty database on the test server (one per test); its URL."""
    name = f"hilstation_{uuid.uuid4().hex[:12]}"
    admin = sa.create_engine(
        f"postgresql+psycopg://postgres@/postgres?host={postgres_server}", isolation_level="AUTOCOMMIT"
    )
    with admin.connect() as conn:
        conn.exec_driver_sql(f'CREATE DATABASE "{name}"')
    admin.dispose()
    return f"postgresql://postgres@/{name}?host={postgres_server}"


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=pytest.mark.xdist_group("postgres"))])
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """The history's URL on each backend: a SQLite file in the test's folder, a new PostgreSQL database."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'param.db'}"
    url: str = request.getfixturevalue("postgres_url")
    return url
