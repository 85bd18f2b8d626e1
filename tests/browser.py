"""Headless Chromium for the tests that look at a page (viewer scenes, the certificate
report): Debian's ``chromium`` driven by Playwright, with the flags that render WebGL with no
GPU (:data:`gough_pin.viewer.screenshot.CHROMIUM_ARGS`).  A test without either skips."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest


@contextmanager
def chromium() -> Iterator[Any]:
    """A launched Playwright browser, closed on exit; skips the test when Playwright or
    Debian's chromium is missing."""
    pytest.importorskip("playwright")
    from playwright.sync_api import sync_playwright

    from gough_pin.viewer.screenshot import CHROMIUM_ARGS, chromium_path

    if shutil.which("chromium") is None:
        pytest.skip("Debian's chromium is not installed (bash .ci/install)")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


def open_scene(browser: Any, url: str, errors: list[str]) -> Any:
    """An 800 x 600 page of ``url`` once its (meshcat) canvas exists; the page's JavaScript
    errors are appended to ``errors``."""
    page = browser.new_page(viewport={"width": 800, "height": 600})
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(url)
    page.wait_for_selector("canvas", timeout=60_000)
    return page
