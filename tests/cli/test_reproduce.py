"""``smarthand reproduce``: every figure, run and metric of the paper's study, and what the metrics table says."""

import json
import re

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
        "report.html",
        "runs",
        ".smarthand-output.json",  # what smarthand wrote there, for --force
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


# --- what a new user reads on the console --------------------------------------------------------------


def _short(tmp_path, extra=""):
    cfg = tmp_path / "short.toml"
    cfg.write_text("[simulation]\ntf = 2.0\n" + extra)
    return str(cfg)


def test_the_console_gives_each_run_its_own_time_and_the_warnings(tmp_path, capsys, monkeypatch):
    from smarthand.cli import reproduce

    monkeypatch.setattr(reproduce, "compiled_code_cached", lambda: True)
    assert main(["reproduce", "--config", _short(tmp_path), "--out", str(tmp_path / "res")]) == 0
    captured = capsys.readouterr()
    ran = re.findall(r"^  ran (\S+) +\[(\d)/6\] \(\d+ closed-loop evaluations, +([\d.]+) s\)$", captured.out, re.M)
    keys = ["pid/thumb", "lqr/thumb", "pid/index", "lqr/index", "anfis+lqr/thumb", "anfis+lqr/index"]
    assert [k for k, _, _ in ran] == keys
    assert [int(i) for _, i, _ in ran] == [1, 2, 3, 4, 5, 6]
    total = float(re.search(r"^  6 runs in ([\d.]+) s$", captured.out, re.M).group(1))
    per_run = [float(s) for _, _, s in ran]
    assert sum(per_run) <= total + 0.1 * len(per_run)  # each run's own time (printed to 0.1 s), not the running sum
    assert "compiling" not in captured.out  # a warm cache compiles nothing and says nothing
    # the index finger's indefinite Q and the P(t) it gives, both recorded in metrics.json, are both printed
    record = json.loads((tmp_path / "res" / "metrics.json").read_text())["warnings"]
    assert len(record) == 2 and any("P(t)" in w for w in record)
    for w in record:
        assert f"smarthand: warning: {w}" in captured.err.splitlines()
    assert "PID closed form: predicted overshoot 30.2" in captured.out


def test_a_cold_cache_says_once_that_it_compiles(tmp_path, capsys, monkeypatch):
    from smarthand.cli import reproduce

    monkeypatch.setattr(reproduce, "compiled_code_cached", lambda: False)
    cfg = _short(tmp_path, '[controllers]\ncompare = ["pd"]\n[ik]\nhybrid = "none"\n')
    assert main(["reproduce", "--config", cfg, "--out", str(tmp_path / "res")]) == 0
    out = capsys.readouterr().out.splitlines()
    notice = [line for line in out if line.startswith("compiling")]
    assert len(notice) == 1 and "(first run only" in notice[0], out
    assert out.index(notice[0]) < min(i for i, line in enumerate(out) if line.startswith("  ran "))


def test_compiled_code_in_the_cache_is_detected(tmp_path, monkeypatch):
    from smarthand.cli.reproduce import compiled_code_cached

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("SMARTHAND_CACHE_DIR", str(tmp_path / "cache"))
    assert not compiled_code_cached()  # no cache directory at all
    (tmp_path / "cache" / "__pycache__").mkdir(parents=True)
    (tmp_path / "cache" / "smarthand_dyn_n2_0123.py").write_text("")
    (tmp_path / "cache" / "__pycache__" / "unrelated.nbi").write_text("")
    assert not compiled_code_cached()  # generated source, no machine code: the first run compiles
    (tmp_path / "cache" / "__pycache__" / "smarthand_dyn_n2_0123.mass_matrix-12.py311.nbi").write_text("")
    assert compiled_code_cached()


def test_the_pid_closed_form_only_when_the_pid_runs(tmp_path, capsys):
    cfg = _short(tmp_path, '[controllers]\ncompare = ["lqr_inf", "pd"]\n[ik]\nhybrid = "none"\n')
    out = tmp_path / "res"
    assert main(["reproduce", "--config", cfg, "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "PID closed form" not in captured.out and "PID closed-form" not in (out / "metrics.md").read_text()
    assert "ran lqr_inf/index" in captured.out and "ran pd/thumb" in captured.out
    # the infinite-horizon LQR runs the index finger's indefinite Q too: its warning is printed
    assert "smarthand: warning: LQR weight Q of finger 'index' is indefinite" in captured.err
    assert "P(t)" not in captured.err  # no finite-time Riccati solution is used
