"""The report page in a real browser: Debian's headless Chromium renders every kind of page at 1280 px; every
figure loaded, no table wider than the page, no element outside it, no text outside its box; and the
screenshot is looked at: a page of text, each figure drawn where the browser put it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.report.browser import WIDTH_PX, Browser, pixels
from tests.report.conftest import KINDS, Pages, same_worker

PAGES = [
    pytest.param(kind, capture, marks=same_worker(kind), id=f"{kind}-{'capture' if capture else 'record'}")
    for kind, capture in [("everything", False), *((kind, True) for kind in KINDS)]
]


@pytest.mark.browser
@pytest.mark.parametrize(("kind", "with_capture"), PAGES)
def test_chromium_renders_the_page_at_1280_px_with_every_figure_and_nothing_outside_its_box(
    kind: str, with_capture: bool, pages: Pages, browser: Browser, tmp_path: Path
) -> None:
    page = pages.page(kind, with_capture)
    shown = browser.render(page.html, tmp_path)
    facts = shown.facts
    assert facts["width"] == WIDTH_PX
    assert facts["scroll_width"] <= WIDTH_PX, "the page scrolls sideways"
    embedded = page.html.read_text().count("<img ")
    assert len(facts["images"]) == embedded
    for image in facts["images"]:
        assert image["complete"] and image["natural_width"] > 0 and image["natural_height"] > 0, image["alt"]
    assert facts["tables"], "no table rendered"
    for table in facts["tables"]:
        assert table["rect"][2] <= WIDTH_PX and table["scroll_width"] <= table["client_width"], table
    assert facts["outside_page"] == []
    assert facts["overflowing"] == []
    assert facts["text_outside"] == []
    # the screenshot: the whole page, text on white, each figure drawn inside its box
    px = pixels(shown.screenshot)
    assert px.shape[1] == WIDTH_PX and px.shape[0] == min(facts["height"], 16_000)
    ink = px.min(axis=2) < 128
    assert 0.005 < ink.mean() < 0.5, "a blank or a black page"
    assert ink[:120].any(), "no heading at the top"
    for image in facts["images"]:
        left, top, right, bottom = image["rect"]
        assert right - left > 0.9 * (facts["width"] - 80), image  # a figure as wide as the text
        region = px[top:bottom, left:right].astype(int)
        if region.size == 0:
            continue  # below the screenshot's limit
        coloured = (region.max(axis=2) - region.min(axis=2)) > 60  # a curve, not grey text or white
        # distinct colours counted as packed 24-bit values: a sort of ints, not of rows (seconds a figure)
        colours = np.unique((region[..., 0] << 16) | (region[..., 1] << 8) | region[..., 2]).size
        assert coloured.mean() > 0.001 and colours > 50, image["alt"]
