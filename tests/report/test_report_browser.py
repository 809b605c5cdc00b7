"""The report in a real browser: headless Chromium opens the file from disk, with the network cut off.

Checked: no console error or warning and no uncaught exception; nothing requested but the file itself; every
figure drawn and holding data; play advances the animation's frame and pause stops it; the time slider shows
the instant it is moved to; a screenshot is not blank. Skips, with the reason, where no browser can be had
(see tests/browser.py).
"""

import time

import pytest

pytest.importorskip("plotly", reason="the report needs Plotly: pip install 'smarthand[report]'")

from browser import PageLog, pixel_spread
from smarthand.report import build_report

LOAD_TIMEOUT_MS = 60_000

#: For each figure: its number of traces, of points in them (as Plotly decoded them, from ``_fullData``: the
#: arrays arrive base64-encoded), and of drawn SVG paths.
FIGURE_STATE = """() => Array.from(document.querySelectorAll('.js-plotly-plot')).map(gd => ({
    id: gd.id,
    traces: gd.data.length,
    points: gd._fullData.reduce((s, tr) => s + ((tr.x && tr.x.length) || (tr.z && tr.z.length) || 0), 0),
    paths: gd.querySelectorAll('path').length,
}))"""


def _open(browser, path, *, width=1400, height=1000):
    page = browser.new_page(viewport={"width": width, "height": height})
    log = PageLog(page)
    page.route("**/*", lambda route: route.continue_() if route.request.url.startswith("file:") else route.abort())
    start = time.perf_counter()
    page.goto(path.as_uri())
    page.wait_for_function("document.body.dataset.ready", timeout=LOAD_TIMEOUT_MS)
    return page, log, time.perf_counter() - start


@pytest.fixture(scope="module")
def paper_html(paper_dir, tmp_path_factory):
    path = tmp_path_factory.mktemp("html") / "report.html"
    report = build_report(paper_dir)
    path.write_text(report.html, encoding="utf-8")
    return path, report


def test_the_paper_report_opens_cleanly_and_draws_every_figure(browser, paper_html):
    path, report = paper_html
    page, log, seconds = _open(browser, path)
    try:
        assert page.evaluate("document.body.dataset.ready") == "true"
        assert log.problems() == []
        assert log.requests == [path.as_uri()]  # nothing else: no CDN, no font, no tracker
        state = {f["id"]: f for f in page.evaluate(FIGURE_STATE)}
        assert set(state) == set(report.figures)
        for fid, f in state.items():
            assert f["traces"] > 0 and f["points"] > 0 and f["paths"] > 0, (fid, f)
        assert seconds < 30
    finally:
        page.close()


def test_play_advances_the_animation_and_pause_stops_it(browser, paper_html):
    path, _ = paper_html
    page, log, _ = _open(browser, path)
    try:
        box = page.locator(".sh-animation")
        assert box.get_attribute("data-frame") == "0"
        page.select_option(".sh-speed", "5")
        page.click(".sh-play")
        page.wait_for_function("+document.querySelector('.sh-animation').dataset.frame >= 5", timeout=10_000)
        page.click(".sh-play")  # pause
        assert box.get_attribute("data-playing") == "false"
        paused = box.get_attribute("data-frame")
        page.wait_for_timeout(400)
        assert box.get_attribute("data-frame") == paused
        # the chains drawn are those of the frame shown: the PID panel's actual thumb moved from frame 0
        x_now = page.evaluate("document.getElementById('fig-animation').data[3].x")
        page.locator(".sh-slider").fill("0")
        assert box.get_attribute("data-frame") == "0"
        page.wait_for_timeout(100)
        x_zero = page.evaluate("document.getElementById('fig-animation').data[3].x")
        assert x_now != x_zero
        page.locator(".sh-slider").fill("100")
        assert page.locator(".sh-time").inner_text() == "t = 10.00 s"
        assert log.problems() == []
    finally:
        page.close()


def test_a_screenshot_is_not_blank(browser, paper_html, tmp_path):
    path, _ = paper_html
    page, log, _ = _open(browser, path)
    try:
        png = page.screenshot()
        assert pixel_spread(png) > 20  # a blank page has ~0
        page.locator("#animation").scroll_into_view_if_needed()
        assert pixel_spread(page.screenshot()) > 20
    finally:
        page.close()


def test_study_reports_open_cleanly(browser, sweep_dir, robustness_dir, tmp_path):
    for directory in (sweep_dir, robustness_dir):
        path = tmp_path / f"{directory.name}.html"
        path.write_text(build_report(directory).html, encoding="utf-8")
        page, log, _ = _open(browser, path)
        try:
            assert page.evaluate("document.body.dataset.ready") == "true" and log.problems() == []
            assert all(f["points"] > 0 and f["paths"] > 0 for f in page.evaluate(FIGURE_STATE))
        finally:
            page.close()


def test_a_spatial_animation_plays_in_3d_scenes(browser, tmp_path):
    from test_report_animation import _spatial_motions

    from smarthand.report.animation import animation_figure
    from smarthand.report.document import _Page

    _, motions = _spatial_motions(T=40)
    page_ = _Page()
    page_.section(
        "animation",
        "3-D",
        page_.animation("fig-animation", animation_figure({"PID": [m for m, _, _ in motions.values()]})),
    )
    path = tmp_path / "spatial.html"
    path.write_text(page_.html("spatial", "five-finger hand", []), encoding="utf-8")
    page, log, _ = _open(browser, path)
    try:
        assert page.evaluate("document.body.dataset.ready") == "true"
        z0 = page.evaluate("document.getElementById('fig-animation').data[3].z")
        page.select_option(".sh-speed", "5")
        page.click(".sh-play")
        page.wait_for_function("+document.querySelector('.sh-animation').dataset.frame >= 5", timeout=10_000)
        assert page.evaluate("document.getElementById('fig-animation').data[3].z") != z0
        assert pixel_spread(page.screenshot()) > 20
        # software WebGL (headless, no GPU) warns about its own speed ("GPU stall due to ReadPixels"): no errors
        assert log.errors_only() == []
    finally:
        page.close()
