"""Monte Carlo studies: their tables against single runs, their plant draws against the formulas, Dask alike."""

from dataclasses import replace

import numpy as np
import pytest

from smarthand import SmarthandError
from smarthand.analysis import tracking_metrics
from smarthand.analysis.robustness import (
    PLANT_PARAMETERS,
    Perturbation,
    perturbed_plants,
    perturbed_runs,
    robustness_study,
    time_scaled,
    worst_runs,
)
from smarthand.dynamics.codegen import dynamics_parameters
from smarthand.models import load_scenario, paper_index, paper_thumb
from smarthand.simulation import scenario_reference, simulate_compiled
from smarthand.simulation.metrics import METRIC_NAMES


@pytest.fixture(scope="module")
def realistic():
    """The realistic preset (noise, torque limit, 1 kHz sampling) over a 0.5 s motion."""
    return time_scaled(load_scenario(None, preset="realistic"), 0.5)


@pytest.fixture(scope="module")
def realistic_study(realistic):
    """Three controllers, one of them GA-tuned, on three noisy plants of the thumb."""
    return robustness_study(
        realistic, n=3, controllers=["pid", "lqr", "pid_ga"], fingers=["thumb"], seed=5, chunk_size=2
    )


def test_table_is_tidy_one_row_per_run_and_joint(study):
    t = study.table
    # 2 durations x 2 controllers x 4 runs x (2 + 3) joints
    assert len(t) == 2 * 2 * 4 * 5 and study.n_simulations == 2 * 2 * 2 * 4
    assert all(len(v) == len(t) for v in t.columns.values())
    assert set(METRIC_NAMES) <= set(t.columns)
    keys = set(zip(t["duration_s"], t["controller"], t["finger"], t["run"], t["joint"]))
    assert len(keys) == len(t)  # each row one observation
    assert t["success"].all()
    assert study.controllers == ("pid", "lqr_inf") and study.dt == 1e-3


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


def test_each_row_is_the_single_run_of_its_plant(study):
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


def test_the_study_draws_its_plants_as_it_always_has(short):
    # docs/robustness.md's figures rest on these draws: the seeds, then per finger one uniform (n, 4, links)
    # draw of [length, mass, inertia, com] factors, the centre of mass clipped to its link, in this order
    pert = Perturbation(mass=0.3, inertia=0.1, length=0.2, com=0.3)
    study = robustness_study(short, n=6, controllers=["pd"], perturbation=pert, seed=11)
    rng = np.random.default_rng(11)
    np.testing.assert_array_equal(study.seeds, rng.integers(0, 2**32, size=6, dtype=np.int64))
    half = np.array([pert.length, pert.mass, pert.inertia, pert.com])
    for name in ("thumb", "index"):
        finger = short.fingers[name].finger
        k = finger.n_joints
        f = 1.0 + rng.uniform(-1.0, 1.0, size=(6, 4, k)) * half[None, :, None]
        f[:, 3, :] = np.minimum(f[:, 3, :], f[:, 0, :] * np.array(finger.lengths) / np.array(finger.com))
        p = np.tile(dynamics_parameters(finger, g=short.gravity), (6, 1))
        p[:, : 4 * k] *= f.reshape(6, 4 * k)
        np.testing.assert_array_equal(study.plants[name], p)
        rows = study.table.where(study.table["finger"] == name)
        for i, param in enumerate(PLANT_PARAMETERS):
            np.testing.assert_array_equal(rows[f"{param}_factor"], f[:, i, :].reshape(-1))


def test_perturbed_runs_draw_lognormal_masses_and_inertias_as_they_always_have(short):
    runs = perturbed_runs(short, "index", "pid", count=5, rel_std=0.2, rng=4)
    finger = short.fingers["index"].finger
    P = np.tile(dynamics_parameters(finger, g=short.gravity), (5, 1))
    P[:, 3:9] *= np.exp(0.2 * np.random.default_rng(4).standard_normal((5, 6)))
    np.testing.assert_array_equal(np.array([r.plant for r in runs]), P)
    assert {(r.finger, r.controller) for r in runs} == {("index", "pid")} and runs[0].scenario is short


def test_perturbed_plants_factors_multiply_the_nominal_parameters():
    finger = paper_thumb()
    plants, factors = perturbed_plants(finger, 400, {"mass": 0.5}, distribution="lognormal", gravity=9.81, rng=0)
    assert plants.shape == (400, 9) and factors.shape == (400, 4, 2)
    nominal = dynamics_parameters(finger, g=9.81)
    np.testing.assert_allclose(plants[:, :8], nominal[:8] * factors.reshape(400, 8), rtol=1e-15)
    assert np.all(plants[:, 8] == 9.81)
    assert np.all(factors[:, [0, 2, 3], :] == 1.0)  # only the masses are drawn
    log_m = np.log(factors[:, 1, :])
    assert abs(log_m.mean()) < 0.1 and log_m.std() == pytest.approx(0.5, rel=0.1)
    # a Generator is advanced, not copied: two calls draw different plants
    g = np.random.default_rng(1)
    a, _ = perturbed_plants(finger, 2, {"mass": 0.1}, gravity=9.81, rng=g)
    b, _ = perturbed_plants(finger, 2, {"mass": 0.1}, gravity=9.81, rng=g)
    assert not np.array_equal(a, b)


def test_a_centre_of_mass_past_its_link_is_clipped_to_the_link_end():
    finger = paper_index()
    plants, factors = perturbed_plants(finger, 500, {"length": 0.1, "com": 0.9}, gravity=0.0, rng=2)
    k = finger.n_joints
    L, r = plants[:, :k], plants[:, 3 * k : 4 * k]
    assert np.all(r <= L * (1 + 1e-15)) and np.any(np.isclose(r, L, rtol=1e-15))  # clipped, and some reached it
    assert np.any(factors[:, 3, :] > 1.5)  # the unclipped ones keep their factor


def test_bad_plant_draws_are_refused():
    finger = paper_thumb()
    with pytest.raises(SmarthandError, match=r"`distribution` must be one of \['lognormal', 'uniform'\], got 'normal'"):
        perturbed_plants(finger, 2, {"mass": 0.1}, distribution="normal", gravity=9.81)
    with pytest.raises(SmarthandError, match=r"`spread` must map some of \['length', 'mass', 'inertia', 'com'\]"):
        perturbed_plants(finger, 2, {"masses": 0.1}, gravity=9.81)
    with pytest.raises(SmarthandError, match=r"`spread` must map some of .*, got \{\}"):
        perturbed_plants(finger, 2, {}, gravity=9.81)
    with pytest.raises(
        SmarthandError, match=r"`spread\['mass'\]` of a uniform distribution must be in \[0, 1\), got 1"
    ):
        perturbed_plants(finger, 2, {"mass": 1}, gravity=9.81)
    with pytest.raises(SmarthandError, match=r"`spread\['com'\]` of a lognormal distribution must be >= 0, got -0.1"):
        perturbed_plants(finger, 2, {"com": -0.1}, distribution="lognormal", gravity=9.81)
    with pytest.raises(SmarthandError, match="`n` must be a positive integer, got 0"):
        perturbed_plants(finger, 0, {"mass": 0.1}, gravity=9.81)


def test_bad_perturbed_runs_are_refused(short):
    with pytest.raises(SmarthandError, match="`count` must be a positive integer, got 0"):
        perturbed_runs(short, "thumb", "pid", count=0)
    with pytest.raises(SmarthandError, match="`rel_std` must be a number >= 0, got -1"):
        perturbed_runs(short, "thumb", "pid", count=1, rel_std=-1)
    with pytest.raises(SmarthandError, match=r"`finger` must be one of \['index', 'thumb'\], got 'pinky'"):
        perturbed_runs(short, "pinky", "pid", count=1)


def test_time_scaled_scenario_keeps_its_samples(short):
    fast = time_scaled(short, 0.5)
    assert fast.tf - fast.t0 == 0.5 and fast.dt_out == pytest.approx(short.dt_out / 4)
    ref = scenario_reference(fast, "thumb")
    q_slow = scenario_reference(short, "thumb")(np.array([1.0]))[0]
    np.testing.assert_allclose(ref(np.array([0.25]))[0], q_slow, atol=1e-12)  # the same path, 4x faster
    assert time_scaled(short, 2.0) is short
    from smarthand.models.conditions import Actuator, Conditions

    limited = replace(short, conditions=Conditions(actuator=Actuator(torque_limit=0.01)))
    assert time_scaled(limited, 0.5).conditions == limited.conditions  # changes made with `replace` are kept
    with pytest.raises(SmarthandError, match="`duration` must be a positive number of seconds, got -1"):
        time_scaled(short, -1)
    with pytest.raises(SmarthandError, match="`duration` must end the motion by 1e[+]06 s, got 2000000.0"):
        time_scaled(short, 2e6)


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
    with pytest.raises(SmarthandError, match="`perturbation` must be a Perturbation or None, got dict"):
        robustness_study(short, n=1, perturbation={"mass": 0.1})


def _rows(study, ctrl, finger, run, duration):
    t = study.table
    return t.where(
        (t["controller"] == ctrl) & (t["finger"] == finger) & (t["run"] == run) & (t["duration_s"] == duration)
    )


def test_worst_runs_are_the_rows_of_largest_rms_error_run_again(study):
    for d in (2.0, 0.5):
        worst = worst_runs(study, d)
        assert [w.controller for w in worst] == list(study.controllers)
        for w in worst:
            t = study.table
            mine = t.where((t["controller"] == w.controller) & (t["duration_s"] == d))
            rows = _rows(study, w.controller, w.finger, w.run, d)
            assert rows["rms_error_rad"].max() == mine["rms_error_rad"].max() and w.duration_s == d
            m = tracking_metrics(w.result.t, w.result.e, w.result.tau)
            np.testing.assert_allclose(rows["rms_error_rad"], m.rms_error_rad, rtol=1e-12)
    with pytest.raises(SmarthandError, match=r"`duration` must be one of the study's \[0.5, 2.0\], got 1.0"):
        worst_runs(study, 1.0)


def test_a_tuned_controller_runs_on_tuned_scenarios_and_its_worst_run_again(realistic_study):
    res = realistic_study
    (sc,) = res.scenarios.values()
    g = sc.tuned_pid["thumb"]
    assert res.gains == {0.5: {"thumb": {"kp": g.kp, "ki": g.ki, "kd": g.kd}}}
    worst = {w.controller: w for w in worst_runs(res, 0.5)}
    assert list(worst) == ["pid", "lqr", "pid_ga"]
    for ctrl, w in worst.items():
        # the same noisy closed loop as the table's row: its plant, its noise seed, the tuned gains
        rows = _rows(res, ctrl, "thumb", w.run, 0.5)
        m = tracking_metrics(w.result.t, w.result.e, w.result.tau)
        np.testing.assert_allclose(rows["rms_error_rad"], m.rms_error_rad, rtol=1e-12)
        np.testing.assert_allclose(rows["peak_torque_Nm"], m.peak_torque_Nm, rtol=1e-12)


def test_study_on_a_local_dask_cluster_gives_the_same_table(realistic, realistic_study):
    distributed = pytest.importorskip("distributed", reason="needs Dask's distributed: pip install 'smarthand[dask]'")

    # one worker process (the runs are pickled to it) with two threads (its batches arrive concurrently)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None) as cluster:
        remote = robustness_study(
            realistic,
            n=3,
            controllers=["pid", "lqr", "pid_ga"],
            fingers=["thumb"],
            seed=5,
            chunk_size=2,
            scheduler=cluster.scheduler_address,
        )
    for k in realistic_study.table.columns:
        np.testing.assert_array_equal(remote.table[k], realistic_study.table[k])


# --- studies too large, and studies whose runs would report garbage, are refused before any work ------------------


def test_a_study_too_large_is_refused_before_anything_is_drawn(tmp_path):
    # under an address-space limit: if the checks regressed, 1e9 plants would be drawn (8 GB of seeds alone)
    from limited import refusals

    setup = (
        "from smarthand.models import scenario_from_dict, paper_thumb\n"
        "from smarthand.analysis.robustness import robustness_study, perturbed_plants, perturbed_runs\n"
        "short = scenario_from_dict({'simulation': {'tf': 2.0}})"
    )
    got = refusals(
        {
            "runs": "robustness_study(short, n=10**9, controllers=['pid', 'lqr'])",
            "memory": "robustness_study(short, n=100_000, controllers=['pid', 'lqr', 'pd', 'lqr_inf'])",
            "plants": "perturbed_plants(paper_thumb(), 10**7, {'mass': 0.1}, gravity=9.81)",
            "count": "perturbed_runs(short, 'thumb', 'pid', count=10**7)",
        },
        cwd=tmp_path,
        setup=setup,
    )
    assert got["runs"] == (
        "`n` = 1000000000 (2 controllers x 2 fingers x 1 durations) gives 4000000000 runs, more than the 1000000 "
        "allowed (the limit MAX_RUNS)"
    )
    # within the runs, over the memory: 800 000 runs and 2 000 000 rows, about 2.96 GiB
    assert got["memory"] == (
        "`n` = 100000 (4 controllers x 2 fingers x 1 durations) gives 800000 runs and 2000000 table rows, which would "
        "need about 2.96 GiB, more than the 2 GiB allowed (the limit MAX_STUDY_BYTES)"
    )
    assert got["plants"] == "`n` must be at most 1000000 plants (the limit MAX_RUNS), got 10000000"
    assert got["count"] == "`count` must be at most 1000000 runs (the limit MAX_RUNS), got 10000000"


def test_a_study_whose_runs_would_report_garbage_is_refused(short):
    slow = replace(short, conditions=replace(short.conditions, control=replace(short.conditions.control, rate=0.01)))
    with pytest.raises(SmarthandError, match=r"^conditions\.control\.rate: 0\.01 Hz is too slow for controller 'pid'"):
        robustness_study(slow, n=2, controllers=["pid"], fingers=["thumb"])
    sampled = replace(
        short, conditions=replace(short.conditions, control=replace(short.conditions.control, rate=1000.0, delay=0.6))
    )
    # a duration not longer than the delay: no command would act before its end
    with pytest.raises(
        SmarthandError, match=r"^conditions\.control\.delay: must be shorter than the motion, tf - t0 = 0\.5 s"
    ):
        robustness_study(sampled, n=2, controllers=["pd"], fingers=["thumb"], durations=[2.0, 0.5])


def test_failed_runs_are_grouped_by_reason():
    from smarthand.analysis.robustness import failure_reasons
    from smarthand.analysis.tables import Table

    messages = [
        "ok",
        "the simulation diverged at t = 0.5 s: tau_1 = 2e+03 N m is above 1000 N m in magnitude",
        "the simulation diverged at t = 0.25 s: tau_1 = -3100.5 N m is above 1000 N m in magnitude",
        "the simulation diverged at t = 1 s: dq_2 = nan rad/s is non-finite",
    ]
    table = Table(
        {
            "controller": np.array(["pid", "pid", "pid", "lqr"], dtype=object),
            "finger": np.array(["thumb"] * 4, dtype=object),
            "joint": np.ones(4, dtype=int),
            "success": np.array([True, False, False, False]),
            "message": np.array(messages, dtype=object),
        }
    )
    assert failure_reasons(table) == [
        ("pid/thumb", "the simulation diverged at t = # s: tau_1 = # N m is above # N m in magnitude", 2, messages[1]),
        ("lqr/thumb", "the simulation diverged at t = # s: dq_2 = nan rad/s is non-finite", 1, messages[3]),
    ]
