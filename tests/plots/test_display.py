"""Qt's platform plugin checked before Qt starts: a plugin whose libraries cannot be found is one line naming them
and their Debian packages and a non-zero exit, never Qt's own abort; the package table covers the wheel's
plugins."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hilstation.plots import display
from tests.conftest import ROOT

SAMPLE = ROOT / "sample_logs" / "paper-10min.mcap"
# the C runtime and the wheel's own Qt libraries: not system packages a user installs for Qt
_NOT_PACKAGED = re.compile(r"^(libQt6|libc\.so|libm\.so|libstdc\+\+|libgcc_s|ld-linux|libicu)")


def _plugin_needing_an_absent_library(folder: Path, platform: str) -> Path:
    """A real shared object named as Qt's plugin for `platform`, linked against libhs-absent.so.1, which is
    then removed: the dynamic loader cannot find it, as it cannot find libxcb-cursor.so.0 on a bare machine."""
    gcc = shutil.which("gcc")
    assert gcc is not None, "gcc builds the stand-in plugin: tools/test.sh installs it (apt-get install gcc)"
    folder.mkdir(parents=True)
    (folder / "absent.c").write_text("int hs_absent(void) { return 1; }\n")
    (folder / "plugin.c").write_text("int hs_absent(void);\nint hs_plugin(void) { return hs_absent(); }\n")
    absent = folder / "libhs-absent.so.1"
    plugin = folder / f"libq{platform}.so"
    run = [gcc, "-shared", "-fPIC"]
    subprocess.run([*run, "-Wl,-soname,libhs-absent.so.1", "-o", str(absent), str(folder / "absent.c")], check=True)
    subprocess.run([*run, "-o", str(plugin), str(folder / "plugin.c"), str(absent)], check=True)
    absent.unlink()
    return plugin


def _commands(tmp_path: Path) -> dict[str, list[str]]:
    return {
        "scope": ["scope", "--port", "sim://?speed=max", "--duration", "1s"],
        "view": ["view", str(SAMPLE), "--duration", "1s"],
        "figures": ["calibrate", str(SAMPLE), "--out", str(tmp_path / "r.json"), "--plot", str(tmp_path / "f")],
    }


def _run(args: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hilstation", *args], capture_output=True, text=True, env=env, timeout=300, check=False
    )


@pytest.mark.parametrize("command", ["scope", "view", "figures"])
def test_a_platform_plugin_missing_a_library_is_one_line_naming_it_not_a_qt_abort(command: str, tmp_path: Path) -> None:
    # Qt's own variables choose the platform and where its plugin is: the check must look where Qt looks
    plugins = tmp_path / "platforms"
    _plugin_needing_an_absent_library(plugins, "hstest")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env |= {"QT_QPA_PLATFORM": "hstest", "QT_QPA_PLATFORM_PLUGIN_PATH": str(plugins)}
    proc = _run(_commands(tmp_path)[command], env)
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("hilstation: error: "), proc.stderr
    what = {"scope": "the scope", "view": "the viewer", "figures": "the figures"}[command]
    assert f"{what} cannot start: Qt's hstest platform plugin needs libhs-absent.so.1, not found here" in proc.stderr
    assert "Aborted" not in proc.stderr and "qt.qpa" not in proc.stderr


def test_the_xcb_platform_without_a_display_is_one_line_not_a_qt_abort(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env |= {"QT_QPA_PLATFORM": "xcb"}
    proc = _run(_commands(tmp_path)["figures"], env)
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    assert proc.stderr == (
        "hilstation: error: the figures cannot start: Qt's xcb platform needs a display and DISPLAY is unset\n"
    )


def test_missing_xcb_libraries_name_their_debian_packages() -> None:
    reason = display.missing_libraries_reason("xcb", ["libxcb-cursor.so.0", "libxcb-icccm.so.4", "libfoo.so.3"])
    assert reason == (
        "Qt's xcb platform plugin needs libxcb-cursor.so.0, libxcb-icccm.so.4, libfoo.so.3, not found here: "
        "apt-get install libxcb-cursor0 libxcb-icccm4 and what provides libfoo.so.3 (docs/figures.md lists them all)"
    )


def _needed(library: Path) -> list[str]:
    out = subprocess.run(["readelf", "-d", str(library)], capture_output=True, text=True, check=True).stdout
    return re.findall(r"\(NEEDED\)\s+Shared library: \[(.+?)\]", out)


def test_the_package_table_covers_every_system_library_of_the_wheels_platform_plugins() -> None:
    assert shutil.which("readelf"), "readelf reads the plugins' needs: it comes with gcc (apt-get install binutils)"
    (platforms,) = display.plugin_dirs({})
    qt_lib = platforms.parent.parent / "lib"
    libraries = [platforms / f"libq{p}.so" for p in ("xcb", "offscreen", "wayland")]
    libraries += [qt_lib / name for name in ("libQt6Gui.so.6", "libQt6Core.so.6", "libQt6DBus.so.6")]
    libraries += [qt_lib / name for name in ("libQt6XcbQpa.so.6", "libQt6WaylandClient.so.6")]
    needed = {name for library in libraries for name in _needed(library) if not _NOT_PACKAGED.match(name)}
    assert needed, libraries
    assert sorted(needed - display.DEBIAN_PACKAGES.keys()) == []
    # and the docs list every package of the xcb plugin's
    docs = (ROOT / "docs" / "figures.md").read_text()
    xcb_needs = _needed(platforms / "libqxcb.so") + _needed(qt_lib / "libQt6XcbQpa.so.6")
    xcb = {display.DEBIAN_PACKAGES[n] for n in xcb_needs if n in display.DEBIAN_PACKAGES}
    assert sorted(p for p in xcb if p not in docs) == []
