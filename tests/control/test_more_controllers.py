"""The infinite-time LQR and the computed-torque PD against their closed forms and limits."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from smarthand.control import error_dynamics, lqr_infinite_gain, lqr_riccati, pd_gain
from smarthand.simulation import simulate_compiled, simulate_scenario

LINEAR_ORACLE_ATOL = 1e-8  # rad: as for the paper's controllers (tests/simulation/test_closed_loop.py)


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_infinite_time_gain_solves_the_algebraic_riccati_equation(paper, finger):
    w = paper.lqr[finger]
    n = w.R.shape[0]
    A, B = error_dynamics(n)
    K = lqr_infinite_gain(paper, finger)
    assert np.all(np.linalg.eigvals(A - B @ K).real < 0)  # stabilizing (index: even with its indefinite Q)
    # the gain is the limit of the finite-horizon gain away from tf (20 s is long: the slowest mode is 0.52 1/s)
    K0 = lqr_riccati(paper, finger).K_at(0.0)
    assert np.linalg.norm(K0 - K) / np.linalg.norm(K) < 1e-6


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_infinite_time_lqr_error_is_the_linear_closed_loop(short_paper, finger):
    res = simulate_scenario(short_paper, finger, "lqr_inf")
    n = res.q.shape[1]
    A, B = error_dynamics(n)
    Acl = A - B @ lqr_infinite_gain(short_paper, finger)
    x0 = np.concatenate([res.e[0], res.de[0]])
    sol = solve_ivp(
        lambda t, x: Acl @ x, (res.t[0], res.t[-1]), x0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=res.t
    )
    np.testing.assert_allclose(res.e, sol.y[:n].T, atol=LINEAR_ORACLE_ATOL)


@pytest.mark.parametrize("route", ["scipy", "compiled"])
@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_pd_on_a_perfect_model_is_the_critically_damped_response(short_paper, finger, route):
    # kp = w^2, kd = 2 w with w = 10 rad/s: e(t) = e0 (1 + w t) exp(-w t) from de(0) = 0
    kp, kd = short_paper.pd.kp, short_paper.pd.kd
    w = np.sqrt(kp)
    assert kd == pytest.approx(2 * w)
    sim = simulate_compiled if route == "compiled" else simulate_scenario
    res = sim(short_paper, finger, "pd")
    e_exact = res.e[0] * ((1 + w * res.t) * np.exp(-w * res.t))[:, None]
    np.testing.assert_allclose(res.e, e_exact, atol=LINEAR_ORACLE_ATOL if route == "scipy" else 1e-7)
    np.testing.assert_array_equal(pd_gain(short_paper, finger)[:, : res.q.shape[1]], kp * np.eye(res.q.shape[1]))


def test_torque_pid_on_one_link_is_the_third_order_closed_form():
    # One link without gravity: J q'' = tau with J = I + m r^2, so for a constant q_d the model-free PID
    # gives J e''' = -(kp e' + ki e + kd e''): x = [int e, e, de] follows x' = A x exactly.
    from scipy.linalg import expm

    from smarthand.control.controllers import DirectTorque, PIDOuterLoop
    from smarthand.models import Finger
    from smarthand.simulation import simulate

    finger = Finger(
        name="one", lengths=(0.04,), masses=(0.043,), inertias=(6e-6,), com=(0.02,), joint_limits=((-3.0, 3.0),)
    )
    J = 6e-6 + 0.043 * 0.02**2
    kp, ki, kd = 0.03, 0.1, 0.002  # N m/rad, N m/(rad s), N m s/rad
    q_d = 0.5

    def reference(t):
        shape = np.shape(t) + (1,)
        return np.full(shape, q_d), np.zeros(shape), np.zeros(shape)

    ctrl = DirectTorque("pid_torque", PIDOuterLoop(kp, ki, kd, 1))
    res = simulate(finger, ctrl, reference, t0=0.0, tf=2.0, q0=[0.0], dq0=[0.0], g=0.0, dt_out=0.01)
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-ki / J, -kp / J, -kd / J]])
    z, e, de = np.array([expm(A * t) @ [0.0, q_d, 0.0] for t in res.t]).T
    np.testing.assert_allclose(res.e[:, 0], e, atol=LINEAR_ORACLE_ATOL)
    # and the torque is the PID's output itself, no model: tau = kp e + ki int e + kd de
    np.testing.assert_allclose(res.tau[:, 0], kp * e + ki * z + kd * de, rtol=0, atol=1e-9 * np.max(np.abs(res.tau)))
    assert np.max(np.abs(e)) > 0.1 and np.min(e) < 0  # a response that overshoots, not a rest
