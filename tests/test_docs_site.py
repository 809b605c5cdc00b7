"""The documentation site: Sphinx builds docs/ (the MyST pages and the numpydoc API reference) with warnings as
errors, every page is in it, every internal link resolves, and the API page of `simulate_compiled` renders in
headless Chromium.

Oracles: Sphinx's own warnings (none allowed), the docs/*.md files on disk (each must become a page), the
built files and their element ids (each internal ``href`` names an existing file and anchor), and the browser.
Skips, with the reason, without Sphinx, MyST or numpydoc (``pip install 'smarthand[docs]'``), and the browser
part without Playwright or Chromium (see tests/browser.py).
"""

from __future__ import annotations

import subprocess
import sys
import time
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

from browser import PageLog
from browser import browser as _browser

browser = _browser  # the shared fixture, registered in this module

DOCS = Path(__file__).resolve().parent.parent / "docs"

for _module in ("sphinx", "myst_parser", "numpydoc"):
    pytest.importorskip(_module, reason=f"the docs site needs {_module}: pip install 'smarthand[docs]'")


class _Links(HTMLParser):
    """Every ``href`` and every ``id`` of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.hrefs: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "a" and a.get("href"):
            self.hrefs.append(a["href"])


def _parse(path: Path) -> _Links:
    p = _Links()
    p.feed(path.read_text(encoding="utf-8"))
    return p


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site, built once with ``-W`` (warnings are errors) into a temporary directory."""
    out = tmp_path_factory.mktemp("site") / "html"
    before = sorted(p.relative_to(DOCS) for p in DOCS.rglob("*"))
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q", str(DOCS), str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    seconds = time.perf_counter() - start
    assert proc.returncode == 0, proc.stderr
    assert "WARNING" not in proc.stderr and "ERROR" not in proc.stderr, proc.stderr
    new = set(p.relative_to(DOCS) for p in DOCS.rglob("*")) - set(before)
    generated = [p for p in new if p.suffix in (".rst", ".doctree", ".pickle") or p.parts[0] in ("_build", "generated")]
    assert not generated  # the build writes nothing into docs/
    return out, seconds


def test_every_page_of_docs_is_in_the_site(site):
    out, _ = site
    pages = sorted(p.stem for p in DOCS.glob("*.md"))
    assert {"architecture", "theory", "index"} <= set(pages)
    for stem in pages:
        assert (out / f"{stem}.html").is_file(), stem
    index = _parse(out / "index.html")
    linked = {urlsplit(h).path for h in index.hrefs}
    assert {f"{stem}.html" for stem in pages if stem != "index"} <= linked


def test_the_api_reference_documents_simulate_compiled_from_its_docstring(site):
    out, _ = site
    page = out / "api" / "simulation.html"
    text = page.read_text(encoding="utf-8")
    assert 'id="smarthand.simulation.simulate_compiled"' in text
    # numpydoc rendered the sections, with the shapes and units of the docstring
    import smarthand.simulation

    doc = smarthand.simulation.simulate_compiled.__doc__
    assert "Parameters" in text and "Returns" in text and "Examples" in text
    first = doc.strip().splitlines()[0].strip().rstrip(".")
    assert first.split("`")[0][:30] in text


def test_every_internal_link_resolves(site):
    out, _ = site
    pages = sorted(p.resolve() for p in out.rglob("*.html"))
    ids = {p: _parse(p).ids for p in pages}
    broken = []
    for page in pages:
        for href in _parse(page).hrefs:
            parts = urlsplit(href)
            if parts.scheme or parts.netloc or href.startswith("mailto:"):
                continue  # external: not this test's business
            target = (page.parent / unquote(parts.path)).resolve() if parts.path else page
            if not target.exists():
                broken.append(f"{page.relative_to(out.resolve())}: {href} (no file)")
            elif parts.fragment and target.suffix == ".html":
                if unquote(parts.fragment) not in (ids[target] if target in ids else _parse(target).ids):
                    broken.append(f"{page.relative_to(out.resolve())}: {href} (no anchor)")
    assert not broken, broken[:20]


def test_the_api_page_renders_in_a_browser(site, browser):
    out, _ = site
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    log = PageLog(page)
    page.route("**/*", lambda route: route.continue_() if route.request.url.startswith("file:") else route.abort())
    try:
        page.goto((out / "api" / "simulation.html").as_uri() + "#smarthand.simulation.simulate_compiled")
        entry = page.locator('[id="smarthand.simulation.simulate_compiled"]')
        assert entry.is_visible()
        body = entry.locator("xpath=..").inner_text()
        assert "simulate_compiled" in body and "Parameters" in body
        assert log.problems() == []
        # an internal link followed in the browser lands on its page
        page.goto((out / "index.html").as_uri())
        page.click("a[href='architecture.html']")
        page.wait_for_load_state()
        assert page.url.endswith("architecture.html") and "Architecture" in page.title()
        assert log.problems() == []
    finally:
        page.close()
