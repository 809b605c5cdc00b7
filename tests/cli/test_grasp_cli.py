"""``smarthand grasp``: the paper's pinch in MuJoCo, its record, time series, figure and picture, written whole.

Oracles: the record's own numbers against the time series it was written with (the CSV read back, 17 digits:
bit for bit), the issue's criteria (held, <= 1 mm, the weight balanced to 1 %), the closed form of the friction
limit (mu * 2 * F_grip), PNG signatures, and the command line's contract (one ``smarthand: error:`` line, exit
code 2, nothing written).
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from smarthand.cli.main import main

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen; read when MuJoCo is first imported in the session
pytest.importorskip("mujoco", reason="the contact plant needs MuJoCo: pip install 'smarthand[mujoco]'")

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("grasp") / "out"
    assert main(["grasp", "--out", str(d)]) == 0
    return d


def test_the_default_pinch_holds_and_is_recorded(out, capsys):
    record = json.loads((out / "grasp.json").read_text())
    assert record["held"] is True and record["max_displacement_m"] <= 1e-3
    assert record["weight_balance"] <= 0.01
    assert record["friction_limit_N"] == pytest.approx(1.0 * 2 * 1.0, rel=1e-15)
    assert record["weight_N"] == pytest.approx(0.01 * 9.81, rel=1e-15)
    assert [s["phase"] for s in record["switches"]["thumb"]] == ["approach", "contact"]
    assert record["mujoco"]["cone"] == "elliptic" and record["mujoco"]["impratio"] == 10.0
    assert record["arguments"]["grip_force"] == 1.0 and record["scenario"] is not None
    assert len(record["forces"]["t_s"]) == len(record["forces"]["index_normal_N"]) == 301


def test_the_time_series_matches_the_record(out):
    with open(out / "grasp.csv") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(out / "grasp.csv", delimiter=",", skiprows=1)
    assert data.shape == (3001, len(header))
    col = {name: data[:, i] for i, name in enumerate(header)}
    record = json.loads((out / "grasp.json").read_text())
    assert np.array_equal(col["index_normal"][::10], record["forces"]["index_normal_N"])
    assert col["penetration"].max() == record["peak_penetration_m"]
    assert np.abs(col["index_tau_2"]).max() == record["peak_torques_Nm"]["index"][1]


def test_the_figure_and_the_picture_are_pngs(out):
    assert (out / "grasp.png").read_bytes()[:8] == PNG
    render = out / "grasp_render.png"
    note = json.loads((out / "grasp.json").read_text())["mujoco"].get("render_note")
    if not render.exists():  # e.g. MuJoCo imported earlier in the session without MUJOCO_GL=egl
        assert note, "no picture and no note saying why"
        pytest.skip(f"offscreen rendering unavailable here: {note}")
    assert note is None and render.read_bytes()[:8] == PNG
    gif = (out / "grasp.gif").read_bytes()
    assert gif[:6] == b"GIF89a"
    from PIL import Image

    with Image.open(out / "grasp.gif") as animation:
        assert animation.size == (640, 480) and animation.n_frames > 10  # identical frames are merged


def test_an_unreachable_grasp_is_one_error_line_and_writes_nothing(tmp_path, capsys):
    d = tmp_path / "none"
    assert main(["grasp", "--object", "sphere", "--out", str(d)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("smarthand: error: the tip_pinch of the sphere at")
    assert not d.exists()


def test_a_grasp_without_a_default_object_is_refused(tmp_path, capsys):
    assert main(["grasp", "--grasp", "lateral_pinch", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "hand 'paper' has no default object for a lateral_pinch" in err[0]
    assert not (tmp_path / "x").exists()


def test_a_grasp_the_hand_lacks_fingers_for_is_refused(tmp_path, capsys):
    assert main(["grasp", "--grasp", "tripod", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a tripod needs finger(s) ['middle'], which hand 'paper' lacks" in err[0]
