"""A simulated board on a clock filters interpreted and loads the compiled recursion in a thread of its own, half-way
through the interpreter's budget (sim/device.py, filters/iir.py): a short run never loads numba, a long one never
stalls its clock on the load."""

from __future__ import annotations

import json
import subprocess
import sys

# a board at 50 times real time in a fresh interpreter, brought up to the present again and again until the thread
# that loads its kernel starts (what was loaded, and by which thread, at each change, with the interpreter's budget
# then), and then until that thread ends
_SCRIPT = """
import json, sys, threading, time
from hilstation.filters import iir
from hilstation.sim.device import SimDevice
from hilstation.sim.options import parse_sim_url
device = SimDevice(parse_sim_url("sim://?speed=50&flash=none"))
seen = []
loader = None
deadline = time.monotonic() + 100  # bounds a hang; the loader's start is what ends the loop
while loader is None and time.monotonic() < deadline:
    device.sync()
    loader = next((t for t in threading.enumerate() if t.name == "hilstation-sim-kernel"), None)
    state = ["numba" in sys.modules, loader is not None]
    if not seen or seen[-1][:2] != state:
        seen.append([*state, iir._budget["steps"] / iir.INTERPRETED_BUDGET_STEPS])
if loader is not None:
    loader.join(100)
print(json.dumps({"seen": seen, "loaded": iir._loaded()}))
"""


def test_a_board_on_a_clock_loads_its_kernel_in_its_own_thread_half_way_through_the_budget() -> None:
    proc = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True, timeout=150, check=True)
    out = json.loads(proc.stdout)
    seen = out["seen"]
    assert out["loaded"], out
    # powered on without numba; the thread that loads it starts once half the budget has been run interpreted
    assert seen[0][:2] == [False, False] and seen[0][2] > 0.5, seen
    started = next(s for s in seen if s[1])  # seen as soon as the sync that started it returned
    assert started[2] <= 0.5, seen
