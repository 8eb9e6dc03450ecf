"""Headless Chromium for the report's browser test: the page's layout facts as the browser computes them
(a small script added to a copy of the page writes them into the DOM, which --dump-dom prints) and a
screenshot, both at the same window width with scrollbars hidden (the layout does not change with the
window's height)."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

WIDTH_PX = 1280
MAX_HEIGHT_PX = 16_000  # below Chromium's largest surface (16,384 px)

# Runs after the page and its images have loaded. For every image: loaded and decoded (naturalWidth > 0);
# for every element: its box within the page, and its content within its box (scrollWidth <= clientWidth, for
# boxes that are not inline); for every run of text: its lines within its block's box. Rectangles are in
# page coordinates (the page is not scrolled).
_SCRIPT = r"""
<script>
window.addEventListener("load", () => {
  const de = document.documentElement, body = document.body;
  const W = de.clientWidth;
  const name = (el) => el.tagName.toLowerCase() + (el.id ? "#" + el.id : "") +
    (el.textContent ? ": " + el.textContent.trim().slice(0, 60) : "");
  const rect = (r) => [Math.round(r.left), Math.round(r.top), Math.round(r.right), Math.round(r.bottom)];
  const facts = {width: W, scroll_width: de.scrollWidth, height: de.scrollHeight,
                 images: [], tables: [], outside_page: [], overflowing: [], text_outside: []};
  for (const img of document.images) {
    facts.images.push({alt: img.alt, complete: img.complete, natural_width: img.naturalWidth,
                       natural_height: img.naturalHeight, rect: rect(img.getBoundingClientRect())});
  }
  for (const t of document.querySelectorAll("table")) {
    facts.tables.push({rect: rect(t.getBoundingClientRect()), scroll_width: t.scrollWidth,
                       client_width: t.clientWidth, head: t.rows[0] ? t.rows[0].textContent.slice(0, 60) : ""});
  }
  for (const el of body.querySelectorAll("*")) {
    if (el.tagName === "SCRIPT" || el.tagName === "STYLE") continue;
    const r = el.getBoundingClientRect();
    if (r.width === 0 && r.height === 0) continue;
    if (r.left < -0.5 || r.right > W + 0.5) facts.outside_page.push({el: name(el), rect: rect(r)});
    const inline = getComputedStyle(el).display === "inline";
    if (!inline && el.clientWidth > 0 && el.scrollWidth > el.clientWidth + 1) {
      facts.overflowing.push({el: name(el), scroll_width: el.scrollWidth, client_width: el.clientWidth});
    }
  }
  const walker = document.createTreeWalker(body, NodeFilter.SHOW_TEXT);
  const range = document.createRange();
  while (walker.nextNode()) {
    const node = walker.currentNode;
    if (!node.textContent.trim()) continue;
    let block = node.parentElement;
    while (block && getComputedStyle(block).display === "inline") block = block.parentElement;
    if (!block || block.tagName === "SCRIPT" || block.tagName === "STYLE") continue;
    const box = block.getBoundingClientRect();
    range.selectNodeContents(node);
    for (const r of range.getClientRects()) {
      if (r.left < box.left - 1 || r.right > box.right + 1 || r.right > W + 0.5) {
        facts.text_outside.push({text: node.textContent.trim().slice(0, 60), line: rect(r), box: rect(box)});
        break;
      }
    }
  }
  const out = document.createElement("pre");
  out.id = "hs-layout-facts";
  out.textContent = JSON.stringify(facts);
  body.appendChild(out);
});
</script>
"""
_FACTS = re.compile(r'<pre id="hs-layout-facts">(.*?)</pre>', re.S)


def chromium() -> str:
    """The Chromium binary, which tools/test.sh installs with the other system packages; the test fails without
    it (a browser test that skips where the browser is missing proves nothing there)."""
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        pytest.fail("chromium is missing: tools/test.sh installs it as root (apt-get install chromium)")
    return found


def _run(browser: str, profile: Path, *args: str) -> str:
    cmd = [
        browser,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--force-device-scale-factor=1",
        f"--user-data-dir={profile}",
        *args,
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


@dataclass(frozen=True)
class Rendered:
    facts: dict[str, Any]
    screenshot: Path


def render(page: Path, work: Path) -> Rendered:
    """The page's layout facts and a screenshot of all of it, at WIDTH_PX."""
    browser = chromium()
    work.mkdir(parents=True, exist_ok=True)
    probe = work / f"{page.stem}-probe.html"
    probe.write_text(page.read_text().replace("</body>", _SCRIPT + "</body>"))
    dom = _run(
        browser,
        work / "profile",
        f"--window-size={WIDTH_PX},1000",
        "--virtual-time-budget=10000",  # the load handler runs before the DOM is printed
        "--dump-dom",
        probe.as_uri(),
    )
    found = _FACTS.search(dom)
    assert found, "the layout script left no facts in the DOM"
    facts: dict[str, Any] = json.loads(html.unescape(found.group(1)))
    height = min(int(facts["height"]), MAX_HEIGHT_PX)
    shot = work / f"{page.stem}.png"
    _run(browser, work / "profile", f"--window-size={WIDTH_PX},{height}", f"--screenshot={shot}", page.as_uri())
    return Rendered(facts, shot)


def pixels(path: Path) -> np.ndarray:
    """The PNG as an (H, W, 3) uint8 array."""
    from PySide6.QtGui import QImage

    image = QImage(str(path)).convertToFormat(QImage.Format.Format_RGB888)
    h, w, stride = image.height(), image.width(), image.bytesPerLine()
    return np.frombuffer(bytes(image.constBits()), dtype=np.uint8).reshape(h, stride)[:, : 3 * w].reshape(h, w, 3)
