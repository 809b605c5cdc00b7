"""The grasp study: seeded draws, outcomes against the closed form mu * 2 * F_grip >= m g, and the CLI's files.

Oracles: the same seed gives the same cases bit for bit (determinism); a case far on either side of the closed
form's threshold (margin >= 3 or <= 1/3) is held or dropped as it predicts; the success rates are the shares of
the cases; ``smarthand study grasp`` writes its table, summary and figure, the table's rows the study's cases.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from smarthand._validation import SmarthandError
from smarthand.analysis.grasp_study import grasp_study
from smarthand.cli.main import main
from smarthand.models import load_scenario

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering: read when MuJoCo is first imported
pytest.importorskip("mujoco", reason="the contact plant needs MuJoCo: pip install 'smarthand[mujoco]'")


@pytest.fixture(scope="module")
def study():
    return grasp_study(load_scenario(None, preset="paper"), n=4, rng=7, hold_time=0.5)


def test_seeded_and_deterministic(study):
    again = grasp_study(load_scenario(None, preset="paper"), n=4, rng=7, hold_time=0.5)
    assert again.cases == study.cases
    assert [c.controller for c in study.cases] == ["lqr", "pid", "lqr", "pid"]
    rng = np.random.default_rng(7)
    assert study.cases[0].mass == rng.uniform(0.005, 0.2, 4)[0]


def test_outcomes_follow_the_closed_form_far_from_the_threshold(study):
    for c in study.cases:
        if c.friction_margin >= 3:
            assert c.outcome == "held", c
        if c.friction_margin <= 1 / 3:
            assert c.outcome == "dropped", c
    rates = study.success_rates()
    lqr = [c for c in study.cases if c.controller == "lqr"]
    assert rates["lqr"]["held_rate"] == np.mean([c.outcome == "held" for c in lqr])


def test_bad_ranges():
    with pytest.raises(SmarthandError, match=r"`mass` must be a range \(low, high\) with 0 < low <= high"):
        grasp_study(load_scenario(None, preset="paper"), n=1, mass=(0.1, 0.01))


def test_the_command_writes_table_summary_and_figure(tmp_path, capsys):
    out = tmp_path / "sg"
    assert main(["study", "grasp", "--n", "2", "--hold", "0.5", "--seed", "7", "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} >= {"cases.csv", "summary.json", "summary.md", "study_grasp.png"}
    rows = (out / "cases.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith("controller,mass_kg,friction")
    assert "| lqr | 1 | 1 |" in capsys.readouterr().out
