"""The GA-tuned PID against the closed-form integral of the squared error of the linear error dynamics."""

import numpy as np
import pytest
from scipy.optimize import minimize

from oracles import pid_ise
from smarthand.analysis import tuning
from smarthand.analysis.tuning import integral_squared_error, tune_pid
from smarthand.models.scenario import scenario_from_dict
from smarthand.simulation import scenario_reference, simulate_compiled

COST_RTOL = 2e-3  # RK4 at 1 ms and the trapezoid over 10 ms output samples, against the exact integral


@pytest.fixture(scope="module")
def short():
    return scenario_from_dict(
        {"simulation": {"tf": 4.0}, "controllers": {"pid_ga": {"popsize": 8, "maxiter": 25, "seed": 3}}}
    )


def initial_error(scenario, finger):
    q_d0 = scenario_reference(scenario, finger)(np.array([scenario.t0]))[0][0]
    return q_d0 - np.array(scenario.fingers[finger].initial_q)


def test_simulated_cost_is_the_closed_form_integral(short):
    # e(t) = e(0) eps(t) on a perfect model, whatever the motion: the cost has a closed form
    for gains in ((100.0, 100.0, 100.0), (400.0, 2.0, 20.0)):
        sc = scenario_from_dict(
            {"simulation": {"tf": 4.0}, "controllers": {"pid": dict(zip(("kp", "ki", "kd"), gains))}}
        )
        res = simulate_compiled(sc, "index", "pid")
        from smarthand.analysis import tracking_metrics

        rms = np.array(tracking_metrics(res.t, res.e, res.tau).rms_error_rad)
        J = integral_squared_error(rms, 4.0)
        assert J == pytest.approx(pid_ise(gains, initial_error(sc, "index"), 4.0), rel=COST_RTOL)


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_ga_finds_the_closed_form_optimum_within_its_bounds(short, finger):
    result = tune_pid(short, finger)
    e0 = initial_error(short, finger)
    g = result.gains
    assert result.cost == pytest.approx(pid_ise((g.kp, g.ki, g.kd), e0, 4.0), rel=COST_RTOL)
    # the best of the closed form over the same log-box, from several starts
    lo = np.log10([b[0] for b in (short.pid_ga.kp, short.pid_ga.ki, short.pid_ga.kd)])
    hi = np.log10([b[1] for b in (short.pid_ga.kp, short.pid_ga.ki, short.pid_ga.kd)])
    best = min(
        minimize(lambda x: pid_ise(10.0**x, e0, 4.0), x0, bounds=list(zip(lo, hi)), method="L-BFGS-B").fun
        for x0 in np.random.default_rng(0).uniform(lo, hi, size=(12, 3))
    )
    assert result.cost <= best * 1.02  # the GA gets within 2 % of the optimum
    paper = pid_ise((100.0, 100.0, 100.0), e0, 4.0)
    assert result.cost < 0.5 * paper  # and far better than the paper's gains


def test_tuning_is_seeded_and_memoised(short):
    a = tune_pid(short, "thumb")
    assert tune_pid(short, "thumb") is a  # memoised
    tuning._MEMO.clear()
    b = tune_pid(short, "thumb")
    assert b == a  # same seed, same search, same gains
    other = scenario_from_dict(
        {"simulation": {"tf": 4.0}, "controllers": {"pid_ga": {"popsize": 8, "maxiter": 25, "seed": 4}}}
    )
    assert tune_pid(other, "thumb").gains != a.gains


def test_ga_tuned_controller_uses_the_tuned_gains_on_both_routes(short):
    from smarthand.control import make_controller
    from smarthand.simulation import simulate_scenario

    g = tune_pid(short, "thumb").gains
    ctrl = make_controller("pid_ga", short, "thumb")
    assert (ctrl.outer.kp, ctrl.outer.ki, ctrl.outer.kd) == (g.kp, g.ki, g.kd)
    a = simulate_scenario(short, "thumb", "pid_ga")
    b = simulate_compiled(short, "thumb", "pid_ga")
    np.testing.assert_allclose(b.q, a.q, atol=1e-6)


def test_a_batch_of_ga_tuned_runs_tunes_inside_the_batch():
    # the pid_ga factory runs batches of its own from inside a batch (a reentrant lock, no deadlock)
    from smarthand.simulation.compiled import BatchRun, simulate_batch

    sc = scenario_from_dict({"simulation": {"tf": 1.0}, "controllers": {"pid_ga": {"popsize": 3, "maxiter": 3}}})
    batch = simulate_batch([BatchRun(sc, "thumb", "pid_ga"), BatchRun(sc, "index", "pid")])
    assert batch.success.all()
    g = tune_pid(sc, "thumb").gains
    direct = simulate_compiled(
        scenario_from_dict({"simulation": {"tf": 1.0}, "controllers": {"pid": g.__dict__}}), "thumb", "pid"
    )
    from smarthand.analysis import tracking_metrics

    np.testing.assert_allclose(
        batch.metric("rms_error_rad")[0, :2], tracking_metrics(direct.t, direct.e, direct.tau).rms_error_rad, rtol=1e-12
    )
