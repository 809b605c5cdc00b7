"""The report of a grasp (``smarthand grasp``): forces, displacement, joint errors, the object in motion.

Oracles: the grasp's own files (the page's force, displacement and error curves are ``grasp.csv``'s columns at
the displayed samples; the headline is ``grasp.json``'s ``held`` and displacement; the phase marks are its
switches), forward kinematics of the CSV's joint angles and the object's recorded centre (the animation), the
size limit of issue 16, the machine's own paths (none may appear), the command line (``smarthand report DIR
--force`` rebuilds the same bytes) and the browser (no console error, every plot holds data, play advances the
frame index, a non-blank screenshot).
"""

import json
import os
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen; read when MuJoCo is first imported in the session
pytest.importorskip("plotly", reason="the report needs Plotly: pip install 'smarthand[report]'")
pytest.importorskip("mujoco", reason="the contact plant needs MuJoCo: pip install 'smarthand[mujoco]'")

from test_report_browser import FIGURE_STATE, _open
from test_report_hand import MAX_BYTES, _animation_json, _array

from browser import pixel_spread
from smarthand.cli.main import main
from smarthand.kinematics.forward import link_points
from smarthand.models import load_scenario
from smarthand.report import build_report, read_output_directory
from smarthand.report.animation import frame_indices
from smarthand.report.figures import MAX_POINTS, display_indices


@pytest.fixture(scope="module")
def grasp_dir(tmp_path_factory):
    """What ``smarthand grasp`` writes for the paper's pinch (report.html included), over 1.5 s."""
    out = tmp_path_factory.mktemp("grasp") / "pinch"
    assert main(["grasp", "--out", str(out), "--duration", "1.5"]) == 0
    return out


@pytest.fixture(scope="module")
def grasp_report(grasp_dir):
    return build_report(grasp_dir)


@pytest.fixture(scope="module")
def csv_columns(grasp_dir):
    with open(grasp_dir / "grasp.csv") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(grasp_dir / "grasp.csv", delimiter=",", skiprows=1)
    return {name: data[:, i] for i, name in enumerate(header)}


@pytest.fixture(scope="module")
def record(grasp_dir):
    return json.loads((grasp_dir / "grasp.json").read_text())


def _figure_json(html, fig_id):
    match = re.search(rf'<script type="application/json" id="{fig_id}-json">(.*?)</script>', html, re.S)
    assert match, fig_id
    return json.loads(match.group(1).replace("<\\/", "</"))


def _trace(fig, name):
    (trace,) = [tr for tr in fig["data"] if tr.get("name") == name]
    return _array(trace["x"]), _array(trace["y"])


def test_the_directory_is_read_as_a_grasp(grasp_dir, csv_columns):
    out = read_output_directory(grasp_dir)
    assert out.kind == "grasp" and out.runs == {} and out.scenario_problem is None
    assert out.scenario == load_scenario(None, preset="paper")
    g = out.grasp
    assert g.fingers == ("thumb", "index")
    assert [q.shape[1] for q in g.q] == [2, 3] and g.t.shape == (1501,)
    assert np.array_equal(g.normal_force[1], csv_columns["index_normal"])
    assert np.array_equal(g.q_des[0][:, 1], csv_columns["thumb_q_des_2"])
    assert np.array_equal(g.tau[1][:, 2], csv_columns["index_tau_3"])


def test_the_force_curves_are_the_csvs_at_the_displayed_samples(grasp_report, csv_columns, record):
    fig = _figure_json(grasp_report.html, "fig-grasp")
    t = csv_columns["t"]
    idx = display_indices(t.shape[0], MAX_POINTS)
    assert idx.shape[0] <= MAX_POINTS + 1 and idx[-1] == t.shape[0] - 1
    for finger in ("thumb", "index"):
        for what in ("normal", "friction"):
            x, y = _trace(fig, f"{finger} {what}")
            np.testing.assert_array_equal(x, t[idx].astype(np.float32))
            np.testing.assert_array_equal(y, csv_columns[f"{finger}_{what}"][idx].astype(np.float32))
    # the displacement from the position at the release: its largest value in the hold window is the record's
    pos = np.stack([csv_columns[f"object_{c}"] for c in "xyz"], axis=1)
    k = int(np.searchsorted(t, record["release_time_s"] - 1e-12))
    _, y = _trace(fig, "displacement")
    disp = 1e3 * np.linalg.norm(pos - pos[k], axis=1)
    np.testing.assert_allclose(y, disp[idx], rtol=1e-6, atol=1e-9)
    assert disp[k:].max() == pytest.approx(1e3 * record["max_displacement_m"], rel=1e-12)
    _, y = _trace(fig, "index e3")  # joint errors in degrees
    np.testing.assert_allclose(y, np.degrees(csv_columns["index_q_des_3"] - csv_columns["index_q_3"])[idx], rtol=1e-6)


def test_the_phases_are_marked_where_the_record_says(grasp_report, record):
    fig = _figure_json(grasp_report.html, "fig-grasp")
    lines = {round(s["x0"], 9) for s in fig["layout"]["shapes"] if s["type"] == "line"}
    contacts = {round(s["t_s"], 9) for sw in record["switches"].values() for s in sw if s["phase"] == "contact"}
    assert lines == contacts | {record["release_time_s"]}
    approach = [s for s in fig["layout"]["shapes"] if s["type"] == "rect"]
    assert len(approach) == 3 and all(s["x0"] == 0 and s["x1"] == min(contacts) for s in approach)  # every row
    labels = [a["text"] for a in fig["layout"]["annotations"]]
    assert {"approach", "contact", "support removed"} <= set(labels)


def test_the_headline_is_the_records(grasp_report, record):
    glance = re.search(r'<section id="glance">(.*?)</section>', grasp_report.html, re.S).group(1)
    assert record["held"] is True
    assert "<b>The square is held</b>" in glance
    assert f"<b>{1e3 * record['max_displacement_m']:.3g} mm</b>" in glance
    each = ", ".join(f"{f} {v:.4g}" for f, v in record["grip_forces_N"].items())
    assert f"Grip set-points <b>{each} N</b>: the friction limit" in glance
    assert f"<b>{record['weight_balance']:.3g}</b>" in glance


def test_a_dropped_object_is_headlined_as_not_held(grasp_dir, tmp_path):
    d = tmp_path / "dropped"
    shutil.copytree(grasp_dir, d)
    rec = json.loads((d / "grasp.json").read_text())
    (d / "grasp.json").write_text(json.dumps({**rec, "held": False, "max_displacement_m": 0.0123}))
    page = build_report(d).html
    assert '<li class="bad"><b>The square is NOT held</b>: it moved <b>12.3 mm</b>' in page


def test_the_animation_draws_the_recorded_fingers_object_and_forces(grasp_report, csv_columns, record):
    sc = load_scenario(None, preset="paper")
    fig = _animation_json(grasp_report.html)
    meta, t = fig["layout"]["meta"], csv_columns["t"]
    idx = frame_indices(t.shape[0], 201)
    np.testing.assert_allclose(meta["times"], t[idx], atol=1e-6)
    assert len(fig["frames"]) == 201 and meta["redraw"] is False
    names = [fig["data"][k]["name"] for k in meta["animated"]]
    assert names == ["thumb", "index", "thumb", "thumb", "index", "index", "object", "object", "normal forces",
                     "net contact force"]  # fmt: skip
    obj_k, arrows_k = meta["animated"][7], meta["animated"][8]  # the actual panel's
    size = sc.object_side
    for i in (0, 60, 150, 200):
        frame = fig["frames"][i]
        data = {k: d for k, d in zip(frame["traces"], frame["data"])}
        tips = []
        for k, finger in ((meta["animated"][3], "thumb"), (meta["animated"][5], "index")):  # actual chains
            n = 2 if finger == "thumb" else 3
            q = np.stack([csv_columns[f"{finger}_q_{j + 1}"] for j in range(n)], axis=1)[idx[i]]
            pts = np.stack([_array(data[k]["x"]), _array(data[k]["y"])], axis=-1)
            np.testing.assert_allclose(pts, link_points(sc.fingers[finger].finger, q), atol=6e-7)
            tips.append(pts[-1])
        # the object: the scenario's square about its recorded centre (world x, z: the fingers' plane x, y)
        centre = np.array([csv_columns["object_x"][idx[i]], csv_columns["object_z"][idx[i]]])
        square = np.stack([_array(data[obj_k]["x"]), _array(data[obj_k]["y"])], axis=-1)
        np.testing.assert_allclose(square.mean(0) * 5 / 4 - square[0] / 4, centre, atol=1e-6)  # 5 vertices, closed
        np.testing.assert_allclose(np.ptp(square, axis=0), [size, size], atol=2e-6)
        # each normal force is an arrow ending at its fingertip, along x, as long as the force says
        x, y = (np.array([np.nan if v is None else v for v in data[arrows_k][c]], dtype=float) for c in "xy")
        normals = [csv_columns["thumb_normal"][idx[i]], csv_columns["index_normal"][idx[i]]]
        peak = max(csv_columns["thumb_normal"].max(), csv_columns["index_normal"].max())
        for j, (tip, force) in enumerate(zip(tips, normals)):
            seg = slice(7 * j, 7 * j + 7)
            if force == 0:
                assert np.isnan(x[seg]).all()
                continue
            tail, head = np.array([x[seg][0], y[seg][0]]), np.array([x[seg][1], y[seg][1]])
            np.testing.assert_allclose(head, tip, atol=2e-6)
            np.testing.assert_allclose(abs(head[0] - tail[0]), size * force / peak, atol=2e-6)
            assert tail[1] == pytest.approx(head[1], abs=2e-6)
            assert np.sign(head[0] - tail[0]) == np.sign(centre[0] - tip[0])  # pressing toward the object


def test_grasp_wrote_the_report_small_and_naming_no_place(grasp_dir, grasp_report):
    page = grasp_report.html
    assert (grasp_dir / "report.html").read_text(encoding="utf-8") == page  # grasp wrote this very page
    marker = json.loads((grasp_dir / ".smarthand-output.json").read_text())
    assert marker["files"]["report.html"] == grasp_report.size_bytes
    assert grasp_report.size_bytes <= MAX_BYTES
    assert grasp_report.figures == ("fig-grasp", "fig-animation") and grasp_report.notes == ()
    places = {str(grasp_dir), str(grasp_dir.parent), os.getcwd(), str(Path.home()), sys.prefix, sys.base_prefix}
    for place in places:
        assert place not in page, place
    assert not re.search(r"(/tmp/|/home/|/root/|/Users/|[A-Z]:\\\\)", page)
    for section in ("glance", "animation", "metrics", "checks", "scenario", "provenance"):
        assert f'<section id="{section}">' in page, section
    assert "<title>smarthand report: pinch</title>" in page


def test_report_force_rebuilds_the_same_bytes(grasp_dir, tmp_path, capsys):
    d = tmp_path / "pinch"
    shutil.copytree(grasp_dir, d)
    written = (d / "report.html").read_bytes()
    assert main(["report", str(d), "--force"]) == 0
    assert (d / "report.html").read_bytes() == written
    assert f"wrote {d / 'report.html'}" in capsys.readouterr().out


def test_a_grasp_without_its_csv_is_named(grasp_dir, tmp_path, capsys):
    d = tmp_path / "pinch"
    shutil.copytree(grasp_dir, d)
    (d / "grasp.csv").unlink()
    assert main(["report", str(d), "--force"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "expected the grasp's time series in grasp.csv, which is missing" in err


@pytest.fixture(scope="module")
def grasp_html(grasp_report, tmp_path_factory):
    path = tmp_path_factory.mktemp("grasp-html") / "report.html"
    path.write_text(grasp_report.html, encoding="utf-8")
    return path


def test_the_grasp_report_plays_in_a_browser(browser, grasp_html):
    page, log, seconds = _open(browser, grasp_html)
    try:
        assert page.evaluate("document.body.dataset.ready") == "true"
        state = page.evaluate(FIGURE_STATE)
        assert {f["id"] for f in state} == {"fig-grasp", "fig-animation"}
        for f in state:
            assert f["traces"] > 0 and f["points"] > 0 and f["paths"] > 0, f
        box = page.locator(".sh-animation")
        assert box.get_attribute("data-frame") == "0"
        k = page.evaluate("document.getElementById('fig-animation').layout.meta.animated[8]")  # the normal forces
        x0 = page.evaluate(f"document.getElementById('fig-animation').data[{k}].x")
        assert all(v is None for v in x0)  # no contact yet
        page.select_option(".sh-speed", "0.25")  # 1.5 s of grasp in 6 s: still playing when paused below
        page.click(".sh-play")
        page.wait_for_function("+document.querySelector('.sh-animation').dataset.frame >= 5", timeout=10_000)
        page.click(".sh-play")  # pause
        assert box.get_attribute("data-playing") == "false"
        page.locator(".sh-slider").fill("150")
        assert page.locator(".sh-time").inner_text() == "t = 1.13 s"
        page.wait_for_timeout(100)
        x = page.evaluate(f"document.getElementById('fig-animation').data[{k}].x")
        assert any(v is not None for v in x)  # the fingers press on the object
        assert pixel_spread(page.screenshot()) > 20  # a blank page has ~0
        page.locator("#animation").scroll_into_view_if_needed()
        assert pixel_spread(page.locator("#fig-animation").screenshot()) > 20
        assert log.problems() == []
        assert log.requests == [grasp_html.as_uri()]
        assert seconds < 30
    finally:
        page.close()
