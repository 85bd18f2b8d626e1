"""Screenshots of viewer pages in headless Chromium (Debian's ``/usr/bin/chromium``) driven by
Playwright (no browser download: Playwright is pointed at the system Chromium).

Used by the viewer tests and by the script that makes README's pictures.  Needs the ``dev``
extra (playwright) and Debian's chromium (``bash .ci/install`` installs both).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from gough_pin.errors import ViewerError

CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-quic",
    "--no-first-run", "--disable-background-networking", "--disable-component-update",
    "--disable-sync",
]


def chromium_path() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        raise ViewerError("Debian's chromium is not installed: run `bash .ci/install`")
    return path


@dataclass
class Screenshot:
    pixels: np.ndarray  # (H, W, 3) uint8
    errors: list[str]

    def count(self, low: tuple[int, int, int], high: tuple[int, int, int]) -> int:
        lo, hi = np.array(low), np.array(high)
        return int(((self.pixels >= lo) & (self.pixels <= hi)).all(axis=2).sum())


def screenshot(url: str, out: Path, wait_ms: int = 4000) -> Screenshot:
    """Load ``url``, wait for WebGL to render, save a PNG and collect page/console errors."""
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 800, "height": 600})
            page.on("pageerror", lambda error: errors.append(f"pageerror: {error}"))
            page.on("console", lambda message: errors.append(f"console: {message.text}")
                    if message.type == "error" else None)
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)  # the WebGL view exists
            page.wait_for_timeout(wait_ms)  # and has drawn a few frames
            page.screenshot(path=str(out))
        finally:
            browser.close()
    pixels = np.asarray(Image.open(out).convert("RGB"))
    return Screenshot(pixels=pixels, errors=errors)


#: Colour boxes (RGB, inclusive) of the URDF materials under meshcat's lighting.
ORANGE = ((170, 50, 0), (255, 160, 70))
RED = ((140, 0, 0), (255, 60, 60))
