"""Realistic conditions in the compiled engine, each against an oracle: an independent implementation of the
control law, the adaptive SciPy route, a closed-form steady state, or the statistics of the noise it injects."""

import numpy as np
import pytest

from smarthand import SmarthandError
from smarthand.dynamics.numeric import mass_matrix, nonlinear_terms
from smarthand.models.conditions import Actuator, Conditions, Disturbance, ModelError, Sampling, SensorNoise
from smarthand.models.scenario_validation import scenario_from_dict
from smarthand.simulation import scenario_reference, simulate_scenario
from smarthand.simulation.compiled import BatchRun, simulate_batch, simulate_compiled

DT = 1e-3


@pytest.fixture(scope="module")
def short():
    """The paper's motion over 2 s with output at every 1 ms step (so that every step can be checked)."""
    return scenario_from_dict({"simulation": {"tf": 2.0, "dt_out": DT}})


def sampled(rate=1000.0, delay=0.0, **kw):
    return Conditions(control=Sampling(rate=rate, delay=delay), **kw)


@pytest.mark.parametrize("controller", ["pid", "lqr", "pid_torque"])
@pytest.mark.parametrize("rate", [0.0, 1000.0])
def test_saturation_never_exceeds_its_limit(short, controller, rate):
    limit = 0.01  # N m: every controller asks for more at the start (the initial error is 1.56 rad)
    cond = Conditions(actuator=Actuator(torque_limit=limit), control=Sampling(rate=rate))
    res = simulate_compiled(short, "thumb", controller, dt=DT, conditions=cond)
    assert np.max(np.abs(res.tau)) <= limit
    assert np.max(np.abs(res.tau)) == limit  # the limit is reached, so the test could fail
    free = simulate_compiled(short, "thumb", controller, dt=DT, conditions=Conditions(control=Sampling(rate=rate)))
    assert np.max(np.abs(free.tau)) > 1.5 * limit


def test_rate_limit_bounds_every_step_of_the_torque(short):
    rate_limit = 0.5  # N m/s
    cond = sampled(actuator=Actuator(torque_limit=0.02, rate_limit=rate_limit))
    res = simulate_compiled(short, "index", "pid", dt=DT, conditions=cond)
    steps = np.abs(np.diff(res.tau, axis=0))
    assert np.max(steps) <= rate_limit * DT * (1 + 1e-12)
    assert np.max(steps) == pytest.approx(rate_limit * DT, rel=1e-9)  # active
    assert np.max(np.abs(res.tau[0])) <= rate_limit * DT * (1 + 1e-12)  # the actuator starts from rest


@pytest.mark.parametrize(("rate", "delay"), [(1000.0, 0.0), (1000.0, 3e-3), (250.0, 2e-3)])
def test_sampled_delayed_torque_is_the_law_applied_to_the_delayed_sample(short, rate, delay):
    # Oracle: the computed-torque PD written here with the lambdified dynamics (not the generated kernels).
    res = simulate_compiled(short, "thumb", "pd", dt=DT, conditions=sampled(rate, delay))
    finger = short.fingers["thumb"].finger
    ref = scenario_reference(short, "thumb")
    kp, kd = short.pd.kp, short.pd.kd
    period, lag = round(1 / (rate * DT)), round(delay / DT)
    checked = 0
    for k in range(len(res.t)):
        if k < lag:
            assert np.all(res.tau[k] == 0)  # no command has arrived yet
            continue
        s = ((k - lag) // period) * period  # the sample whose command acts at step k
        q, dq = res.q[s], res.dq[s]
        qd, dqd, ddqd = (a[0] for a in ref(np.array([res.t[s]])))
        a = ddqd + kp * (qd - q) + kd * (dqd - dq)
        tau = mass_matrix(finger, q) @ a + nonlinear_terms(finger, q, dq, g=short.gravity)
        np.testing.assert_allclose(res.tau[k], tau, rtol=1e-9, atol=1e-15)
        checked += 1
    assert checked > 1900


def test_model_error_saturation_and_disturbance_agree_with_the_adaptive_route():
    sc = scenario_from_dict(
        {
            "simulation": {"tf": 3.0},
            "conditions": {
                "model": {"mass": 0.2, "inertia": -0.1, "length": 0.05, "com": 0.05},
                "actuator": {"torque_limit": 0.02},
                "disturbance": {"constant": 0.001, "amplitude": 0.002, "frequency": 1.5},
            },
        }
    )
    for controller in ("pid", "lqr_inf", "pid_torque"):
        a = simulate_scenario(sc, "index", controller)
        b = simulate_compiled(sc, "index", controller, dt=2.5e-4)
        # RK4 loses its order at the saturation's corners: 1.6e-5 rad measured (lqr_inf)
        np.testing.assert_allclose(b.q, a.q, atol=1e-4)
        np.testing.assert_allclose(b.tau, a.tau, atol=1e-5)
        assert np.max(np.abs(a.tau)) == pytest.approx(0.02)


def test_model_error_option_is_the_plant_argument(short):
    from smarthand.models.conditions import plant_finger

    err = ModelError(mass=0.15, inertia=0.1)
    a = simulate_compiled(short, "index", "lqr", dt=DT, conditions=Conditions(model=err))
    b = simulate_compiled(short, "index", "lqr", dt=DT, plant=plant_finger(short.fingers["index"].finger, err))
    np.testing.assert_array_equal(a.q, b.q)
    ideal = simulate_compiled(short, "index", "lqr", dt=DT)
    assert np.max(np.abs(a.q - ideal.q)) > 1e-3


@pytest.fixture(scope="module")
def resting():
    """The index finger holding still at its start pose (start = end), without gravity."""
    sc = scenario_from_dict(
        {
            "simulation": {"tf": 6.0, "gravity": 0.0},
            "fingers": {"index": {"trajectory": {"end": [0.065, 0.080]}}},
        }
    )
    q0 = scenario_reference(sc, "index")(np.array([0.0]))[0][0]
    return scenario_from_dict(
        {
            "simulation": {"tf": 6.0, "gravity": 0.0},
            "fingers": {"index": {"trajectory": {"end": [0.065, 0.080]}, "initial_q": q0.tolist()}},
        }
    )


def test_constant_disturbance_gives_the_closed_form_steady_state_error(resting):
    # PD through the model: M (ddq_d - ddq) = M (Kp e + Kd de) + d, so at rest e_ss = -(M(q)^-1 d) / Kp.
    d = 1e-5  # N m on every joint
    res = simulate_compiled(resting, "index", "pd", dt=DT, conditions=Conditions(disturbance=Disturbance(d)))
    finger = resting.fingers["index"].finger
    q = res.q[-1]
    e_ss = -np.linalg.solve(mass_matrix(finger, q), np.full(3, d)) / resting.pd.kp
    np.testing.assert_allclose(res.e[-1], e_ss, rtol=1e-6)
    assert np.max(np.abs(e_ss)) > 1e-4  # a visible error
    # the PID's integral removes it
    pid = simulate_compiled(resting, "index", "pid", dt=DT, conditions=Conditions(disturbance=Disturbance(d)))
    assert np.max(np.abs(pid.e[-1])) < 0.1 * np.max(np.abs(e_ss))  # decays as exp(-0.5 t): 5 % at 6 s


def test_sensor_noise_enters_the_torque_with_its_statistics(short):
    # The model-free PID with kp only (ki = kd = 0): tau - kp (q_d - q) = -kp n_q exactly, n_q ~ N(0, sigma^2).
    sigma = 2e-3
    zero = [0.0, 0.0, 0.0]
    sc = scenario_from_dict(
        {"simulation": {"tf": 2.0, "dt_out": DT}, "controllers": {"pid_torque": {"index": {"ki": zero, "kd": zero}}}}
    )
    kp = np.array(sc.pid_torque["index"].kp)
    res = simulate_compiled(sc, "index", "pid_torque", dt=DT, conditions=sampled(sensor=SensorNoise(sigma, 0.0, 7)))
    noise = -(res.tau - kp * res.e) / kp
    N = noise.size
    assert abs(noise.mean()) < 4 * sigma / np.sqrt(N)
    assert noise.std() == pytest.approx(sigma, rel=0.03)  # 6000 samples: the estimate's spread is 0.9 %
    lag1 = np.corrcoef(noise[1:].ravel(), noise[:-1].ravel())[0, 1]
    assert abs(lag1) < 0.05  # white: a fresh draw each sample
    # and the rate noise through kd alone
    gains = {"kp": [0.0, 0.0], "ki": [0.0, 0.0], "kd": [0.01, 0.01]}
    sc = scenario_from_dict({"simulation": {"tf": 2.0, "dt_out": DT}, "controllers": {"pid_torque": {"thumb": gains}}})
    res = simulate_compiled(sc, "thumb", "pid_torque", dt=DT, conditions=sampled(sensor=SensorNoise(0.0, 0.05, 7)))
    noise = -(res.tau - 0.01 * res.de) / 0.01
    assert noise.std() == pytest.approx(0.05, rel=0.04)


def test_noise_is_reproducible_per_seed_and_independent_of_threads(short):
    cond = [sampled(sensor=SensorNoise(1e-3, 1e-2, s)) for s in range(6)]
    one = [simulate_compiled(short, "thumb", "pid", dt=DT, conditions=c) for c in cond]
    assert not np.array_equal(one[0].q, one[1].q)
    np.testing.assert_array_equal(simulate_compiled(short, "thumb", "pid", dt=DT, conditions=cond[0]).q, one[0].q)
    batch = simulate_batch(
        [BatchRun(short, "thumb", "pid", conditions=c) for c in cond], dt=DT, keep_trajectories=True, workers=2
    )
    for a, b in zip(one, batch.trajectories):
        np.testing.assert_array_equal(b.q, a.q)


def test_sampled_control_needs_a_rate_and_the_adaptive_route_refuses_it(short):
    with pytest.raises(SmarthandError, match="needs sampled-data control"):
        Conditions(sensor=SensorNoise(q_noise=1e-3))
    sc = scenario_from_dict({"conditions": {"control": {"rate": 500.0}}})
    with pytest.raises(SmarthandError, match="conditions.control.rate: sampled-data control .* compiled engine only"):
        simulate_scenario(sc, "thumb", "pid")
    with pytest.raises(SmarthandError, match="`conditions` must be a Conditions or None, got dict"):
        simulate_compiled(short, "thumb", "pid", conditions={"rate": 5})


def test_control_period_sets_the_step():
    sc = scenario_from_dict({"simulation": {"tf": 1.0}})  # output every 10 ms
    res = simulate_compiled(sc, "thumb", "lqr", dt=DT, conditions=sampled(rate=300.0))
    assert res.info["step_s"] <= DT and (1 / 300.0) / res.info["step_s"] == pytest.approx(4, abs=1e-9)


def test_step_divides_the_control_period_and_the_output_sampling():
    from smarthand.simulation.grid import control_step as _run_step

    c = sampled(rate=1000.0)
    assert _run_step(1e-3, c, 0.01, False) == pytest.approx(1e-3)
    h = _run_step(1e-3, c, 3.5e-4, False)  # a 0.7 s motion time-scaled from 20 s: samples every 20 steps of 50 us
    assert h == pytest.approx(5e-5) and (1e-3 / h) == pytest.approx(20) and 3.5e-4 / h == pytest.approx(7)
    with pytest.raises(SmarthandError, match=r"conditions.control.rate: no RK4 step <= 0.001 s divides both"):
        _run_step(1e-3, sampled(rate=1000.0 * np.pi), 0.01, False)
    with pytest.raises(SmarthandError, match="`sampling` 'zoh' samples every step; it cannot be combined"):
        _run_step(1e-3, c, 0.01, True)


def test_adaptive_route_refuses_bad_limits():
    from smarthand.simulation import simulate

    sc = scenario_from_dict({"simulation": {"tf": 0.1}})
    ref = scenario_reference(sc, "thumb")
    from smarthand.control import make_controller

    args = dict(t0=0.0, tf=0.1, q0=[0, 0], dq0=[0, 0], g=9.81)
    ctrl = make_controller("pid", sc, "thumb")
    with pytest.raises(SmarthandError, match=r"`torque_limit` must be a positive number or inf \[N m\], got -1"):
        simulate(sc.fingers["thumb"].finger, ctrl, ref, torque_limit=-1, **args)
    with pytest.raises(SmarthandError, match="`disturbance` must be a Disturbance or None, got float"):
        simulate(sc.fingers["thumb"].finger, ctrl, ref, disturbance=0.1, **args)
