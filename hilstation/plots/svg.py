"""SVG export of a pyqtgraph item, working around pyqtgraph's SVG exporter on Qt >= 6.7.

pyqtgraph 0.13-0.14 parses the path data that Qt's SVG generator writes, splitting it on single spaces and
expecting "x,y" pairs; newer Qt separates points with newlines and closes shapes with a lone "Z", and the
exporter raises ValueError (pyqtgraph issue #3485, open). The path data is normalised before pyqtgraph reads it:
whitespace made single spaces, and the "Z" tokens dropped (every closed shape Qt writes returns to its first point
with an explicit L before the Z, so nothing drawn changes).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from pyqtgraph.exporters import SVGExporter

_module = sys.modules[SVGExporter.__module__]
_original = _module.correctCoordinates


def _normalised(node: Any, defs: Any, item: Any, options: Any) -> Any:
    for path in node.getElementsByTagName("path"):
        tokens = [t for t in path.getAttribute("d").split() if t not in ("Z", "z")]
        path.setAttribute("d", " ".join(tokens))
    return _original(node, defs, item, options)


if _original is not _normalised:
    _module.correctCoordinates = _normalised  # type: ignore[attr-defined]


def export_svg(item: Any, path: Path) -> None:
    """Write item (a PlotItem or a scene) as SVG to path."""
    SVGExporter(item).export(str(path))
