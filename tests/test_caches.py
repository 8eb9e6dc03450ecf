"""Running the tool writes no cache into the source tree: numba's kernels are cached in the user's cache
directory (hilstation/jit.py), not beside their sources in hilstation/*/__pycache__."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# every cache=True kernel compiled (a fresh cache directory: compiled and written, not loaded)
KERNELS = """
import numpy as np
from hilstation.calib import allan_sums
from hilstation.filters import iir, recursive, window_sums
iir.compile_kernel()
recursive.compile_kernels()
window_sums.compile_kernel()
theta = np.cumsum(np.random.default_rng(1).normal(size=4096))
allan_sums.second_difference_sums(theta, np.array([1, 2, 4]))
allan_sums.second_difference_sums_rows(theta[None, :], np.array([1, 2]))
allan_sums.every_second_difference_sum(theta, 1000)
"""


def _tree() -> set[Path]:
    """The files under hilstation/ but Python's own bytecode (the interpreter's, and any other test's import
    may add some meanwhile); numba's caches are .nbi and .nbc files."""
    return {p.relative_to(ROOT) for p in (ROOT / "hilstation").rglob("*") if p.is_file() and p.suffix != ".pyc"}


def test_the_compiled_kernels_are_cached_in_the_users_cache_directory(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    before = _tree()
    subprocess.run([sys.executable, "-c", KERNELS], cwd=ROOT, env=env, check=True, timeout=600)
    assert _tree() == before
    cached = {p.name.split(".")[0] for p in (tmp_path / "hilstation" / "numba").rglob("*.nbi")}
    assert {"iir", "recursive", "window_sums", "allan_sums"} <= cached, cached
