"""Headless Chromium for the report's browser test, one browser a test worker driven over the DevTools protocol
on a pipe (--remote-debugging-pipe: JSON messages ended by a NUL, commands on the child's fd 3, answers on its
fd 4; no port, no extra library). For each page: the layout facts as the browser computes them, from a script
evaluated once the page and its images have loaded, and a screenshot of all of it, both at the same viewport
width with scrollbars hidden (the layout does not change with the viewport's height).

One browser serves every page: a launch costs about a CPU-second of Chromium's own start, two a page before."""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

WIDTH_PX = 1280
MAX_HEIGHT_PX = 16_000  # below Chromium's largest surface (16,384 px)
TIMEOUT_S = 120.0  # bounds a hang: no page takes more than a few seconds

# Evaluated after the page and its images have loaded. For every image: loaded and decoded (naturalWidth > 0);
# for every element: its box within the page, and its content within its box (scrollWidth <= clientWidth, for
# boxes that are not inline); for every run of text: its lines within its block's box. Rectangles are in
# page coordinates (the page is not scrolled).
_FACTS_JS = r"""
(() => {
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
  return facts;
})()
"""


def chromium() -> str:
    """The Chromium binary, which tools/test.sh installs with the other system packages; the test fails without
    it (a browser test that skips where the browser is missing proves nothing there)."""
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        pytest.fail("chromium is missing: tools/test.sh installs it as root (apt-get install chromium)")
    return found


@dataclass(frozen=True)
class Rendered:
    facts: dict[str, Any]
    screenshot: Path


class Browser:
    """One headless Chromium and its DevTools pipe; `render` opens each page in a tab of its own."""

    def __init__(self, profile: Path) -> None:
        # to a file: a pipe nobody reads would stall Chromium once full
        profile.mkdir(parents=True, exist_ok=True)
        self._stderr_path = profile / "chromium-stderr.txt"
        self._stderr = self._stderr_path.open("wb")
        commands_r, self._commands = os.pipe()
        self._answers, answers_w = os.pipe()
        # bash puts the child's ends on fds 3 and 4, where --remote-debugging-pipe looks, and becomes Chromium;
        # from copies above 9 first, so that neither end is itself 3 or 4 when the other is moved there
        child_r, child_w = (fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10) for fd in (commands_r, answers_w))
        os.close(commands_r)
        os.close(answers_w)
        onto_3_and_4 = f'exec "$0" "$@" 3<&{child_r} 4>&{child_w} {child_r}<&- {child_w}>&-'
        self._proc = subprocess.Popen(
            [
                "/bin/bash",  # dash takes single-digit fds only
                "-c",
                onto_3_and_4,
                chromium(),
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
                "--remote-debugging-pipe",
                "about:blank",
            ],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=self._stderr,
            pass_fds=(child_r, child_w),
        )
        os.close(child_r)
        os.close(child_w)
        self._buffer = b""
        self._next_id = 0
        self._events: list[dict[str, Any]] = []

    def _send(self, method: str, session: str | None = None, **params: Any) -> int:
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params}
        if session is not None:
            message["sessionId"] = session
        data = json.dumps(message).encode() + b"\0"
        while data:
            data = data[os.write(self._commands, data) :]
        return self._next_id

    def _receive(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([self._answers], [], [], max(left, 0.0))
            if not ready:
                pytest.fail(f"Chromium gave no answer in {TIMEOUT_S:.0f} s")
            chunk = os.read(self._answers, 1 << 20)
            if not chunk:
                err = self._stderr_path.read_text(errors="replace")
                pytest.fail(f"Chromium closed its DevTools pipe: {err[-2000:]}")
            self._buffer += chunk
        message, _, self._buffer = self._buffer.partition(b"\0")
        answer: dict[str, Any] = json.loads(message)
        return answer

    def call(self, method: str, session: str | None = None, **params: Any) -> dict[str, Any]:
        """The result of one DevTools command (events that come before it are kept for `wait_for`)."""
        sent = self._send(method, session, **params)
        deadline = time.monotonic() + TIMEOUT_S
        while True:
            message = self._receive(deadline)
            if message.get("id") == sent:
                assert "error" not in message, (method, message["error"])
                result: dict[str, Any] = message["result"]
                return result
            if "method" in message:
                self._events.append(message)

    def wait_for(self, event: str, session: str) -> None:
        deadline = time.monotonic() + TIMEOUT_S
        while True:
            for i, message in enumerate(self._events):
                if message["method"] == event and message.get("sessionId") == session:
                    del self._events[: i + 1]
                    return
            message = self._receive(deadline)
            if "method" in message:
                self._events.append(message)

    def render(self, page: Path, work: Path) -> Rendered:
        """The page's layout facts and a screenshot of all of it, WIDTH_PX wide."""
        work.mkdir(parents=True, exist_ok=True)
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        try:
            self.call("Page.enable", session)
            self._viewport(session, 1000)
            self.call("Page.navigate", session, url=page.as_uri())
            self.wait_for("Page.loadEventFired", session)
            shown = self.call("Runtime.evaluate", session, expression=_FACTS_JS, returnByValue=True)
            assert "exceptionDetails" not in shown, shown["exceptionDetails"]
            facts: dict[str, Any] = shown["result"]["value"]
            self._viewport(session, min(int(facts["height"]), MAX_HEIGHT_PX))
            png = self.call("Page.captureScreenshot", session, format="png")["data"]
        finally:
            self.call("Target.closeTarget", targetId=target)
        shot = work / f"{page.stem}.png"
        shot.write_bytes(base64.b64decode(png))
        return Rendered(facts, shot)

    def _viewport(self, session: str, height_px: int) -> None:
        self.call(
            "Emulation.setDeviceMetricsOverride",
            session,
            width=WIDTH_PX,
            height=height_px,
            deviceScaleFactor=1,
            mobile=False,
        )

    def close(self) -> None:
        try:
            self.call("Browser.close")
        except BaseException:
            self._proc.kill()
        self._proc.wait(timeout=TIMEOUT_S)
        os.close(self._commands)
        os.close(self._answers)
        self._stderr.close()


def pixels(path: Path) -> np.ndarray:
    """The PNG as an (H, W, 3) uint8 array."""
    from PySide6.QtGui import QImage

    image = QImage(str(path)).convertToFormat(QImage.Format.Format_RGB888)
    h, w, stride = image.height(), image.width(), image.bytesPerLine()
    return np.frombuffer(bytes(image.constBits()), dtype=np.uint8).reshape(h, stride)[:, : 3 * w].reshape(h, w, 3)
