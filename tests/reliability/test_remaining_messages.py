"""The messages the audit found without a test of their text (see docs/reliability.md)."""

import numpy as np
import pytest

from smarthand import SmarthandError
from smarthand.analysis import tracking_metrics
from smarthand.analysis.study import SimulationFailedError, run_study
from smarthand.cli.main import main
from smarthand.models import ScenarioError, default_scenario, scenario_from_dict
from smarthand.simulation import scenario_ik_solver
from smarthand.trajectory import cubic_coefficients


def test_metrics_need_two_samples():
    with pytest.raises(SmarthandError, match=r"`t`, `e`, `tau` must hold at least 2 samples .* got \(1,\), \(1, 2\)"):
        tracking_metrics(np.zeros(1), np.zeros((1, 2)), np.zeros((1, 2)))


def test_a_run_that_stops_early_fails_the_study(monkeypatch):
    import smarthand.simulation.compiled as compiled

    real = compiled.simulate_compiled

    def stopped(*args, **kw):
        res = real(*args, **kw)
        return type(res)(**{**res.__dict__, "success": False, "message": "stopped for the test"})

    monkeypatch.setattr(compiled, "simulate_compiled", stopped)
    sc = scenario_from_dict({"simulation": {"tf": 0.5}})
    with pytest.raises(SimulationFailedError, match=r"run pid/thumb stopped before tf: stopped for the test"):
        run_study(sc, fingers=["thumb"], hybrid=False)


def test_ik_solver_refused_for_a_finger_names_the_method():
    with pytest.raises(ScenarioError, match=r"ik\.analytic \(inverse kinematics of finger 'index'\): analytic inverse"):
        scenario_ik_solver(default_scenario(), "index", "analytic")


def test_cubic_time_matrix_singular_in_floating_point():
    with pytest.raises(SmarthandError, match=r"the time matrix T of eq\. 5 is singular in floating point"):
        cubic_coefficients(1e110, [0.0], [0.0], 2e110, [1.0], [0.0])  # t0**3 overflows


def test_failed_anfis_training_writes_nothing(monkeypatch, tmp_path, capsys):
    from smarthand.kinematics.ik import anfis

    monkeypatch.setattr(
        anfis.ANFISIK,
        "training",
        property(lambda self: anfis.TrainingReport(False, "diverged for the test", (1.0,), (1,))),
    )
    out = tmp_path / "m.npz"
    assert main(["train-anfis", "--finger", "thumb", "--out", str(out)]) == 2
    assert "ANFIS training failed: diverged for the test; nothing was written" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_anfis_option_refused_by_the_network(monkeypatch, tmp_path, capsys):
    from smarthand.kinematics.ik import anfis

    def refuse(self, finger, **kw):
        raise TypeError("ANFISIK() got an unexpected keyword argument 'n_train'")

    monkeypatch.setattr(anfis.ANFISIK, "__init__", refuse)
    assert main(["train-anfis", "--finger", "thumb", "--out", str(tmp_path / "m.npz")]) == 2
    assert "smarthand: error: ik.anfis: ANFISIK() got an unexpected keyword argument" in capsys.readouterr().err


def test_a_span_too_short_for_the_cubic_is_refused_naming_tf(tmp_path, capsys):
    # found by the random mutations: tf = 2e-299 s makes eq. 5 singular; the refusal names simulation.tf
    cfg = tmp_path / "tiny.toml"
    cfg.write_text("[simulation]\ntf = 2e-299\n")
    assert main(["simulate", "--finger", "thumb", "--controller", "pid", "--config", str(cfg), "--out", "x.csv"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[-1].startswith("smarthand: error: simulation.tf: the time matrix T of eq. 5 is singular")
