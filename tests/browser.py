"""A headless Chromium for the tests that open pages (``from browser import ...``): the report, the docs site.

The browser is Debian's ``chromium`` (``apt-get install chromium``; ``SMARTHAND_CHROMIUM`` names another
executable), driven by Playwright's Python package with ``executable_path`` — Playwright's own browser
downloads are never used. Without Playwright or a browser the tests skip, saying which is missing.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

#: Chromium's options: headless, and nothing that reaches the network on its own.
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def chromium_executable() -> str | None:
    """The Chromium to drive: ``SMARTHAND_CHROMIUM``, else ``chromium`` or ``chromium-browser`` on the PATH."""
    named = os.environ.get("SMARTHAND_CHROMIUM")
    if named:
        return named if Path(named).is_file() else None
    return shutil.which("chromium") or shutil.which("chromium-browser")


#: The one Playwright and browser of the test session, however many modules register the fixture.
_SHARED: dict = {}


def _close() -> None:
    browser, playwright = _SHARED.pop("browser", None), _SHARED.pop("playwright", None)
    if browser is not None:
        browser.close()
    if playwright is not None:
        playwright.stop()


@pytest.fixture(scope="session")
def browser(request):
    """A launched headless Chromium (Playwright's `Browser`), shared by the session; skips if none can be had.

    Modules register this fixture by importing it (``from browser import browser``); they all get the same
    browser, started once (Playwright's synchronous API allows one running instance) and closed when the
    session ends.
    """
    sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed: pip install playwright")
    exe = chromium_executable()
    if exe is None:
        pytest.skip("no Chromium found (apt-get install chromium, or set SMARTHAND_CHROMIUM)")
    if "browser" not in _SHARED:
        playwright = sync_api.sync_playwright().start()
        try:
            _SHARED["browser"] = playwright.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        except Exception as exc:  # a browser that cannot start here is a reason to skip, not a failure
            playwright.stop()
            pytest.skip(f"Chromium {exe} could not be launched: {str(exc).splitlines()[0]}")
        _SHARED["playwright"] = playwright
        request.addfinalizer(_close)  # at the end of the session (the fixture is session-scoped)
    return _SHARED["browser"]


class PageLog:
    """What a page did: console messages by type, uncaught errors, and every request it made."""

    def __init__(self, page) -> None:
        self.console: list[tuple[str, str]] = []
        self.errors: list[str] = []
        self.requests: list[str] = []
        page.on("console", lambda m: self.console.append((m.type, m.text)))
        page.on("pageerror", lambda e: self.errors.append(str(e)))
        page.on("request", lambda r: self.requests.append(r.url))

    def errors_only(self) -> list[str]:
        """Console errors and uncaught exceptions (warnings left out)."""
        return [f"{t}: {m}" for t, m in self.console if t == "error"] + self.errors

    def problems(self) -> list[str]:
        """Console errors and warnings, and uncaught exceptions."""
        return [f"{t}: {m}" for t, m in self.console if t in ("error", "warning")] + self.errors


def pixel_spread(png: bytes) -> float:
    """Standard deviation of a screenshot's grey levels (0-255): near 0 for a blank page."""
    from io import BytesIO

    from PIL import Image

    img = np.asarray(Image.open(BytesIO(png)).convert("L"), dtype=float)
    return float(img.std())
