"""The commands on a hand (``--preset five-finger|anatomical``): reproduce, simulate, config show, equations.

Oracles: the paper's outputs (the same CSV layout; the five-finger hand's index is the paper's index), the
preset's file (config show), the hand's finger list (a wrong --finger names them).
"""

import csv
import json
import tomllib

import numpy as np

from smarthand.cli.main import main
from smarthand.models.scenario_files import preset_mapping

FIVE = ["thumb", "index", "middle", "ring", "little"]


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def test_reproduce_five_finger_writes_a_figure_per_controller_the_hand_in_3d_and_every_run(tmp_path, capsys):
    hand, paper = tmp_path / "hand", tmp_path / "paper"
    assert main(["reproduce", "--preset", "five-finger", "--out", str(hand)]) == 0
    stdout = capsys.readouterr().out
    names = {p.name for p in hand.iterdir()} - {".smarthand-output.json"}
    assert names == {
        "fig_pid_hand.png", "fig_lqr_hand.png", "fig_hand_3d.png", "metrics.json", "metrics.md", "report.html", "runs"
    }  # fmt: skip
    assert {p.name for p in (hand / "runs").iterdir()} == {f"{c}_{f}.csv" for c in ("pid", "lqr") for f in FIVE}
    data = json.loads((hand / "metrics.json").read_text())
    assert set(data["runs"]) == {f"{c}/{f}" for c in ("pid", "lqr") for f in FIVE}
    for key, run in data["runs"].items():
        joints = 2 if key.endswith("thumb") else 3
        assert len(run["overshoot_pct"]) == joints
        if key.startswith("pid/"):
            np.testing.assert_allclose(run["overshoot_pct"], 30.2913, atol=1e-3)
    assert data["scenario"]["hand"]["preset"] == "five-finger"
    assert "| pid/little | q3 |" in stdout
    # the index's run is the paper's: same columns, the same numbers to 1e-12 (rad, rad/s, N m; the chain in
    # space rounds differently)
    assert main(["reproduce", "--out", str(paper)]) == 0
    a, b = _rows(hand / "runs" / "lqr_index.csv"), _rows(paper / "runs" / "lqr_index.csv")
    assert a[0] == b[0] and len(a) == len(b)
    np.testing.assert_allclose(np.array(a[1:], float), np.array(b[1:], float), rtol=0, atol=1e-12)


def test_simulate_a_finger_of_the_anatomical_hand(tmp_path):
    out = tmp_path / "ring.csv"
    argv = ["simulate", "--preset", "anatomical", "--finger", "ring", "--controller", "lqr", "--out", str(out)]
    assert main(argv) == 0
    rows = _rows(out)
    assert "q_4" in ",".join(rows[0]) and len(rows) == 2002  # 4 joints; header and 2001 samples


def test_an_unknown_finger_lists_the_hands_fingers(tmp_path, capsys):
    argv = [
        "simulate",
        "--preset",
        "five-finger",
        "--finger",
        "pinky",
        "--controller",
        "pid",
        "--out",
        str(tmp_path / "x"),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pinky" in err[0] and all(f in err[0] for f in FIVE)
    assert not (tmp_path / "x").exists()


def test_config_show_prints_the_presets_file(capsys):
    assert main(["config", "show", "--preset", "anatomical"]) == 0
    assert tomllib.loads(capsys.readouterr().out) == preset_mapping("anatomical")


def test_equations_of_a_spatial_finger_is_one_line(capsys):
    assert main(["equations", "--preset", "five-finger", "--finger", "middle"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "spatial chain" in err[0]
