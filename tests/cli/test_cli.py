"""The command line: outputs of every command, and clean refusals of bad input."""

import json
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from smarthand.cli.main import main
from smarthand.models import default_scenario_text

BAD_CONFIGS = {
    "negative mass": (
        "[fingers.thumb]\nmasses = [-0.043, 0.031]\n",
        r"fingers\.thumb\.masses\[0\]: must be > 0, got -0\.043",
    ),
    "unknown key": ("[simulation]\ntff = 3.0\n", r"simulation\.tff: unknown key; did you mean 'tf'\?"),
    "tf <= t0": ("[simulation]\ntf = 0.0\n", r"simulation\.tf: must be greater than simulation\.t0 = 0\.0, got 0\.0"),
    "unreachable target": (
        "[fingers.index.trajectory]\nend = [0.2, 0.0]\n",
        r"fingers\.index\.trajectory\.end: target \[0\.2, 0\.0\] m is outside the joint-limited",
    ),
    "not TOML": ("[simulation\n", r"is not valid TOML"),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_is_refused_cleanly(tmp_path, capsys, case):
    text, match = BAD_CONFIGS[case]
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    out = tmp_path / "out"
    code = main(["reproduce", "--config", str(cfg), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("smarthand: error: ")
    assert __import__("re").search(match, lines[0]), lines[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad.toml"]  # no partial output left beside it


def test_bad_config_no_traceback_in_subprocess(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[fingers.thumb]\nmasses = [-1.0, 0.031]\n")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "smarthand",
            "simulate",
            "--finger",
            "thumb",
            "--controller",
            "pid",
            "--config",
            str(cfg),
            "--out",
            str(tmp_path / "x.csv"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == "smarthand: error: fingers.thumb.masses[0]: must be > 0, got -1.0"
    assert not (tmp_path / "x.csv").exists()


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


def test_simulate_csv(tmp_path, capsys):
    cfg = tmp_path / "short.toml"
    cfg.write_text("[simulation]\ntf = 2.0\n")
    out = tmp_path / "run.csv"
    assert (
        main(
            [
                "simulate",
                "--finger",
                "index",
                "--controller",
                "lqr",
                "--config",
                str(cfg),
                "--dt-out",
                "0.1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    header, *rows = out.read_text().splitlines()
    cols = header.split(",")
    assert cols == ["t"] + [f"{k}_{j}" for k in ("q_des", "q", "dq", "e", "tau") for j in (1, 2, 3)]
    data = np.array([[float(v) for v in r.split(",")] for r in rows])
    np.testing.assert_allclose(data[:, 0], np.arange(21) * 0.1, atol=1e-12)
    np.testing.assert_array_equal(data[:, 10:13], data[:, 1:4] - data[:, 4:7])  # e = q_des - q, bit for bit
    meta = json.loads((tmp_path / "run.csv.json").read_text())  # what produced it, beside it
    assert meta["success"] and meta["smarthand_version"] and meta["scenario"]["simulation"]["tf"] == 2.0
    assert meta["arguments"]["controller"] == "lqr" and set(meta["dependencies"]) >= {"numpy", "scipy"}
    assert len(meta["metrics"]["rms_error_rad"]) == 3


def test_simulate_bad_dt_out(tmp_path, capsys):
    code = main(
        ["simulate", "--finger", "thumb", "--controller", "pid", "--dt-out", "-1", "--out", str(tmp_path / "x.csv")]
    )
    assert code == 2
    assert "--dt-out must be in (0, 20] s, got -1.0" in capsys.readouterr().err


def test_equations_text_and_latex(capsys):
    assert main(["equations", "--finger", "thumb"]) == 0
    text = capsys.readouterr().out
    assert "M11 = I1 + I2 + m1*r1**2 + m2*(L1**2 + 2*L1*r2*cos(q2) + r2**2)" in text
    assert "G2 = g*m2*r2*cos(q1 + q2)" in text
    assert main(["equations", "--finger", "index", "--format", "latex"]) == 0
    latex = capsys.readouterr().out
    assert r"\begin{align}" in latex and "M_{33}" in latex


def test_config_show_is_the_default(capsys):
    assert main(["config", "show"]) == 0
    assert tomllib.loads(capsys.readouterr().out) == tomllib.loads(default_scenario_text())
