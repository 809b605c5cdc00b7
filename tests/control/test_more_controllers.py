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
