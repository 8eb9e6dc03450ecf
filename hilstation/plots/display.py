"""Whether a window can be shown here and whether Qt can load its platform plugin, asked without loading Qt
(the TUI asks before offering the scope; the CLI before a window or a figure).

Qt aborts the process ("Aborted", no Python exception) when its platform plugin's system libraries are missing
(libxcb-cursor0 and friends for xcb): so before Qt starts, the plugin it will load is found as Qt finds it and
its libraries are resolved with ldd, and a missing one becomes one line naming the Debian packages to install.
"""

from __future__ import annotations

import ctypes
import functools
import importlib.util
import os
import re
import shutil
import subprocess
from collections.abc import Mapping
from pathlib import Path

from hilstation import plots
from hilstation.errors import UsageError

# The Debian packages of the system libraries PySide6's xcb, wayland and offscreen platform plugins link, and
# those of Qt's Gui/Core/DBus libraries under them (read from the wheel's libraries with readelf and mapped
# with dpkg -S on Debian 12; tests/plots/test_display.py keeps the table complete for the installed wheel).
DEBIAN_PACKAGES: dict[str, str] = {
    "libGL.so.1": "libgl1",
    "libEGL.so.1": "libegl1",
    "libX11.so.6": "libx11-6",
    "libX11-xcb.so.1": "libx11-xcb1",
    "libxcb.so.1": "libxcb1",
    "libxcb-cursor.so.0": "libxcb-cursor0",
    "libxcb-icccm.so.4": "libxcb-icccm4",
    "libxcb-image.so.0": "libxcb-image0",
    "libxcb-keysyms.so.1": "libxcb-keysyms1",
    "libxcb-randr.so.0": "libxcb-randr0",
    "libxcb-render.so.0": "libxcb-render0",
    "libxcb-render-util.so.0": "libxcb-render-util0",
    "libxcb-shape.so.0": "libxcb-shape0",
    "libxcb-shm.so.0": "libxcb-shm0",
    "libxcb-sync.so.1": "libxcb-sync1",
    "libxcb-util.so.1": "libxcb-util1",
    "libxcb-xfixes.so.0": "libxcb-xfixes0",
    "libxcb-xkb.so.1": "libxcb-xkb1",
    "libxkbcommon.so.0": "libxkbcommon0",
    "libxkbcommon-x11.so.0": "libxkbcommon-x11-0",
    "libwayland-client.so.0": "libwayland-client0",
    "libwayland-cursor.so.0": "libwayland-cursor0",
    "libfontconfig.so.1": "libfontconfig1",
    "libfreetype.so.6": "libfreetype6",
    "libglib-2.0.so.0": "libglib2.0-0",
    "libgthread-2.0.so.0": "libglib2.0-0",
    "libdbus-1.so.3": "libdbus-1-3",
    "libz.so.1": "zlib1g",
    "libzstd.so.1": "libzstd1",
}

# the platforms that connect to a display server, and the variable naming it (Qt aborts without one)
_DISPLAY_VARIABLES = {"xcb": "DISPLAY", "wayland": "WAYLAND_DISPLAY", "wayland-egl": "WAYLAND_DISPLAY"}
# platform names served by a plugin of another name (the wayland plugin answers to all three)
_PLUGIN_FILES = {"wayland-egl": "wayland", "wayland-brcm": "wayland"}
_NOT_FOUND = re.compile(r"^\s*(\S+) => not found\s*$", re.MULTILINE)
_DLOPEN_MISSING = re.compile(r"(\S+\.so[.\d]*): cannot open shared object file")


def display_problem() -> str | None:
    """None when Qt can show a window: a DISPLAY or WAYLAND_DISPLAY, or a QT_QPA_PLATFORM the user chose (the
    tests choose offscreen), and a platform plugin Qt can load; otherwise why not, in one line."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) and not (
        os.environ.get("QT_QPA_PLATFORM") and not plots.OFFSCREEN_BY_DEFAULT
    ):
        return (
            "no graphical display here (DISPLAY and WAYLAND_DISPLAY are unset): "
            "the scope needs one (ssh -X, or a desktop)"
        )
    return platform_problem("the scope")


def require_display(what: str = "the scope") -> None:
    """UsageError (one line) when no window can be shown here; what: the window's name in the message."""
    problem = display_problem()
    if problem is not None:
        raise UsageError(problem.replace("the scope", what))


def require_qt_platform(what: str) -> None:
    """UsageError (one line) when Qt could not load its platform plugin here (it would abort the process);
    what: what needs Qt, for the message ("the figures")."""
    problem = platform_problem(what)
    if problem is not None:
        raise UsageError(problem)


def platform_problem(what: str, env: Mapping[str, str] | None = None) -> str | None:
    """None when one of the platforms Qt will try can load, or when this cannot be told (no PySide6 found, a
    plugin not found by its file name libq<platform>.so); otherwise one line: what cannot start, each platform
    and why (no display for it; the libraries its plugin misses and their Debian packages)."""
    env = os.environ if env is None else env
    candidates = platform_candidates(env)
    dirs = plugin_dirs(env)
    if not dirs:
        return None
    reasons: list[str] = []
    for platform in candidates:
        name = _PLUGIN_FILES.get(platform, platform)
        plugins = [d / f"libq{name}.so" for d in dirs if (d / f"libq{name}.so").is_file()]
        display_variable = _DISPLAY_VARIABLES.get(platform)
        if not plugins:
            return None  # a plugin this check does not know how to find: Qt decides
        if display_variable is not None and not env.get(display_variable):
            reasons.append(f"Qt's {platform} platform needs a display and {display_variable} is unset")
            continue
        missing = [_missing_libraries(plugin) for plugin in plugins]  # Qt falls back to the next directory's
        if not all(missing):
            return None
        reasons.append(missing_libraries_reason(platform, missing[0]))
    return f"{what} cannot start: {'; '.join(reasons)}" if reasons else None


def missing_libraries_reason(platform: str, missing: list[str]) -> str:
    """Why a platform plugin whose libraries (sonames) are not found cannot load, and what to do: the Debian
    packages that hold them (apt-get install ...), or the libraries themselves when no package is known."""
    packages = list(dict.fromkeys(DEBIAN_PACKAGES[name] for name in missing if name in DEBIAN_PACKAGES))
    unknown = [name for name in missing if name not in DEBIAN_PACKAGES]
    advice = f"apt-get install {' '.join(packages)}" if packages else "install the packages that provide them"
    if packages and unknown:
        advice += f" and what provides {', '.join(unknown)}"
    return (
        f"Qt's {platform} platform plugin needs {', '.join(missing)}, not found here: {advice} "
        "(docs/figures.md lists them all)"
    )


def platform_candidates(env: Mapping[str, str]) -> list[str]:
    """The platform plugins Qt will try, in order: QT_QPA_PLATFORM's list ("wayland;xcb", options after a
    colon dropped), else wayland then xcb in a Wayland session, else xcb (PySide6's default on Linux)."""
    chosen = env.get("QT_QPA_PLATFORM", "")
    if chosen:
        return [entry.split(":")[0] for entry in chosen.split(";") if entry.split(":")[0]]
    if env.get("XDG_SESSION_TYPE") == "wayland" and env.get("WAYLAND_DISPLAY"):
        return ["wayland", "xcb"]
    return ["xcb"]


def plugin_dirs(env: Mapping[str, str]) -> list[Path]:
    """Where Qt looks for platform plugins, first first: QT_QPA_PLATFORM_PLUGIN_PATH, QT_PLUGIN_PATH's
    platforms/, then PySide6's own; [] when PySide6 is not found (another binding: not checked)."""
    spec = importlib.util.find_spec("PySide6")
    if spec is None or not spec.submodule_search_locations:
        return []
    dirs = [Path(d) for d in env.get("QT_QPA_PLATFORM_PLUGIN_PATH", "").split(os.pathsep) if d]
    dirs += [Path(d) / "platforms" for d in env.get("QT_PLUGIN_PATH", "").split(os.pathsep) if d]
    dirs += [Path(d) / "Qt" / "plugins" / "platforms" for d in spec.submodule_search_locations]
    return [d for d in dirs if d.is_dir()]


@functools.cache
def _missing_libraries(plugin: Path) -> list[str]:
    """The sonames the plugin needs (directly or through the libraries it loads) that the dynamic loader cannot
    find: ldd lists them all (it resolves without running anything); without ldd, a dlopen names the first."""
    ldd = shutil.which("ldd")
    if ldd is not None:
        try:
            out = subprocess.run([ldd, str(plugin)], capture_output=True, text=True, timeout=30, check=False).stdout
        except (OSError, subprocess.SubprocessError):
            out = None
        if out is not None:
            return list(dict.fromkeys(_NOT_FOUND.findall(out)))
    try:
        ctypes.CDLL(str(plugin))
    except OSError as exc:
        match = _DLOPEN_MISSING.search(str(exc))
        return [match.group(1) if match else str(exc)]
    return []
