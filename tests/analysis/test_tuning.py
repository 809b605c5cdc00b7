"""The GA-tuned PID against the closed-form integral of the squared error of the linear error dynamics."""

import threading
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import minimize

from oracles import pid_ise
from smarthand import SmarthandError
from smarthand.analysis import tuning
from smarthand.analysis.tuning import integral_squared_error, tune_pid, tune_scenario
from smarthand.models import scenario_from_dict
from smarthand.simulation import BatchRun, scenario_reference, simulate_batch, simulate_compiled
from smarthand.simulation.metrics import tracking_metrics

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
    tuning._tune.cache_clear()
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
    tuned = tune_scenario(short, ["thumb"])
    assert tuned.tuned_pid["thumb"] == g and tuned == replace(short, tuned_pid={"thumb": g})
    assert tune_pid(tuned, "thumb").gains == g  # a tuned scenario hits the memo: what it changed is not tuned for
    ctrl = make_controller("pid_ga", tuned, "thumb")
    assert (ctrl.outer.kp, ctrl.outer.ki, ctrl.outer.kd) == (g.kp, g.ki, g.kd)
    a = simulate_scenario(tuned, "thumb", "pid_ga")
    b = simulate_compiled(tuned, "thumb", "pid_ga")
    np.testing.assert_allclose(b.q, a.q, atol=1e-6)


def test_an_untuned_scenario_is_refused_with_the_way_to_tune_it(short):
    msg = r"controller 'pid_ga' needs GA-tuned gains for finger 'thumb': tune the scenario first with .*tune_scenario"
    with pytest.raises(SmarthandError, match=msg):
        simulate_compiled(short, "thumb", "pid_ga")
    with pytest.raises(SmarthandError, match=msg):
        simulate_batch([BatchRun(short, "thumb", "pid_ga")])


def test_a_batch_of_ga_tuned_runs_runs_the_tuned_gains_and_never_tunes():
    sc = scenario_from_dict({"simulation": {"tf": 1.0}, "controllers": {"pid_ga": {"popsize": 3, "maxiter": 3}}})
    tuned = tune_scenario(sc, ["thumb"])
    before = tuning._tune.cache_info()
    batch = simulate_batch([BatchRun(tuned, "thumb", "pid_ga"), BatchRun(tuned, "index", "pid")])
    assert tuning._tune.cache_info() == before  # the batch did not tune (not even a memo look-up)
    assert batch.success.all()
    g = tuned.tuned_pid["thumb"]
    direct = simulate_compiled(replace(sc, pid=g), "thumb", "pid")
    np.testing.assert_allclose(
        batch.metric("rms_error_rad")[0, :2], tracking_metrics(direct.t, direct.e, direct.tau).rms_error_rad, rtol=1e-12
    )


def test_a_batch_and_a_tuning_in_two_threads_both_finish():
    # Thread A runs a batch of `pid_ga` runs while thread B tunes another scenario. When the control stage
    # tuned inside batches, A held the batch lock waiting for the tuning lock and B the other way round:
    # both hung for ever. A batch now never tunes, so the locks are always taken tuning -> batch.
    a_sc = tune_scenario(
        scenario_from_dict({"simulation": {"tf": 1.0}, "controllers": {"pid_ga": {"popsize": 3, "maxiter": 2}}}),
        ["thumb"],
    )
    b_sc = scenario_from_dict({"simulation": {"tf": 1.5}, "controllers": {"pid_ga": {"popsize": 3, "maxiter": 2}}})
    errors = []

    def batches():
        try:
            for _ in range(5):
                assert simulate_batch([BatchRun(a_sc, "thumb", "pid_ga")] * 4).success.all()
        except BaseException as exc:  # reported below, in the main thread
            errors.append(exc)

    def tuning_run():
        try:
            tune_pid(b_sc, "index")
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=batches, daemon=True), threading.Thread(target=tuning_run, daemon=True)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not any(t.is_alive() for t in threads), "deadlock: a thread did not finish within 120 s"
    assert not errors, errors
