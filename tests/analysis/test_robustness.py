"""Monte Carlo studies and sweeps: their tables against single runs and closed forms; Dask gives the same results."""

import numpy as np
import pytest

from oracles import pid_ise
from smarthand import SmarthandError
from smarthand.analysis import tracking_metrics
from smarthand.analysis.metrics import METRIC_NAMES
from smarthand.analysis.robustness import (
    Perturbation,
    Table,
    gain_sweep,
    robustness_study,
    summarize,
    time_scaled,
)
from smarthand.dynamics.codegen import dynamics_parameters
from smarthand.models.scenario import load_scenario, scenario_from_dict
from smarthand.simulation import scenario_reference, simulate_compiled


@pytest.fixture(scope="module")
def short():
    return scenario_from_dict({"simulation": {"tf": 2.0}})


@pytest.fixture(scope="module")
def study(short):
    return robustness_study(short, n=4, controllers=["pid", "lqr_inf"], durations=[2.0, 0.5], seed=11, chunk_size=5)


def test_table_is_tidy_one_row_per_run_and_joint(study):
    t = study.table
    # 2 durations x 2 controllers x 4 runs x (2 + 3) joints
    assert len(t) == 2 * 2 * 4 * 5 and study.n_simulations == 2 * 2 * 2 * 4
    assert all(len(v) == len(t) for v in t.columns.values())
    assert set(METRIC_NAMES) <= set(t.columns)
    keys = set(zip(t["duration_s"], t["controller"], t["finger"], t["run"], t["joint"]))
    assert len(keys) == len(t)  # each row one observation
    assert t["success"].all()


def test_plant_factors_are_uniform_within_the_bounds_and_shared_by_controllers(study):
    t = study.table
    for p in ("mass", "inertia"):
        f = t[f"{p}_factor"]
        assert np.all((f >= 0.8) & (f <= 1.2)) and np.std(f) > 0.01
    assert np.all(t["length_factor"] == 1.0) and np.all(t["com_factor"] == 1.0)
    a = t.where((t["controller"] == "pid") & (t["duration_s"] == 2.0))
    b = t.where((t["controller"] == "lqr_inf") & (t["duration_s"] == 0.5))
    np.testing.assert_array_equal(a["mass_factor"], b["mass_factor"])  # the same hands for every controller
    np.testing.assert_array_equal(a["noise_seed"], b["noise_seed"])


def test_each_row_is_the_single_run_of_its_plant(short, study):
    t = study.table
    for ctrl, finger, run, d in (("pid", "index", 2, 2.0), ("lqr_inf", "thumb", 0, 0.5)):
        sc = study.scenarios[d]
        res = simulate_compiled(sc, finger, ctrl, plant=study.plants[finger][run])
        m = tracking_metrics(res.t, res.e, res.tau)
        rows = t.where((t["controller"] == ctrl) & (t["finger"] == finger) & (t["run"] == run) & (t["duration_s"] == d))
        np.testing.assert_allclose(rows["rms_error_rad"], m.rms_error_rad, rtol=1e-10)
        np.testing.assert_allclose(rows["peak_torque_Nm"], m.peak_torque_Nm, rtol=1e-10)
        # the plant vector is the nominal one times the table's factors
        nominal = dynamics_parameters(sc.fingers[finger].finger, g=sc.gravity)
        k = len(rows)
        np.testing.assert_allclose(study.plants[finger][run][k : 2 * k], nominal[k : 2 * k] * rows["mass_factor"])


def test_study_is_reproducible_from_its_seed(short, study):
    again = robustness_study(short, n=4, controllers=["pid", "lqr_inf"], durations=[2.0, 0.5], seed=11)
    for k in study.table.columns:
        np.testing.assert_array_equal(again.table[k], study.table[k])
    other = robustness_study(short, n=4, controllers=["pid"], durations=[2.0], seed=12)
    mine = study.table.where((study.table["controller"] == "pid") & (study.table["duration_s"] == 2.0))
    assert not np.array_equal(other.table["mass_factor"], mine["mass_factor"])


def test_summary_is_the_worst_joint_statistics(study):
    s = summarize(study.table)
    assert len(s) == 2 * 2 * 2
    t = study.table
    sel = t.where((t["duration_s"] == 2.0) & (t["controller"] == "pid") & (t["finger"] == "index"))
    worst = np.array([sel["rms_error_rad"][sel["run"] == r].max() for r in range(4)])
    i = next(
        i for i in range(len(s)) if (s["duration_s"][i], s["controller"][i], s["finger"][i]) == (2.0, "pid", "index")
    )
    assert s["rms_error_rad_median"][i] == pytest.approx(np.median(worst), rel=1e-15)
    assert s["rms_error_rad_max"][i] == worst.max() and s["runs"][i] == 4 and s["failed"][i] == 0
    # the signed final error is summarized by magnitude
    final = np.array([np.abs(sel["final_error_rad"][sel["run"] == r]).max() for r in range(4)])
    assert s["final_error_rad_max"][i] == final.max() and s["final_error_rad_median"][i] == np.median(final)
    assert s["not_settled"][i] == np.sum(
        ~np.isfinite([sel["settling_time_s"][sel["run"] == r].max() for r in range(4)])
    )


def test_time_scaled_scenario_keeps_its_samples(short):
    fast = time_scaled(short, 0.5)
    assert fast.tf - fast.t0 == 0.5 and fast.dt_out == pytest.approx(short.dt_out / 4)
    ref = scenario_reference(fast, "thumb")
    q_slow = scenario_reference(short, "thumb")(np.array([1.0]))[0]
    np.testing.assert_allclose(ref(np.array([0.25]))[0], q_slow, atol=1e-12)  # the same path, 4x faster
    assert time_scaled(short, 2.0) is short
    from dataclasses import replace

    from smarthand.models.conditions import Actuator, Conditions

    limited = replace(short, conditions=Conditions(actuator=Actuator(torque_limit=0.01)))
    assert time_scaled(limited, 0.5).conditions == limited.conditions  # changes made with `replace` are kept
    with pytest.raises(SmarthandError, match="`duration` must be a positive number of seconds, got -1"):
        time_scaled(short, -1)


def test_bad_study_arguments_are_refused(short):
    with pytest.raises(SmarthandError, match="`n` must be a positive integer, got 0"):
        robustness_study(short, n=0)
    with pytest.raises(SmarthandError, match=r"`controllers` must be a non-empty list of .*got \['nope'\]"):
        robustness_study(short, n=1, controllers=["nope"])
    with pytest.raises(SmarthandError, match=r"`mass` perturbation must be a number in \[0, 1\), got 1.0"):
        Perturbation(mass=1.0)
    with pytest.raises(SmarthandError, match=r"`seed` must be a non-negative integer, a numpy.random.Generator"):
        robustness_study(short, n=1, seed=-1)
    with pytest.raises(SmarthandError, match="`chunk_size` must be a positive integer, got 0"):
        robustness_study(short, n=1, controllers=["pd"], chunk_size=0)
    with pytest.raises(SmarthandError, match="`duration` must be a positive number of seconds, got 'x'"):
        robustness_study(short, n=1, durations=["x"])


def test_sweep_costs_are_the_closed_form_integrals(short):
    kp = np.array([30.0, 100.0, 300.0])
    kd = np.array([10.0, 30.0])
    res = gain_sweep(short, "pid", ("kp", kp), ("kd", kd), fingers=["thumb"])
    e0 = scenario_reference(short, "thumb")(np.array([0.0]))[0][0]
    assert res.cost["thumb"].shape == (2, 3)
    for iy, d in enumerate(kd):
        for ix, p in enumerate(kp):
            assert res.cost["thumb"][iy, ix] == pytest.approx(pid_ise((p, short.pid.ki, d), e0, 2.0), rel=3e-3)
    assert len(res.table) == 6 * 2 and set(res.table["kp"]) == set(kp)


def test_sweep_of_lqr_weights_and_bad_parameters(short):
    res = gain_sweep(short, "lqr_inf", ("q_scale", [0.5, 2.0]), ("r_scale", [1.0, 0.1]), fingers=["index"])
    c = res.cost["index"]
    assert np.all(np.isfinite(c)) and c[1, 1] < c[0, 0]  # more weight on the error (or cheaper torque): less error
    with pytest.raises(SmarthandError, match=r"`x` parameter of 'pid' must be one of \['kp', 'ki', 'kd'\], got 'q'"):
        gain_sweep(short, "pid", ("q", [1.0]), ("kd", [1.0]))
    with pytest.raises(SmarthandError, match="`y` values must be a list of positive numbers"):
        gain_sweep(short, "pid", ("kp", [1.0]), ("kd", [-1.0]))
    with pytest.raises(SmarthandError, match="`x` and `y` must be two different parameters"):
        gain_sweep(short, "pid", ("kp", [1.0]), ("kp", [2.0]))


def test_study_on_a_local_dask_cluster_gives_the_same_table(short):
    import distributed  # in the test extra: this test is never skipped

    realistic = load_scenario(None, preset="realistic")
    sc = time_scaled(realistic, 0.5)
    local = robustness_study(sc, n=3, controllers=["pid", "lqr", "pid_ga"], fingers=["thumb"], seed=5, chunk_size=2)
    # one worker process (the runs are pickled to it) with two threads (its batches arrive concurrently)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None) as cluster:
        remote = robustness_study(
            sc,
            n=3,
            controllers=["pid", "lqr", "pid_ga"],
            fingers=["thumb"],
            seed=5,
            chunk_size=2,
            scheduler=cluster.scheduler_address,
        )
    for k in local.table.columns:
        np.testing.assert_array_equal(remote.table[k], local.table[k])


def test_table_helpers():
    t = Table({"a": np.arange(3), "b": np.array(["x", "y", "z"], dtype=object)})
    assert len(t) == 3 and list(t.where(t["a"] > 0)["b"]) == ["y", "z"]
    assert len(Table.concat([t, t])) == 6
