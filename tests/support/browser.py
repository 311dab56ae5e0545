"""A page opened in headless Chromium (Debian's package, driven by Playwright), as a reader's
browser shows it: console errors, each image's decoded width, and a screenshot; and a
screenshot compared with a stored one within a tolerance."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import image
from playwright.sync_api import ViewportSize

CHROMIUM = "/usr/bin/chromium"
VIEWPORT: ViewportSize = {"width": 1280, "height": 900}
UPDATE = "FWDS_UPDATE_SCREENSHOTS"
"""Set to 1 to store the screenshots taken as the new references."""
CHANGED = 0.1
"""A pixel differs when a channel moves by more than this (of 1)."""


@dataclass
class Opened:
    """What the browser saw of a page."""

    page: Any
    errors: list[str] = field(default_factory=list)
    """Console errors and uncaught exceptions."""
    requests: list[str] = field(default_factory=list)
    """Every URL the page asked for."""

    def image_widths(self) -> list[int]:
        """Each image's natural width (0: it did not decode)."""
        return list(self.page.evaluate(
            "Array.from(document.images).map(i => i.complete ? i.naturalWidth : 0)"))

    def rows(self, selector: str) -> int:
        return int(self.page.locator(f"{selector} tbody tr").count())

    def misaligned_headings(self) -> list[str]:
        """The table headings not aligned as the first cell of their column is."""
        return list(self.page.evaluate("""
            Array.from(document.querySelectorAll('table')).flatMap(table => {
              const cells = table.querySelectorAll('tbody tr:first-child td');
              return Array.from(table.querySelectorAll('thead th')).filter((th, i) =>
                cells[i] && getComputedStyle(th).textAlign !==
                            getComputedStyle(cells[i]).textAlign).map(th => th.textContent);
            })"""))


@contextmanager
def opened(path: Path) -> Iterator[Opened]:
    """``path`` (an HTML file) loaded in headless Chromium at :data:`VIEWPORT`."""
    from playwright.sync_api import sync_playwright

    if shutil.which(CHROMIUM) is None:
        msg = f"no {CHROMIUM}: make setup installs Debian's chromium (as root)"
        raise AssertionError(msg)
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, headless=True)
        try:
            page = browser.new_page(viewport=VIEWPORT)
            seen = Opened(page)
            page.on("console", lambda m: seen.errors.append(m.text) if m.type == "error"
                    else None)
            page.on("pageerror", lambda e: seen.errors.append(str(e)))
            page.on("request", lambda r: seen.requests.append(r.url))
            page.goto(path.as_uri(), wait_until="load")
            yield seen
        finally:
            browser.close()


def differing_share(taken: Path, stored: Path) -> float:
    """The share of pixels that differ between two screenshots of one size (1.0 if the sizes
    differ)."""
    a, b = image.imread(taken), image.imread(stored)
    if a.shape != b.shape:
        return 1.0
    return float(np.mean(np.max(np.abs(a - b), axis=-1) > CHANGED))


def compared(page: Any, name: str, folder: Path) -> float:
    """A screenshot of ``page``'s first screen against the stored ``name``: the share of its
    pixels that differ (with ``FWDS_UPDATE_SCREENSHOTS=1``, stored anew first)."""
    taken = folder / f"{name}.png"
    page.screenshot(path=str(taken))
    stored = Path(__file__).parent / "screenshots" / f"{name}.png"
    if os.environ.get(UPDATE) == "1" or not stored.exists():
        if os.environ.get(UPDATE) != "1":
            msg = f"no stored screenshot {stored}: run with {UPDATE}=1 to store one"
            raise AssertionError(msg)
        shutil.copyfile(taken, stored)
    return differing_share(taken, stored)
