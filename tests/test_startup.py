"""Start-up: a command loads only what it needs (scipy, Qt and Textual only where they do work)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from tests.sample_logs import PAPER_10MIN

HEAVY = (
    "numpy",
    "scipy",
    "PySide6",
    "pyqtgraph",
    "textual",
    "serial",
    "mcap",
    "zstandard",
    "numba",
    "rosbags",
    "pyarrow",
)


# runs `hilstation ARGS` as its console script does, and at exit writes the names of every module loaded
_RUN = """
import atexit, json, runpy, sys
out = sys.argv.pop(1)
atexit.register(lambda: open(out, "w").write(json.dumps(sorted(sys.modules))))
sys.argv[0] = "hilstation"
runpy.run_module("hilstation", run_name="__main__")
"""


def modules(*args: str, cwd: Path | None = None) -> set[str]:
    """Every module a real `hilstation ARGS` run loaded, as sys.modules held them at its exit."""
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "modules.json"
        proc = subprocess.run(
            [sys.executable, "-c", _RUN, str(out), *args],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
            cwd=cwd,
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
        return set(json.loads(out.read_text()))


def imported(*args: str) -> set[str]:
    """Top-level packages a real `hilstation ARGS` run imported."""
    return {name.split(".")[0] for name in modules(*args)}


@pytest.mark.parametrize(
    ("args", "allowed"),
    [
        (("--version",), set()),
        (("--help",), set()),
        # info reads a finished capture's summary section with mcap's reader (about 35 ms to import), not its samples
        (("info", str(PAPER_10MIN)), {"numpy", "zstandard", "mcap"}),
        (("info", str(PAPER_10MIN), "--json"), {"numpy", "zstandard", "mcap"}),
        (("capture", "--help"), {"numpy", "serial", "mcap", "zstandard"}),
        (("push", "--help"), {"serial"}),
        (("export", "--help"), set()),
        (("protocol", "show"), set()),
        (("import", "--help"), {"numpy", "mcap", "zstandard"}),
        (("convert", "--help"), {"numpy", "zstandard"}),  # rosbags and pyarrow only for their formats
        (("tui", "--help"), set()),
    ],
)
def test_a_command_loads_only_what_it_needs(args: tuple[str, ...], allowed: set[str]) -> None:
    loaded = imported(*args) & set(HEAVY)
    assert loaded <= allowed, f"hilstation {' '.join(args)} loaded {sorted(loaded - allowed)}"


def test_calibrate_and_export_load_the_parameters_without_the_filter_chain(tmp_path: Path) -> None:
    """A calibration and an export only read and write the chain's parameters (hilstation/filters/params.py):
    neither the chain nor scipy.signal (scipy.stats with it, about a second), which a report never needs either."""
    record = tmp_path / "r.json"
    chain = {"scipy.signal", "scipy.stats", "hilstation.filters.chain"}
    calibrated = modules("calibrate", str(PAPER_10MIN), "--out", str(record), cwd=tmp_path)
    assert "hilstation.filters.params" in calibrated and not chain & calibrated, sorted(chain & calibrated)
    # nor scipy.optimize (a third of a second): the Allan fit's NNLS is calib/nnls_rows.py's, and only a tumble's
    # pose fit takes scipy's least_squares
    assert "hilstation.calib.allan" in calibrated and "scipy.optimize" not in calibrated
    exported = modules("export", str(record), "--format", "c-header", "-o", "p.h", cwd=tmp_path)
    assert (tmp_path / "p.h").stat().st_size > 0 and not chain & exported, sorted(chain & exported)
    # a page imports the chain (its angle figure runs it on a capture) but neither of those
    reported = modules("report", str(record), "-o", "r.html", cwd=tmp_path)
    scipy_s = {"scipy.signal", "scipy.stats"}
    assert (tmp_path / "r.html").stat().st_size > 0 and not scipy_s & reported, sorted(scipy_s & reported)


def test_the_simulated_board_and_the_filter_chain_run_without_scipy_signal(tmp_path: Path) -> None:
    """The board's sensors (their DLPF, their noise processes) and its firmware's chain filter through
    filters/iir.py, scipy's lfilter bit for bit without scipy.signal's import (about a second a process): a
    probe of the simulated board streams, and verifies what the chain makes, without it."""
    loaded = modules("probe", "--port", "sim://?speed=max&flash=none", cwd=tmp_path)
    assert "hilstation.sim.sensors" in loaded and "hilstation.filters.complementary" in loaded
    assert not {m for m in loaded if m.startswith(("scipy.signal", "scipy.stats"))}


def test_a_tuned_configurations_response_is_drawn_without_the_filtering() -> None:
    """The report draws the tuned paths' frequency responses from their coefficients (tune/response.py): the
    filtering of the paths, and scipy.signal with it, is loaded only where a signal is filtered."""
    script = (
        "import sys, json, numpy as np\n"
        "from hilstation.tune.response import response\n"
        "r = response(0.98, (1, 3, 1, 5), 0.01, np.array([0.1, 1.0]), 0.5)\n"
        "print(json.dumps([float(r.total_db[0]), sorted(m for m in sys.modules if m.startswith('scipy.s'))]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    gain, scipy_s = json.loads(proc.stdout)
    assert abs(gain) < 0.5 and scipy_s == [], (gain, scipy_s)  # a complementary filter passes the angle: 0 dB


@pytest.mark.slow
def test_the_full_parser_of_every_command_still_builds() -> None:
    """Only the chosen command's module is imported: each one's --help must work on its own."""
    from hilstation.cli.main import COMMANDS

    for name in COMMANDS:
        proc = subprocess.run(
            [sys.executable, "-m", "hilstation", name, "--help"],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert proc.returncode == 0 and proc.stdout.startswith(f"usage: hilstation {name}"), (name, proc.stderr)


def test_every_name_of_the_filters_package_is_its_modules_own() -> None:
    """hilstation.filters loads each name from its module when first asked (PEP 562): every name in __all__ has
    a home, each resolves to that module's object, and a name it does not have is an AttributeError."""
    import importlib

    from hilstation import filters

    assert sorted(filters.__all__) == sorted(filters._HOME)
    for name, home in filters._HOME.items():
        assert getattr(filters, name) is getattr(importlib.import_module(f"hilstation.filters.{home}"), name)
    assert set(filters.__all__) <= set(dir(filters))
    with pytest.raises(AttributeError, match="no attribute 'FilterParam'"):
        _ = filters.FilterParam  # type: ignore[attr-defined]


# a hilstation command, then numpy's and scipy's linear algebra loaded in its process: the threads it then has
_THREADS = """
import os
from hilstation.cli.main import main
try:
    main(["--version"])
except SystemExit:
    pass
import numpy, scipy.linalg
print(len(os.listdir("/proc/self/task")))
"""


def _threads_after_a_command(env_blas: str | None) -> int:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if env_blas is not None:
        env["OPENBLAS_NUM_THREADS"] = env_blas
    proc = subprocess.run(
        [sys.executable, "-c", _THREADS], capture_output=True, text=True, timeout=120, check=True, env=env
    )
    return int(proc.stdout.split()[-1])


def test_a_command_runs_its_linear_algebra_on_one_thread_unless_the_user_says_otherwise() -> None:
    # numpy's and scipy's OpenBLAS each start a pool at import; a command's process keeps only its own thread
    assert _threads_after_a_command(None) == 1
    # the user's own setting wins: two threads a pool, one of them the main thread, the other a worker each
    assert _threads_after_a_command("2") == 3
