"""SVG export of a pyqtgraph item, working around pyqtgraph's SVG exporter on Qt >= 6.7, and at numpy's speed.

pyqtgraph 0.13-0.14 parses the path data that Qt's SVG generator writes, splitting it on single spaces and
expecting "x,y" pairs; newer Qt separates points with newlines and closes shapes with a lone "Z", and the
exporter raises ValueError (pyqtgraph issue #3485, open). The path data is normalised before pyqtgraph reads it:
whitespace made single spaces, and the "Z" tokens dropped (every closed shape Qt writes returns to its first point
with an explicit L before the Z, so nothing drawn changes).

pyqtgraph then maps every point of a path through its group's matrix one at a time (a numpy call a point: 1.8 s of
a report's 5.5 for its five figures). Groups that hold only paths are mapped here instead, all of a path's points
at once with the same arithmetic and the same number formatting, so the file is byte for byte what pyqtgraph
writes (tests/plots/test_svg.py); groups with text or other shapes are left to pyqtgraph.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any
from xml.dom import minidom

import numpy as np
from pyqtgraph.exporters import SVGExporter

_module = sys.modules[SVGExporter.__module__]
_original = getattr(_module, "_hilstation_original", _module.correctCoordinates)
_MAPPED = "hilstation-mapped-path"  # a mapped path's tag while pyqtgraph's pass runs (it skips unknown tags)


def _elements(node: Any) -> list[Any]:
    return [ch for ch in node.childNodes if isinstance(ch, minidom.Element)]


def _matrix(group: Any) -> np.ndarray:
    """The group's transform as pyqtgraph reads it: [[a, c, e], [b, d, f]], the identity without one."""
    match = re.match(r"matrix\((.*)\)", group.getAttribute("transform"))
    vals = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0] if match is None else [float(a) for a in match.groups()[0].split(",")]
    return np.array([[vals[0], vals[2], vals[4]], [vals[1], vals[3], vals[5]]])


def _mapped_path(d: str, tr: np.ndarray) -> str:
    """Path data mapped through tr as pyqtgraph maps it: each "[letter]x,y" token, x' = (a x + c y) + e."""
    letters: list[str] = []
    xs: list[float] = []
    ys: list[float] = []
    for token in d.split(" "):
        x, y = token.split(",")
        if x[0].isalpha():
            letters.append(x[0])
            x = x[1:]
        else:
            letters.append("")
        xs.append(float(x))
        ys.append(float(y))
    x_in, y_in = np.array(xs), np.array(ys)
    with np.errstate(invalid="ignore", over="ignore"):  # a nan or inf point does not plot, as in pyqtgraph
        x_out = (tr[0, 0] * x_in + tr[0, 1] * y_in) + tr[0, 2]
        y_out = (tr[1, 0] * x_in + tr[1, 1] * y_in) + tr[1, 2]
    # Python's str of a float is numpy's of a float64 (both the shortest repr that reads back), as pyqtgraph writes
    text = "".join(f"{t}{x!s},{y!s} " for t, x, y in zip(letters, x_out.tolist(), y_out.tolist(), strict=True))
    # pyqtgraph's rule: a path must start with a move (it replaces the first character)
    return text if text[0] == "M" else f"M{text[1:]}"


def _map_path_groups(node: Any) -> list[Any]:
    """Map every path of each group that holds paths only, drop the group's transform and correct its paths'
    stroke width, as pyqtgraph would; the paths are renamed so that its pass leaves them. Returns them."""
    renamed = []
    for group in node.getElementsByTagName("g"):
        children = _elements(group)
        if not children or any(ch.tagName != "path" for ch in children):
            continue
        tr = _matrix(group)
        for ch in children:
            d = ch.getAttribute("d").strip()
            if not d:  # pyqtgraph skips it (no stroke width corrected) but removes the group's transform: renamed
                ch.tagName = ch.nodeName = _MAPPED  # too, or its pass would remove the transform a second time
                renamed.append(ch)
                continue
            ch.setAttribute("d", _mapped_path(d, tr))
            if ch.getAttribute("vector-effect") != "non-scaling-stroke" and group.getAttribute("stroke-width") != "":
                w = float(group.getAttribute("stroke-width"))
                s = (tr[:, :2] * np.array([[w, 0.0], [0.0, 0.0]])[:, None, :]).sum(axis=2) + tr[:, 2]
                ch.setAttribute("stroke-width", str(((s[0] - s[1]) ** 2).sum() ** 0.5))
            ch.tagName = ch.nodeName = _MAPPED
            renamed.append(ch)
        group.removeAttribute("transform")
    return renamed


def normalise_paths(node: Any) -> None:
    """Every path's data as pyqtgraph can read it: single spaces, no "Z" (the Qt >= 6.7 fix above)."""
    for path in node.getElementsByTagName("path"):
        tokens = [t for t in path.getAttribute("d").split() if t not in ("Z", "z")]
        path.setAttribute("d", " ".join(tokens))


def _corrected(node: Any, defs: Any, item: Any, options: Any) -> Any:
    normalise_paths(node)
    renamed = _map_path_groups(node)
    try:
        return _original(node, defs, item, options)
    finally:
        for ch in renamed:
            ch.tagName = ch.nodeName = "path"


_module._hilstation_original = _original  # type: ignore[attr-defined]
_module.correctCoordinates = _corrected  # type: ignore[attr-defined]


def export_svg(item: Any, path: Path) -> None:
    """Write item (a PlotItem or a scene) as SVG to path."""
    SVGExporter(item).export(str(path))
