"""``smarthand simulate``: the CSV time series and the record beside it."""

import json

import numpy as np
import pytest

from smarthand.cli.main import main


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


@pytest.mark.parametrize(
    ("controller", "warned"),
    [("lqr", ["LQR weight Q of finger 'index' is indefinite", "Riccati solution P(t) of finger 'index'"])]
    + [("lqr_inf", ["LQR weight Q of finger 'index' is indefinite"]), ("pd", [])],
)
def test_simulate_prints_the_lqr_warnings_reproduce_prints(tmp_path, capsys, controller, warned):
    from smarthand.analysis.study import run_study
    from smarthand.models import load_scenario

    cfg = tmp_path / "short.toml"
    cfg.write_text("[simulation]\ntf = 2.0\n")
    out = tmp_path / "run.csv"
    argv = ["simulate", "--finger", "index", "--controller", controller, "--config", str(cfg), "--out", str(out)]
    assert main(argv) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if line.startswith("smarthand: warning: ")]
    assert len(warnings) == len(warned) and all(
        w.startswith(f"smarthand: warning: {x}") for w, x in zip(warnings, warned)
    )
    record = json.loads((tmp_path / "run.csv.json").read_text())["warnings"]
    assert [f"smarthand: warning: {w}" for w in record] == warnings
    if controller == "lqr":  # the very lines of reproduce's study (one function computes them)
        study = run_study(load_scenario(cfg), controllers=["lqr"], fingers=["index"], hybrid=False)
        assert record == study.warnings


def test_simulate_on_a_warm_cache_loads_neither_sympy_nor_scipy_integrate(tmp_path):
    # Issue 12: what a compiled run does not need is not imported (SymPy, SciPy's integrate and optimize
    # cost about a second of the command's wall time). The first call warms the cache of compiled code.
    import subprocess
    import sys

    assert main(["simulate", "--finger", "index", "--controller", "lqr", "--out", str(tmp_path / "a.csv")]) == 0
    probe = (
        "import sys; from smarthand.cli.main import main; "
        f"code = main(['simulate', '--finger', 'index', '--controller', 'lqr', '--out', {str(tmp_path / 'b.csv')!r}]); "
        "heavy = ('sympy', 'scipy.integrate', 'scipy.optimize', 'scipy.special'); "
        "print(sorted(m for m in heavy if m in sys.modules)); "
        "sys.exit(code)"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"
    assert (tmp_path / "b.csv").read_text() == (tmp_path / "a.csv").read_text()
