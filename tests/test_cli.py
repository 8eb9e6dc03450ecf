"""The real `hilstation` entry point, run as a user runs it."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import load_vectors


def run(*args: str, stdin: bytes | None = None) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run(
        [sys.executable, "-m", "hilstation", *args], input=stdin, capture_output=True, timeout=60, check=False
    )


def test_protocol_show_lists_every_type() -> None:
    proc = run("protocol", "show")
    assert proc.returncode == 0
    out = proc.stdout.decode()
    assert "hilstation protocol 1.2" in out
    assert "0x18  SAMPLE" in out and "38" in out


def test_decode_vectors_from_stdin() -> None:
    vectors = [v for v in load_vectors("messages.json") if v["direction"] == "both"]
    wire = b"".join(bytes.fromhex(v["wire"]) for v in vectors)
    proc = run("protocol", "decode", "-", stdin=wire)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.decode().splitlines()
    assert len(lines) == len(vectors)
    assert lines[0].startswith("HELLO seq=1")
    assert f"{len(vectors)} frames, 0 rejected" in proc.stderr.decode()


def test_decode_reports_rejected_frames_with_exit_1() -> None:
    proc = run("protocol", "decode", "03 01 01 02 01 01 01 02 01 01 01 05 e9 62 dd 32 00")  # CRC byte changed
    assert proc.returncode == 1
    assert "rejected (crc)" in proc.stdout.decode()


def test_user_error_is_one_line_without_traceback() -> None:
    proc = run("protocol", "decode", "zz")
    assert proc.returncode == 2
    err = proc.stderr.decode()
    assert err.startswith("hilstation: error: not hex bytes")
    assert err.count("\n") == 1 and "Traceback" not in err


def test_debug_shows_the_traceback() -> None:
    proc = run("--debug", "protocol", "decode", "zz")
    assert proc.returncode != 0
    assert "Traceback" in proc.stderr.decode()
