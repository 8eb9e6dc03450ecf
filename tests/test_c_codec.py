"""Builds and runs the C side: shared vectors and random streams under ASan/UBSan, and the Cortex-M3 build.

The libFuzzer targets are tests/test_fuzz.py's.

The closing summary of the pytest run prints the Cortex-M3 code size (see conftest.py).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import PROTO, SUMMARY

FUZZ_BYTES = 1_000_000


def make(build: Path, *targets: str, **env: str) -> str:
    args = ["make", "-s", "-C", str(PROTO), f"BUILD={build}", f"PYTHON={sys.executable}", *targets]
    args += [f"{k}={v}" for k, v in env.items()]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, f"make {' '.join(targets)} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.fixture(scope="module")
def build(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("c-build")


def test_c_vectors_pass(build: Path) -> None:
    out = make(build, "vectors")
    counts = re.search(r"c vectors: (\d+) passed, (\d+) failed", out)
    assert counts, out
    assert int(counts.group(2)) == 0, out
    assert int(counts.group(1)) > 250  # every vector, several checks each
    SUMMARY.append(out.strip().splitlines()[0])


def test_c_fuzz_pass(build: Path) -> None:
    out = make(build, "random-stream", FUZZ_SEED="20261212", FUZZ_BYTES=str(FUZZ_BYTES))
    garbage = re.search(r"pass 1: (\d+) random bytes, (\d+) frames accepted", out)
    corrupt = re.search(r"pass 2: (\d+) bytes, (\d+) frames sent, (\d+) accepted intact, (\d+) accepted corrupted", out)
    assert garbage and corrupt, out
    assert int(garbage.group(1)) >= FUZZ_BYTES and int(garbage.group(2)) == 0
    assert int(corrupt.group(1)) >= FUZZ_BYTES and int(corrupt.group(4)) == 0
    assert 0 < int(corrupt.group(3)) < int(corrupt.group(2))
    assert "fuzz: 3 passed, 0 failed" in out
    SUMMARY.append(
        f"C fuzz: {garbage.group(1)} random bytes, {corrupt.group(1)} corrupted-stream bytes, 0 false accepts"
    )


def test_cortex_m3_build_and_size(build: Path) -> None:
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.fail("arm-none-eabi-gcc not found: install Debian's gcc-arm-none-eabi (tools/test.sh does)")
    out = make(build, "arm-size")
    sizes = {
        m.group(4): (int(m.group(1)), int(m.group(2)), int(m.group(3)))
        for m in re.finditer(r"^\s*(\d+)\s+(\d+)\s+(\d+)\s+\d+\s+\w+\s+\S*/(\w+)\.o$", out, re.M)
    }
    assert "hs_filter" in sizes, out
    filter_text = sizes.pop("hs_filter")[0]
    text, data, bss = (sum(v[i] for v in sizes.values()) for i in range(3))
    assert text < 16 * 1024  # the codec must leave the LPC1768's 512 KiB almost untouched
    assert data == 0 and bss == 0  # no hidden state: every buffer is the caller's
    codec_objects = sorted(o for o in (build / "arm").glob("*.o") if o.name != "hs_filter.o")  # the filter computes
    nm = subprocess.run(["arm-none-eabi-nm", "-u", *codec_objects], capture_output=True, text=True, check=True).stdout
    helpers = sorted({m for m in re.findall(r"__aeabi_\w+", nm) if re.match(r"__aeabi_[fd]", m)})
    assert helpers == [], f"the codec calls floating-point helpers: {helpers}"
    assert "malloc" not in nm and "free" not in nm
    frames = {m.group(2): int(m.group(1)) for m in re.finditer(r"^stack: (\d+) bytes \S+:(\w+)$", out, re.M)}
    chain = frames.get("hs_frame_encode_msg", 0) + frames.get("hs_frame_encode", 0)
    assert 0 < chain < 1024  # fits beside an application on the LPC1768's 32 KiB of RAM
    SUMMARY.append(
        f"C codec for Cortex-M3 (-mcpu=cortex-m3 -mthumb -Os): text {text} B, data {data} B, bss {bss} B; "
        f"deepest stack chain (encode_msg -> encode) {chain} B; filter chain {filter_text} B"
    )


def test_c_filter_chain_matches_python(build: Path) -> None:
    out = make(build, "filter")
    assert re.search(r"filter: (\d+) passed, 0 failed", out), out
    worst = max(float(m) for m in re.findall(r"filtered angle ([\d.e+-]+) deg", out))
    assert worst < 1e-3
    SUMMARY.append(
        f"C filter chain (float32) vs Python on {out.count(' samples,')} vectors: "
        f"largest filtered-angle difference {worst:.2g} deg (tolerance 1e-3)"
    )


IGNORED_STATUS = """
#include "hs_cobs.h"
#include "hs_messages.h"
void f(uint8_t *buf, size_t cap, hs_msg_t *msg);
void f(uint8_t *buf, size_t cap, hs_msg_t *msg)
{
    size_t len;
    hs_cobs_encode(buf, 1u, buf, cap, &len);
    hs_msg_decode(HS_MSG_HELLO, buf, cap, msg);
}
"""


@pytest.mark.parametrize("cc", ["gcc", "clang", "arm-none-eabi-gcc"])
def test_a_status_ignored_fails_the_build(cc: str, tmp_path: Path) -> None:
    """Every function returning hs_status_t is HS_MUST_CHECK (warn_unused_result): -Werror, as every build of
    the Makefile has, refuses a call that drops the status, with each compiler the builds use."""
    if shutil.which(cc) is None:
        pytest.fail(f"{cc} not found: tools/test.sh installs it")
    source = tmp_path / "ignored.c"
    source.write_text(IGNORED_STATUS)
    # compiled, not -fsyntax-only: GCC tells an unused result after parsing
    args = [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(PROTO / "c"), "-c", str(source)]
    proc = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode != 0
    assert proc.stderr.count("unused-result") == 2 or proc.stderr.count("warn_unused_result") == 2, proc.stderr
