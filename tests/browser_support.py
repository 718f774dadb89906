"""Headless Chromium for browser tests: Debian's /usr/bin/chromium driven by Playwright.

Import the fixture into a test module (``from browser_support import chromium``) and mark
the tests ``@pytest.mark.browser``. Without Chromium (or Playwright) the tests are skipped,
except under ``CI=true``, where that is a failure: CI must not pass by skipping them.
Playwright never downloads a browser here.
"""

from __future__ import annotations

import io
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--no-first-run",
]


def _unavailable(reason: str) -> None:
    if os.environ.get("CI") == "true":
        pytest.fail(f"{reason} (CI=true: browser tests must run)", pytrace=False)
    pytest.skip(reason)


def launch_chromium(playwright: Any) -> Any:
    """A Playwright ``Browser`` on Debian's Chromium with software WebGL."""
    return playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)


@pytest.fixture(scope="module")
def chromium() -> Iterator[Any]:
    """A launched headless Chromium (Playwright ``Browser``), one per test module."""
    if not CHROMIUM.exists():
        _unavailable(f"{CHROMIUM} not found (apt-get install -y chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("playwright is not installed (pip install -e '.[test]')")
    with sync_playwright() as pw:
        browser = launch_chromium(pw)
        try:
            yield browser
        finally:
            browser.close()


def png_to_array(png: bytes) -> np.ndarray:
    """(H, W, C) float array in [0, 1] of a PNG image."""
    import matplotlib.image

    return matplotlib.image.imread(io.BytesIO(png), format="png")
