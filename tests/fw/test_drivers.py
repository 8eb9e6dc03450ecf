"""The paper board's sensor drivers (firmware_proto/fw/drivers/) against register-level models of the ITG-3200
and the ADXL345 (firmware_proto/fw/models/sensor_models.c), under ASan/UBSan, and built for the Cortex-M3."""

from __future__ import annotations

import re
from pathlib import Path

from tests.conftest import SUMMARY
from tests.fw.device import make


def test_drivers_pass_against_the_sensor_models(tmp_path: Path) -> None:
    out = make(tmp_path, "drivers-test")
    for part in ("ITG-3200 at 0x68 and 0x69", "ADXL345 at 0x53 and 0x1D", "a held bus, a part gone"):
        assert re.search(rf"^drivers: .*{re.escape(part)}.*: ok$", out, re.M), out
    checks = int(re.search(r"drivers: (\d+) checks passed", out).group(1))  # type: ignore[union-attr]
    assert checks >= 60
    SUMMARY.append(f"sensor drivers vs register-level ITG-3200/ADXL345 models: {checks} checks passed")


def test_drivers_build_for_the_cortex_m3(tmp_path: Path) -> None:
    out = make(tmp_path, "drivers-arm-size")
    total = int(re.search(r"^\s*(\d+)\s+0\s+0\s+\d+\s+\w+\s+\(TOTALS\)", out, re.M).group(1))  # type: ignore[union-attr]
    deepest = max(int(m) for m in re.findall(r"^stack: (\d+) bytes", out, re.M))
    assert 0 < total < 2048 and deepest < 128  # no data, no bss: the drivers keep their state in the caller's struct
    SUMMARY.append(f"sensor drivers for Cortex-M3 (-Os): text {total} B, deepest frame {deepest} B")
