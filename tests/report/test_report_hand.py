"""The report of a hand (``smarthand reproduce --preset five-finger``): the whole hand in 3-D, in a real browser.

Oracles: the hand's own kinematics (every animated chain ends at `hand_fingertip_position` of the CSV's joint
angles at the sampled instants, and starts at the finger's mount), the scenario compared by value with the
preset that ran, the size limit of issue 16 (also for the 20-joint anatomical hand), the machine's own paths
(none may appear), and the browser (no console error, play advances the frame index, a non-blank screenshot).
"""

import base64
import json
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("plotly", reason="the report needs Plotly: pip install 'smarthand[report]'")

from test_report_browser import FIGURE_STATE, _open

from browser import pixel_spread
from smarthand.cli.main import main
from smarthand.kinematics.spatial import hand_fingertip_position, hand_link_points
from smarthand.models import load_scenario
from smarthand.report import build_report, read_output_directory
from smarthand.report.animation import frame_indices

MAX_BYTES = 10 * 10**6  # issue 16: a report must be small enough to send
FINGERS = ("thumb", "index", "middle", "ring", "little")


@pytest.fixture(scope="module")
def hand_dir(tmp_path_factory):
    """What ``smarthand reproduce --preset five-finger`` writes (report.html included): 14 joints, PID and LQR."""
    out = tmp_path_factory.mktemp("hand") / "hand"
    assert main(["reproduce", "--preset", "five-finger", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def hand_report(hand_dir):
    return build_report(hand_dir)


def _array(value):
    """A trace coordinate as Plotly's JSON holds it: a list, or a base64 typed array ``{dtype, bdata}``."""
    if isinstance(value, dict):
        return np.frombuffer(base64.b64decode(value["bdata"]), dtype=np.dtype(value["dtype"]))
    return np.asarray(value, dtype=float)


def _animation_json(html):
    match = re.search(r'<script type="application/json" id="fig-animation-json">(.*?)</script>', html, re.S)
    assert match, "the page holds no animation figure"
    return json.loads(match.group(1).replace("<\\/", "</"))


def _pixels_of(png, color, tol=12):
    """How many pixels of a screenshot are within `tol` grey levels of `color` (``"#rrggbb"``) in each channel."""
    from io import BytesIO

    from PIL import Image

    rgb = np.asarray(Image.open(BytesIO(png)).convert("RGB"), dtype=int)
    target = np.array([int(color[i : i + 2], 16) for i in (1, 3, 5)])
    return int(np.all(np.abs(rgb - target) <= tol, axis=-1).sum())


def _csv(path):
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    n = (data.shape[1] - 1) // 5
    return data[:, 0], data[:, 1 : 1 + n], data[:, 1 + n : 1 + 2 * n]  # t, q_des, q


def test_the_scenario_is_rebuilt_with_its_hand(hand_dir):
    out = read_output_directory(hand_dir)
    assert out.scenario_problem is None
    assert out.scenario == load_scenario(None, preset="five-finger")  # scenarios compare by value
    assert out.scenario.hand is not None and out.scenario.hand.finger_names == FINGERS
    assert all(setup.spatial for setup in out.scenario.fingers.values())
    assert [r.n_joints for r in out.runs.values()] == [2, 2, 3, 3, 3, 3, 3, 3, 3, 3]  # pid and lqr of each


#: The colours the animation gives the hand's fingers (thumb and index as in the paper's figure 4, then Plotly's).
FINGER_COLORS = {"thumb": "#e377c2", "index": "#2ca02c", "middle": "#9467bd", "ring": "#8c564b", "little": "#17becf"}


def test_every_chain_ends_at_the_fingertip_of_the_recorded_angles(hand_dir, hand_report):
    hand = load_scenario(None, preset="five-finger").hand
    fig = _animation_json(hand_report.html)
    meta = fig["layout"]["meta"]
    assert meta["redraw"] is True and len(fig["frames"]) == 201
    checked = set()
    for k in meta["animated"]:
        trace = fig["data"][k]
        assert trace["type"] == "scatter3d"
        finger = trace["name"]
        which, panel = re.match(r".* \((desired|actual)\).*<extra>(.*)</extra>", trace["hovertemplate"]).groups()
        controller = {"desired": "pid", "PID": "pid", "finite-time LQR": "lqr"}[panel]
        t, q_des, q = _csv(hand_dir / "runs" / f"{controller}_{finger}.csv")
        idx = frame_indices(t.shape[0], 201)
        np.testing.assert_allclose(meta["times"], t[idx], atol=1e-6)
        angles = (q_des if which == "desired" else q)[idx]
        mount = np.asarray(hand.mount(finger).xyz)
        for i in (0, 37, 100, 163, 200):
            frame = fig["frames"][i]
            assert frame["name"] == str(i)
            data = frame["data"][frame["traces"].index(k)]
            pts = np.stack([_array(data[c]) for c in "xyz"], axis=-1)
            assert pts.shape == (q.shape[1] + 1, 3)
            np.testing.assert_allclose(pts[-1], hand_fingertip_position(hand, finger, angles[i]), atol=6e-7)
            np.testing.assert_allclose(pts[0], mount, atol=6e-7)
        checked.add((panel, finger, which))
    # the desired panel, then per controller the desired ghost and the actual motion, for every finger
    assert len(checked) == len(FINGERS) * 5 and {f for _, f, _ in checked} == set(FINGERS)


def test_each_scene_draws_the_palm_through_the_mounts_to_scale_through_one_camera(hand_report):
    hand = load_scenario(None, preset="five-finger").hand
    fig = _animation_json(hand_report.html)
    mounts = np.array([m.xyz for m in hand.mounts])
    palm = np.concatenate([mounts, mounts[:1]])
    scenes = ["scene", "scene2", "scene3"]
    outlines = [
        tr
        for tr in fig["data"]
        if tr.get("line", {}).get("color") == "#555"
        and np.allclose(np.stack([_array(tr[c]) for c in "xyz"], axis=-1), palm)
    ]
    assert sorted(tr.get("scene", "scene") for tr in outlines) == scenes
    cameras = [fig["layout"][s]["camera"] for s in scenes]
    assert cameras[0]["up"] == {"x": 0.0, "y": 0.0, "z": 1.0} and cameras[1:] == cameras[:2]
    for s in scenes:  # one metre is as long on every axis: the box's aspect follows its ranges
        layout = fig["layout"][s]
        spans = np.array([np.ptp(layout[f"{c}axis"]["range"]) for c in "xyz"])
        ratio = np.array([layout["aspectratio"][c] for c in "xyz"])
        np.testing.assert_allclose(ratio, spans / spans.max(), rtol=1e-9)


def test_reproduce_wrote_the_hand_report_small_and_naming_no_place(hand_dir, hand_report):
    page = hand_report.html
    assert (hand_dir / "report.html").read_text(encoding="utf-8") == page  # reproduce wrote this very page
    assert hand_report.size_bytes <= MAX_BYTES
    assert hand_report.animated and hand_report.figures == (
        "fig-comparison",
        "fig-animation",
        *(f"fig-run-{i}" for i in range(10)),
    )
    assert [n.split(":")[0] for n in hand_report.notes] == ["no workspace figure"]
    places = {str(hand_dir), str(hand_dir.parent), os.getcwd(), str(Path.home()), sys.prefix, sys.base_prefix}
    for place in places:
        assert place not in page, place
    assert not re.search(r"(/tmp/|/home/|/root/|/Users/|[A-Z]:\\\\)", page)
    assert "the 5 fingers of hand &#x27;five-finger&#x27; in 3-D" in page


def test_the_scenario_section_describes_the_hand_that_ran(hand_report):
    hand = load_scenario(None, preset="five-finger").hand
    section = re.search(r'<section id="scenario">(.*?)</section>', hand_report.html, re.S).group(1)
    assert "5 fingers, 14 joints" in section and "(0, 0, -9.81) m/s<sup>2</sup> in the hand frame" in section
    for name in FINGERS:  # the segments drawn are those of the chain: its points at q = 0, one after the other
        n = hand.finger(name).n_joints
        segments = np.linalg.norm(np.diff(hand_link_points(hand, name, np.zeros(n)), axis=0), axis=-1)
        limits = ", ".join(f"[{lo:.4g}, {hi:.4g}]" for lo, hi in np.degrees(hand.finger(name).limits_array))
        row = f"<td>{name}</td><td>{n}</td><td>{', '.join(f'{v:.4g}' for v in segments)}</td>"
        assert row in section and limits in section, name


def test_the_anatomical_hand_report_stays_small(tmp_path_factory):
    out = tmp_path_factory.mktemp("anatomical") / "anatomical"
    assert main(["reproduce", "--preset", "anatomical", "--out", str(out)]) == 0
    report = build_report(out)
    assert sum(r.n_joints for r in read_output_directory(out).runs.values()) == 2 * 20
    assert report.animated and report.size_bytes <= MAX_BYTES
    assert (out / "report.html").stat().st_size == report.size_bytes


@pytest.fixture(scope="module")
def hand_html(hand_report, tmp_path_factory):
    path = tmp_path_factory.mktemp("hand-html") / "report.html"
    path.write_text(hand_report.html, encoding="utf-8")
    return path


def test_the_hand_plays_in_3d_in_a_browser(browser, hand_html, tmp_path):
    page, log, seconds = _open(browser, hand_html)
    try:
        assert page.evaluate("document.body.dataset.ready") == "true"
        for f in page.evaluate(FIGURE_STATE):
            assert f["traces"] > 0 and f["points"] > 0, f
        box = page.locator(".sh-animation")
        assert box.get_attribute("data-frame") == "0"
        k = page.evaluate("document.getElementById('fig-animation').layout.meta.animated.slice(-1)[0]")
        z0 = page.evaluate(f"document.getElementById('fig-animation').data[{k}].z")
        page.select_option(".sh-speed", "1")  # 20 s to the end: still playing when paused below
        page.click(".sh-play")
        page.wait_for_function("+document.querySelector('.sh-animation').dataset.frame >= 5", timeout=20_000)
        assert page.evaluate(f"document.getElementById('fig-animation').data[{k}].z") != z0  # the little finger moved
        page.click(".sh-play")  # pause
        assert box.get_attribute("data-playing") == "false"
        page.locator("#animation").scroll_into_view_if_needed()
        assert pixel_spread(page.screenshot()) > 20  # a blank page has ~0
        # the scenes themselves are drawn (WebGL): every finger's colour is on screen
        shot = page.locator("#fig-animation").screenshot()
        for color in FINGER_COLORS.values():
            assert _pixels_of(shot, color) > 50, color
        # software WebGL (headless, no GPU) warns about its own speed ("GPU stall due to ReadPixels"): no errors
        assert log.errors_only() == []
        assert log.requests == [hand_html.as_uri()]
        assert seconds < 30
    finally:
        page.close()
