"""numba, imported on first use with its disk cache in the user's cache directory rather than the source tree.

By default numba caches a `cache=True` kernel beside its source, in the package's __pycache__: running the tool
from a checkout wrote files into the tree (and an installed package's directory may not be writable). Every
kernel is compiled through load_numba(), which points numba's cache at $XDG_CACHE_HOME/hilstation/numba
(~/.cache/hilstation/numba without it) unless the user set NUMBA_CACHE_DIR. numba keys each cache by its source
file's path and stamp, so checkouts side by side do not share or clobber kernels.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any


def cache_dir() -> Path:
    """Where numba's cache goes: $XDG_CACHE_HOME/hilstation/numba, or ~/.cache/hilstation/numba when it is unset
    or not absolute (the XDG base directory specification ignores a relative one)."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    root = Path(base) if os.path.isabs(base) else Path.home() / ".cache"
    return root / "hilstation" / "numba"


def load_numba() -> Any:  # the numba module: its njit is untyped
    """The numba module, its cache directory set first. Through the environment, which numba's configuration
    reads at import and again whenever it changes (its compiler reloads it), and which worker processes inherit;
    and on numba.config for a numba some other code imported before the variable was set."""
    os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_dir()))
    import numba  # noqa: PLC0415 (on first use: 0.15 s to import, and only the compiled kernels need it)

    config: Any = numba.config  # its settings are module globals set from the environment: mypy cannot see them
    if not config.CACHE_DIR:
        config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
    return numba
