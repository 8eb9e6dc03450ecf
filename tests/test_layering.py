"""The pure core imports no edge, no UI, no I/O library and starts no thread."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CORE = [
    "hilstation.protocol",
    "hilstation.errors",
    "hilstation.units",
    "hilstation.filters",
    "hilstation.calib",
    "hilstation.calib.calibrate",
    "hilstation.calib.record",
    "hilstation.tune.grid",
    "hilstation.tune.search",
    "hilstation.tune.manoeuvres",
    "hilstation.tune.choice",
    "hilstation.tune.counts_source",
    "hilstation.tune.stationary",
    "hilstation.filters.recursive",
    "hilstation.filters.window_sums",
    "hilstation.convert.imu",
    "hilstation.convert.ros_messages",
    "hilstation.push.plan",
    "hilstation.verify.replay",
    "hilstation.export.formats",
]
# threading and socket are absent on purpose: scipy imports them for itself. What the core must not do
# is start a thread (checked below) or reach an edge or a UI.
FORBIDDEN = [
    "serial",
    "textual",
    "pyqtgraph",
    "PySide6",
    "mcap",
    "asyncio",
    "hilstation.cli",
    "hilstation.device",
    "hilstation.transport",
    "hilstation.sim",
    "hilstation.tui",
    "hilstation.plots",
    "hilstation.log",
    "hilstation.records",
    "hilstation.capture",
    # the board history is an edge (database I/O): the core neither reads nor writes it
    "hilstation.history",
    "sqlalchemy",
    "alembic",
]


def test_core_imports_nothing_from_edges_or_uis() -> None:
    code = (
        "import sys, json\n"
        f"for m in {CORE!r}: __import__(m)\n"
        "import numpy as np, threading\n"
        "from hilstation.filters import FilterParams, run_chain\n"
        "run_chain(FilterParams(), np.zeros((50, 3), int), np.zeros((50, 3), int) + [0, 0, 256])\n"
        "from hilstation.filters import recursive, window_sums\n"
        "recursive.compile_kernels(); window_sums.compile_kernel()  # numba compiles without a thread of its own\n"
        "assert threading.active_count() == 1, threading.enumerate()\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    loaded = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    bad = [m for m in loaded if any(m == f or m.startswith(f + ".") for f in FORBIDDEN)]
    assert bad == []


# The bench job's steps (sessions, the recorder, pushes, records, estimation, the search, the replay) are carried
# out in hilstation.bench alone; the user interfaces present them. Imports under TYPE_CHECKING (types only) are
# allowed: they run nothing.
UI_PACKAGES = ("cli", "tui", "report")
WORKFLOW_INTERNALS = (
    "hilstation.device",
    "hilstation.capture",
    "hilstation.transport",
    "hilstation.push",
    "hilstation.records.snapshots",
    "hilstation.calib.calibrate",
    "hilstation.tune",
    "hilstation.verify",
    "hilstation.filters.board",
)
WORKFLOW_NAMES = {"write_record", "write_snapshot", "append_log", "DeviceSession", "Recorder"}
# what each UI must present through the workflow layer (the CLI has probe; the TUI's connect is the board link)
PRESENTS = {
    "cli": {"capture", "calibrate", "tune", "push", "verify", "probe"},
    "tui": {"board", "capture", "calibrate", "tune", "push", "verify"},
}


def _runtime_imports(path: Path) -> list[tuple[str, set[str]]]:
    """(module, imported names) of every import in a file that is not inside an `if TYPE_CHECKING:` block."""
    tree = ast.parse(path.read_text())
    typing_only: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            typing_only.update(id(n) for n in ast.walk(node))
    out = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom) and node.module:
            out.append((node.module, {a.name for a in node.names}))
        elif isinstance(node, ast.Import):
            out.extend((a.name, set()) for a in node.names)
    return out


def _ui_files(package: str) -> list[Path]:
    return sorted((ROOT / "hilstation" / package).rglob("*.py"))


def test_user_interfaces_run_the_bench_job_only_through_the_workflow_layer() -> None:
    bad = []
    for package in UI_PACKAGES:
        for path in _ui_files(package):
            for module, names in _runtime_imports(path):
                if any(module == m or module.startswith(m + ".") for m in WORKFLOW_INTERNALS):
                    bad.append(f"{path.relative_to(ROOT)} imports {module}")
                bad.extend(
                    f"{path.relative_to(ROOT)} imports {n} from {module}" for n in sorted(names & WORKFLOW_NAMES)
                )
    assert bad == []


def test_both_user_interfaces_present_their_workflows_from_the_bench_layer() -> None:
    for package, wanted in PRESENTS.items():
        used = {
            module.split(".")[2]
            for path in _ui_files(package)
            for module, _names in _runtime_imports(path)
            if module.startswith("hilstation.bench.")
        }
        assert wanted <= used, f"hilstation/{package} does not use hilstation.bench for {sorted(wanted - used)}"
