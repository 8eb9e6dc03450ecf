"""Figures rendered to image files with pyqtgraph, and the live windows (a UI layer: imports Qt; the core never
imports this).

Without a display Qt runs offscreen; this is set here, before any submodule imports Qt. OFFSCREEN_BY_DEFAULT
says whether it was set here (the figures need no display) rather than chosen by the user.
"""

import os

OFFSCREEN_BY_DEFAULT = False
if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY") and not os.environ.get("QT_QPA_PLATFORM"):
    os.environ["QT_QPA_PLATFORM"] = "offscreen"
    OFFSCREEN_BY_DEFAULT = True
