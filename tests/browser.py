"""A real browser for the report tests: Debian's headless Chromium driven by Playwright.

The tests install Debian's ``chromium`` when it is missing (``apt-get install -y chromium``, as
root) and drive it with Playwright's Python package (a test extra) through its
``executable_path``: Playwright's own browser downloads are never used. Each browser starts
with a fresh user-data folder and without background networking, so a page that tried to
reach the network would show it in :attr:`Page.requests`.

``python -m tests.browser OUT.png`` writes the documentation's screenshot (docs/viewer.png)
by the very code path the tests use.
"""

from __future__ import annotations

import io
import shutil
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1280, "height": 800}


def ensure_chromium() -> str | None:
    """The system Chromium's path, installed with apt-get when missing; None (with the reason
    printed) when it cannot be had."""
    if Path(CHROMIUM).is_file():
        return CHROMIUM
    if shutil.which("apt-get") is None:
        return None
    subprocess.run(["apt-get", "update", "-qq"], check=False, capture_output=True)
    subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], check=False, capture_output=True)
    return CHROMIUM if Path(CHROMIUM).is_file() else None


@dataclass
class Page:
    """An opened report: the Playwright page and what it logged and asked for."""

    page: object
    errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)

    def state(self, expression: str):
        """The value of a JavaScript expression on the page (e.g. over ``window.armrobotReport``)."""
        return self.page.evaluate(expression)

    def scene_png(self) -> bytes:
        """A screenshot of the 3-D view alone (PNG)."""
        return self.page.locator("section#view3d").screenshot()

    def pose(self) -> list:
        """The 3-D view's moving traces' points as drawn now: [[x, y, z] of each trace]."""
        return self.state("(() => { const d = document.getElementById('view3d');"
                          " return d.data.slice(0, window.armrobotReport.state.traces)"
                          ".map((t) => [Array.from(t.x), Array.from(t.y), Array.from(t.z)]); })()")

    def drag_slider_to(self, fraction: float) -> None:
        """Click the time slider at `fraction` of its width, as a user moves it."""
        box = self.page.locator("#slider").bounding_box()
        self.page.mouse.click(box["x"] + fraction * box["width"], box["y"] + box["height"] / 2)
        self.page.wait_for_timeout(300)


@contextmanager
def browser():
    """A headless Chromium (fresh user-data folder) opening pages: yields ``open(path) -> Page``."""
    from playwright.sync_api import sync_playwright

    executable = ensure_chromium()
    if executable is None:
        raise RuntimeError(f"no Chromium at {CHROMIUM} and apt-get could not install it")
    with sync_playwright() as playwright, tempfile.TemporaryDirectory(prefix="armrobot-chromium-") as profile:
        context = playwright.chromium.launch_persistent_context(profile, executable_path=executable, args=ARGS,
                                                                headless=True, viewport=VIEWPORT)
        opened = []

        def open_page(path: str | Path) -> Page:
            page = context.new_page()
            seen = Page(page)
            page.on("console", lambda m: seen.errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: seen.errors.append(str(e)))
            page.on("request", lambda r: seen.requests.append(r.url))
            page.goto(Path(path).resolve().as_uri())
            page.wait_for_function("window.armrobotReport !== undefined && window.armrobotReport.state.run !== null")
            page.wait_for_timeout(500)  # the WebGL scene's first frame
            opened.append(page)
            return seen

        try:
            yield open_page
        finally:
            for page in opened:
                page.close()
            context.close()


def coloured_pixels(png: bytes, saturation: int = 60) -> int:
    """How many pixels of a PNG are clearly coloured (max − min channel ≥ `saturation`): the
    links' colours, not the white background, grey grid or black text."""
    import numpy as np
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    return int(((rgb.max(axis=2) - rgb.min(axis=2)) >= saturation).sum())


def screenshot(report: str | Path, out: str | Path, time: float = 0.45) -> Path:
    """The documentation's screenshot: `report` opened, the cursor at `time` (s), the page as shown."""
    with browser() as open_page:
        page = open_page(report)
        page.state(f"window.armrobotReport.setTime({time})")
        page.page.wait_for_timeout(400)
        page.page.screenshot(path=str(out))
    return Path(out)


if __name__ == "__main__":  # python -m tests.browser docs/viewer.png
    from armrobot import api

    target = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/viewer.png")
    with tempfile.TemporaryDirectory() as folder:
        html = api.view("kinarm-exo+arm", trial=Path(__file__).parents[1] / "data/bundled/cond2_target1_out_rep1.c3d",
                        out=Path(folder) / "v.html")
        print(f"wrote {screenshot(html, target)} ({target.stat().st_size} bytes)")
