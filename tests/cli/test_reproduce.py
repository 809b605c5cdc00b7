"""``smarthand reproduce``: every figure, run and metric of the paper's study, and what the metrics table says."""

import json

from smarthand.cli.main import main
from smarthand.cli.reproduce import FIGURES


def test_reproduce_writes_everything(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["reproduce", "--out", str(out)]) == 0
    stdout = capsys.readouterr().out
    names = {p.name for p in out.iterdir()}
    assert names == {
        "fig4_workspace.png",
        "fig5_pid_thumb.png",
        "fig6_pid_index.png",
        "fig7_lqr_thumb.png",
        "fig8_lqr_index.png",
        "fig9_anfis_lqr_thumb.png",
        "fig10_anfis_lqr_index.png",
        "metrics.json",
        "metrics.md",
        "runs",
    }
    assert {p.name for p in (out / "runs").iterdir()} == {
        "pid_thumb.csv",
        "pid_index.csv",
        "lqr_thumb.csv",
        "lqr_index.csv",
        "anfis_lqr_thumb.csv",
        "anfis_lqr_index.csv",
    }
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads((out / "metrics.json").read_text())
    assert set(data["runs"]) == {
        "pid/thumb",
        "pid/index",
        "lqr/thumb",
        "lqr/index",
        "anfis+lqr/thumb",
        "anfis+lqr/index",
    }
    # the hybrid (ANFIS desired angles + LQR) run tracks the exact-IK run closely
    assert data["checks"]["hybrid_vs_exact_ik"]["anfis+lqr/index"]["max_abs_q_des_difference_rad"] < 1e-6
    assert len(data["runs"]["lqr/index"]["rms_error_rad"]) == 3
    assert data["smarthand_version"] and data["scenario"]["simulation"]["tf"] == 20.0
    assert data["checks"]["weights"]["index"]["Q"]["definiteness"] == "indefinite"
    assert "| pid/thumb | q1 |" in (out / "metrics.md").read_text()
    assert "| lqr/index | q3 |" in stdout and str(out) in stdout
    # a second run refuses to mix with the first unless --force
    assert main(["reproduce", "--out", str(out)]) == 2
    assert "already exists; pass --force" in capsys.readouterr().err


def test_every_figure_of_the_paper_has_its_file():
    assert FIGURES["pid/thumb"] == "fig5_pid_thumb.png" and FIGURES["anfis+lqr/index"] == "fig10_anfis_lqr_index.png"
    assert len(set(FIGURES.values())) == len(FIGURES) == 6
