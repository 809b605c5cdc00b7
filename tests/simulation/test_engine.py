"""The compiled RK4 engine against the adaptive SciPy route, its order, batches, divergence and input checks."""

import re

import numpy as np
import pytest

from smarthand import SmarthandError
from smarthand.analysis.robustness import perturbed_runs
from smarthand.control import CONTROLLERS, compiled_controllers, make_controller
from smarthand.dynamics.codegen import dynamics_parameters
from smarthand.models import Finger
from smarthand.simulation import SimulationDivergedError, scenario_reference, simulate, simulate_scenario
from smarthand.simulation.compiled import BatchRun, simulate_batch, simulate_compiled, step_grid
from smarthand.simulation.metrics import tracking_metrics

# Compiled RK4 at dt = 1 ms against DOP853 at rtol 1e-10 / atol 1e-12. The RK4 error at 1 ms is
# ~5e-9 rad on the paper's runs (see docs/benchmarks-engine.md); the promise is 1e-6 rad.
Q_ATOL = 1e-6  # rad
DQ_ATOL = 1e-5  # rad/s
TAU_RTOL = 1e-6  # relative to max |tau|

FINGERS = ["thumb", "index"]


@pytest.fixture(scope="module")
def refs(short_paper):
    return {f: scenario_reference(short_paper, f) for f in FINGERS}


def test_every_registered_controller_has_a_compiled_kernel():
    assert compiled_controllers() == sorted(CONTROLLERS)


@pytest.mark.parametrize("controller", sorted(CONTROLLERS))
@pytest.mark.parametrize("finger", FINGERS)
def test_compiled_route_agrees_with_the_adaptive_route(short_paper, refs, finger, controller):
    ref = simulate_scenario(short_paper, finger, controller, reference=refs[finger])
    # The model-free torque PID swings the thumb at up to 39 rad/s from its 1.56 rad initial error; RK4 needs a
    # finer step for the same tolerance: q off by 2.8e-6, 1.5e-7, 8.4e-9 rad at 1, 0.5, 0.25 ms (fourth order).
    dt = 2.5e-4 if controller == "pid_torque" else 1e-3
    run = simulate_compiled(short_paper, finger, controller, reference=refs[finger], dt=dt)
    np.testing.assert_array_equal(run.t, ref.t)
    np.testing.assert_allclose(run.q_des, ref.q_des, rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.dq_des, ref.dq_des, rtol=0, atol=1e-11)
    np.testing.assert_allclose(run.q, ref.q, rtol=0, atol=Q_ATOL)
    np.testing.assert_allclose(run.dq, ref.dq, rtol=0, atol=DQ_ATOL)
    np.testing.assert_allclose(run.tau, ref.tau, rtol=0, atol=TAU_RTOL * np.max(np.abs(ref.tau)))
    assert run.success and run.finger == finger and run.controller == controller
    assert run.nfev == 4 * round(4.0 / dt) + 1 and run.info["integrator"] == "rk4"


def test_uncertain_plant_agrees_with_the_adaptive_route(short_paper, refs):
    # The controller keeps the nominal model; the plant's masses and inertias are off by up to 30 %.
    nominal = short_paper.fingers["index"].finger
    plant = Finger(
        name="index",
        lengths=nominal.lengths,
        masses=np.multiply(nominal.masses, [1.3, 0.8, 1.1]),
        inertias=np.multiply(nominal.inertias, [0.7, 1.2, 1.0]),
        com=nominal.com,
        joint_limits=nominal.joint_limits,
        coupling=nominal.coupling,
    )
    setup = short_paper.fingers["index"]
    for controller in sorted(CONTROLLERS):
        ctrl = make_controller(controller, short_paper, "index")
        ref = simulate(
            plant,
            ctrl,
            refs["index"],
            t0=short_paper.t0,
            tf=short_paper.tf,
            q0=setup.initial_q,
            dq0=setup.initial_dq,
            g=short_paper.gravity,
            dt_out=short_paper.dt_out,
        )
        run = simulate_compiled(short_paper, "index", controller, reference=refs["index"], plant=plant)
        nominal_run = simulate_compiled(short_paper, "index", controller, reference=refs["index"])
        np.testing.assert_allclose(run.q, ref.q, rtol=0, atol=Q_ATOL)
        assert np.max(np.abs(run.q - nominal_run.q)) > 1e3 * Q_ATOL  # the uncertainty does show


def test_rk4_error_shrinks_sixteenfold_when_the_step_halves(short_paper, refs):
    # Successive differences q_h - q_{h/2} of a fourth-order method shrink by 2^4.
    q = {
        h: simulate_compiled(short_paper, "thumb", "pid", reference=refs["thumb"], dt=h, dt_out=0.02).q
        for h in (5e-3, 2.5e-3, 1.25e-3)
    }
    d1 = np.max(np.abs(q[5e-3] - q[2.5e-3]))
    d2 = np.max(np.abs(q[2.5e-3] - q[1.25e-3]))
    assert 12.0 < d1 / d2 < 20.0


def test_zero_order_hold_is_a_first_order_sampled_loop(short_paper, refs):
    stage = simulate_compiled(short_paper, "thumb", "lqr", reference=refs["thumb"], dt=1e-3)
    d = {}
    for h in (2e-3, 1e-3):
        zoh = simulate_compiled(short_paper, "thumb", "lqr", reference=refs["thumb"], dt=h, sampling="zoh")
        d[h] = np.max(np.abs(zoh.q - stage.q))
        assert zoh.info["sampling"] == "zoh"
    assert 1.6 < d[2e-3] / d[1e-3] < 2.5


def test_batch_equals_single_runs(short_paper, refs):
    plant = dynamics_parameters(short_paper.fingers["thumb"].finger, g=short_paper.gravity)
    plant[2:4] *= 1.2  # heavier links
    runs = [BatchRun(short_paper, f, c) for f in FINGERS for c in sorted(CONTROLLERS)]
    runs.append(BatchRun(short_paper, "thumb", "pid", plant=plant))
    res = simulate_batch(runs, keep_trajectories=True)
    assert res.success.all() and len(res) == len(runs)
    assert res.values.shape == (len(runs), 7, 3)
    for i, r in enumerate(runs):
        single = simulate_compiled(short_paper, r.finger, r.controller, reference=refs[r.finger], plant=r.plant)
        for name in ("q", "dq", "tau", "q_des"):
            np.testing.assert_array_equal(getattr(res.trajectories[i], name), getattr(single, name))
        expect = tracking_metrics(single.t, single.e, single.tau).as_dict()
        got = res.metrics(i).as_dict()
        for key in expect:
            np.testing.assert_allclose(got[key], expect[key], rtol=1e-12, atol=1e-15, err_msg=key)
    assert np.isnan(res.values[0, :, 2]).all()  # the thumb has two joints
    np.testing.assert_array_equal(res.metric("rms_error_rad")[:, 0], res.values[:, 2, 0])


def test_a_batch_of_runs_with_different_grids_equals_the_single_runs(short_paper):
    # time-scaled motions (each its own horizon and output sampling), two steps, a graded grid: one batch
    from smarthand.analysis.robustness import time_scaled

    scenarios = [time_scaled(short_paper, d) for d in (0.4, 1.3, 2.0)]
    runs = [BatchRun(s, f, c) for s in scenarios for f in FINGERS for c in ("pid", "lqr")]
    for dt, dt_initial in ((1e-3, None), (2e-3, 5e-4)):
        res = simulate_batch(runs, dt=dt, dt_initial=dt_initial, keep_trajectories=True)
        assert res.success.all()
        for i, r in enumerate(runs):
            single = simulate_compiled(r.scenario, r.finger, r.controller, dt=dt, dt_initial=dt_initial)
            for name in ("t", "q", "dq", "tau", "q_des"):
                np.testing.assert_array_equal(getattr(res.trajectories[i], name), getattr(single, name))
            np.testing.assert_allclose(
                res.values[i, :, : single.q.shape[1]].T,
                np.array(list(tracking_metrics(single.t, single.e, single.tau).as_dict().values())).T,
                rtol=1e-12, atol=1e-15,
            )  # fmt: skip
    alone = simulate_batch(runs[-1:], dt=2e-3, dt_initial=5e-4, keep_trajectories=True)
    np.testing.assert_array_equal(alone.trajectories[0].q, res.trajectories[-1].q)  # nor on what else is in it


def test_a_batch_metric_is_labelled_by_run_and_joint(short_paper):
    runs = [BatchRun(short_paper, f, c) for f in FINGERS for c in ("pid", "lqr_inf")]
    batch = simulate_batch(runs, dt=2e-3)
    rms = batch.metric("rms_error_rad")
    assert rms.keys == ("pid/thumb", "lqr_inf/thumb", "pid/index", "lqr_inf/index") and rms.joints == ("q1", "q2", "q3")
    # by key: the run's joints only, no NaN for the thumb's missing third joint
    assert rms["pid/thumb"].shape == (2,) and np.isfinite(rms["pid/thumb"]).all()
    np.testing.assert_array_equal(rms["lqr_inf/index"], batch.metrics(3).rms_error_rad)
    assert dict(rms.items()).keys() == rms.as_dict().keys() == set(rms.keys)
    # array access as before: (R, n_max), NaN-padded, read-only
    assert rms.shape == (4, 3) and np.asarray(rms).shape == (4, 3) and np.isnan(rms[0, 2])
    np.testing.assert_array_equal(np.asarray(rms), batch.values[:, 2, :])
    with pytest.raises(ValueError):
        rms.values[0, 0] = 0.0
    text = repr(rms)
    assert text.splitlines()[0] == "rms_error_rad:" and "pid/thumb" in text and "q3" in text
    with pytest.raises(SmarthandError, match=r"`key` 'pd/thumb' names no run of the batch"):
        rms["pd/thumb"]
    twice = simulate_batch([runs[0], runs[0]], dt=2e-3).metric("overshoot_pct")
    with pytest.raises(SmarthandError, match=r"`key` 'pid/thumb' names runs \[0, 1\] of the batch"):
        twice["pid/thumb"]
    assert [k for k, _ in twice.items()] == ["pid/thumb", "pid/thumb"]


def test_batch_without_trajectories_and_in_chunks(short_paper):
    runs = perturbed_runs(short_paper, "thumb", "lqr", count=6, rel_std=0.2, rng=3)
    runs += perturbed_runs(short_paper, "index", "pid", count=3, rel_std=0.2, rng=4)
    full = simulate_batch(runs, dt=2e-3)
    chunked = simulate_batch(runs, dt=2e-3, memory_budget=1, workers=1)  # one run per chunk, one thread
    assert full.trajectories is None
    np.testing.assert_array_equal(full.values, chunked.values)
    assert len({tuple(v) for v in full.values[:6, 2, :2]}) == 6  # different plants, different errors


def test_divergence_is_reported_not_silent(short_paper, refs):
    with pytest.raises(SimulationDivergedError, match=r"diverged at t = 0 s: tau_1 = .* is above 1e-06 N m"):
        simulate_compiled(short_paper, "thumb", "pid", reference=refs["thumb"], max_torque=1e-6)

    def poisoned(t):
        q, dq, ddq = refs["thumb"](t)
        return q, dq, np.where(np.asarray(t)[..., None] > 0.5, np.nan, ddq)

    with pytest.raises(SimulationDivergedError, match=r"at t = 0\.5005 s: tau_1 = nan N m is non-finite"):
        simulate_compiled(short_paper, "thumb", "lqr", reference=poisoned)

    # the exactly linearized loop (LQR, plant = model) computes the torque only at the output samples but checks
    # max_torque at every stage, as the full integration does: a desired acceleration 1e6 rad/s^2 too large from
    # t > 0.5005 s stops it at t = 0.501 s (stage 4 of the step from 0.5 s) whatever the output step, as it stops
    # the full integration of a plant one ulp away
    def kicked(t):
        q, dq, ddq = refs["thumb"](t)
        return q, dq, np.where(np.asarray(t)[..., None] > 0.5005, ddq + 1e6, ddq)

    for kwargs in ({}, {"dt_out": 1e-3}, {"dt_out": 0.1}, {"plant": _nudged(short_paper, "thumb")}):
        with pytest.raises(SimulationDivergedError, match=r"at t = 0\.501 s: tau_\d = .* is above 1 N m"):
            simulate_compiled(short_paper, "thumb", "lqr", reference=kicked, max_torque=1.0, **kwargs)
    # peak torques of joint 1: 0.044 N m under PID, 0.029 N m under LQR
    runs = [BatchRun(short_paper, "thumb", "pid"), BatchRun(short_paper, "thumb", "lqr")]
    res = simulate_batch(runs, max_torque=0.035)
    assert not res.success[0] and "tau_1" in res.messages[0] and np.isnan(res.values[0]).all()
    assert res.success[1] and res.messages[1] == "ok"


def test_output_grid_is_the_scipy_routes_and_lands_on_steps():
    g = step_grid(0.0, 1.0, dt=3e-3, dt_out=0.01)
    np.testing.assert_allclose(np.diff(g.t_out), 0.01, rtol=1e-9)
    np.testing.assert_array_equal(g.ts[g.out_steps], g.t_out)
    assert g.step == pytest.approx(0.0025) and g.n_steps == 400
    np.testing.assert_array_equal(g.stage_times[::2], g.ts)
    odd = step_grid(0.0, 1.005, dt=1e-3, dt_out=0.01)  # a last, shorter output interval
    assert odd.t_out[-1] == 1.005 and odd.ts[-1] == 1.005 and np.all(np.diff(odd.ts) <= 1e-3 + 1e-15)


def test_the_loop_reads_the_reference_from_its_nodes_or_from_a_callable_at_the_stages(short_paper, refs):
    run = simulate_compiled(short_paper, "index", "lqr", reference=refs["index"])
    q_d, dq_d, _ = refs["index"](run.t)
    np.testing.assert_array_equal(run.q_des, q_d)
    np.testing.assert_array_equal(run.dq_des, dq_d)
    sampled = simulate_compiled(short_paper, "index", "lqr", reference=lambda t: refs["index"](t))
    np.testing.assert_array_equal(sampled.q, run.q)  # the callable's values at the stages are the nodes' there


def test_kernel_cache_follows_the_kernel_code_and_the_model(tmp_path, monkeypatch):
    from smarthand.dynamics import codegen
    from smarthand.simulation.compiled import kernel_module as engine

    monkeypatch.setenv("SMARTHAND_CACHE_DIR", str(tmp_path))
    first = engine.kernels.__wrapped__(2)
    assert engine.kernels.__wrapped__(2).__name__ == first.__name__  # same code: the same cached module
    source = engine._kernel_source()
    monkeypatch.setattr(engine, "_kernel_source", lambda: source + "\n# a change to the loop\n")
    changed = engine.kernels.__wrapped__(2)
    assert changed.__name__ != first.__name__
    monkeypatch.undo()
    monkeypatch.setenv("SMARTHAND_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(codegen, "CODEGEN_VERSION", codegen.CODEGEN_VERSION + 1)
    codegen.compiled_dynamics.cache_clear()
    try:
        regenerated = engine.kernels.__wrapped__(2)  # new dynamics key: new dynamics module, new kernels
        assert regenerated.__name__ not in (first.__name__, changed.__name__)
    finally:
        codegen.compiled_dynamics.cache_clear()


def test_input_errors_name_the_argument(short_paper):
    with pytest.raises(
        SmarthandError, match=re.escape(f"`controller` must be one of {sorted(CONTROLLERS)}") + ".* got 'mpc'"
    ):
        simulate_compiled(short_paper, "thumb", "mpc")
    with pytest.raises(SmarthandError, match=r"`finger` must be one of \['index', 'thumb'\], got 'pinky'"):
        simulate_compiled(short_paper, "pinky", "pid")
    with pytest.raises(SmarthandError, match=r"`sampling` must be one of \['stage', 'zoh'\], got 'foh'"):
        simulate_compiled(short_paper, "thumb", "pid", sampling="foh")
    with pytest.raises(SmarthandError, match=r"`dt` must be a positive number \[s\], got -0.001"):
        simulate_compiled(short_paper, "thumb", "pid", dt=-1e-3)
    with pytest.raises(SmarthandError, match=r"`dt` must give at most 2e\+06 RK4 steps over \[t0, tf\]"):
        simulate_compiled(short_paper, "thumb", "pid", dt=1e-7)
    with pytest.raises(SmarthandError, match=r"`plant` must have shape \(9,\)"):
        simulate_compiled(short_paper, "thumb", "pid", plant=np.ones(5))
    with pytest.raises(SmarthandError, match=r"`runs\[0\]` must be a BatchRun or a tuple"):
        simulate_batch(["thumb"])
    with pytest.raises(SmarthandError, match="`workers` must be an integer in"):
        simulate_batch([BatchRun(short_paper, "thumb", "pid")], workers=0)


def _tight_plant_run(scenario, finger_name, controller, plant):
    """The oracle: SciPy's DOP853 at rtol 1e-12, atol 1e-14 on the same plant and controller."""
    from dataclasses import replace

    tight = replace(scenario, rtol=1e-12, atol=1e-14)
    setup = tight.fingers[finger_name]
    return simulate(
        plant, make_controller(controller, tight, finger_name), scenario_reference(tight, finger_name),
        t0=tight.t0, tf=tight.tf, q0=setup.initial_q, dq0=setup.initial_dq, g=tight.gravity,
        dt_out=tight.dt_out, rtol=1e-12, atol=1e-14,
    ).q  # fmt: skip


def _finger_of(scenario, finger_name, p):
    nominal = scenario.fingers[finger_name].finger
    n = nominal.n_joints
    return Finger(
        name=nominal.name, lengths=tuple(p[:n]), masses=tuple(p[n : 2 * n]), inertias=tuple(p[2 * n : 3 * n]),
        com=tuple(p[3 * n : 4 * n]), joint_limits=nominal.joint_limits, coupling=nominal.coupling,
    )  # fmt: skip


@pytest.mark.parametrize("finger", FINGERS)
def test_a_graded_grid_buys_the_accuracy_of_its_first_step(short_paper, finger):
    # A +-10 % plant under the PID (fastest pole -99 1/s): the RK4 error is made in the initial transient. With
    # 10 ms steps after a graded start from 1 ms the run is within 1e-6 rad of DOP853; uniform 10 ms is not.
    run = perturbed_runs(short_paper, finger, "pid", count=1, rel_std=0.1, rng=7)[0]
    tight = _tight_plant_run(short_paper, finger, "pid", _finger_of(short_paper, finger, run.plant))
    graded = simulate_compiled(short_paper, finger, "pid", dt=0.01, dt_initial=1e-3, plant=run.plant)
    uniform = simulate_compiled(short_paper, finger, "pid", dt=0.01, plant=run.plant)
    assert np.max(np.abs(graded.q - tight)) <= 1e-6
    assert np.max(np.abs(uniform.q - tight)) > 1e-5
    # 445 steps over these 4 s: the 400 of uniform 10 ms and ~45 in the first 0.15 s (uniform 1 ms: 4000)
    assert graded.info["steps"] < 1.15 * uniform.info["steps"]
    batch = simulate_batch([run], dt=0.01, dt_initial=1e-3, keep_trajectories=True)
    np.testing.assert_array_equal(batch.trajectories[0].q, graded.q)  # the batch uses the same grid


def test_graded_grid_is_refused_with_a_control_rate(short_paper):
    from dataclasses import replace

    from smarthand.models.conditions import Conditions, Sampling

    sampled = replace(short_paper, conditions=Conditions(control=Sampling(rate=1000.0)))
    with pytest.raises(SmarthandError, match=r"`dt_initial` grades"):
        simulate_compiled(sampled, "thumb", "pid", dt_initial=1e-4)
    with pytest.raises(SmarthandError, match=r"`dt_initial` grades"):
        simulate_batch([BatchRun(sampled, "thumb", "pid")], dt_initial=1e-4)
    with pytest.raises(SmarthandError, match=r"`dt_initial` grades .* sampling 'zoh'"):
        simulate_compiled(short_paper, "thumb", "pid", sampling="zoh", dt_initial=1e-4)
    with pytest.raises(SmarthandError, match=r"`dt_initial` grades .* sampling 'zoh'"):
        simulate_batch([BatchRun(short_paper, "thumb", "pid")], sampling="zoh", dt_initial=1e-4)
    graded = simulate_compiled(short_paper, "thumb", "pid", dt=0.01, dt_initial=1e-3)
    assert graded.info["first_step_s"] == pytest.approx(1e-3) and graded.info["step_s"] == pytest.approx(0.01)


def _nudged(scenario, finger):
    """The parameters of `finger`'s model with m_1 one ulp heavier: a plant that takes the full route."""
    p = dynamics_parameters(scenario.fingers[finger].finger, g=scenario.gravity)
    p[3] = np.nextafter(p[3], np.inf)
    return p


@pytest.mark.parametrize("controller", ["pid", "lqr"])
def test_exact_linearization_shortcut_equals_integrating_the_plant(short_paper, refs, controller):
    # With the plant equal to the model the ideal kernel integrates ddq = ddq_d - u and evaluates M, N only at
    # the output samples; a plant one ulp away takes the full route (M, N of both and the LDL solve at every stage).
    fast = simulate_compiled(short_paper, "index", controller, reference=refs["index"])
    nudged = _nudged(short_paper, "index")
    full = simulate_compiled(short_paper, "index", controller, reference=refs["index"], plant=nudged)
    np.testing.assert_allclose(fast.q, full.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.tau, full.tau, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_exact_linearization_shortcut_stops_where_the_full_integration_does(short_paper, refs, finger):
    # a short kick of the desired acceleration between two output samples (dt_out 0.1 s, the kick within
    # 0.5005-0.5025 s): the shortcut computes no torque there unless the model's torque bound fails to clear
    # max_torque; its verdict, success or the time and joint of the failure, must be the full integration's
    # (a plant one ulp away), for kicks of 100-400 rad/s^2 and limits of 0.04-0.1 N m. A bound 0.7 times too
    # small lets some of these runs through that the full integration stops (checked when this was written).
    def kicked(size):
        def ref(t):
            q, dq, ddq = refs[finger](t)
            t = np.asarray(t)[..., None]
            return q, dq, np.where((t > 0.5005) & (t < 0.5025), ddq + size, ddq)

        return ref

    outcomes = []
    for size in (100.0, 200.0, 400.0):
        for limit in (0.04, 0.06, 0.1):
            outcome = []
            for plant in (None, _nudged(short_paper, finger)):
                kwargs = dict(reference=kicked(size), plant=plant, max_torque=limit, dt_out=0.1)
                try:
                    simulate_compiled(short_paper, finger, "lqr", **kwargs)
                    outcome.append("ok")
                except SimulationDivergedError as exc:
                    outcome.append(re.search(r"at t = \S+ s: tau_\d", str(exc)).group())
            assert outcome[0] == outcome[1], (size, limit)
            outcomes.append(outcome[0])
    assert "ok" in outcomes and any(o.startswith("at t = 0.501 s") for o in outcomes)  # both, one between samples
