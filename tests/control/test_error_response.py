"""The PID's closed-form error dynamics."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import oracles
from smarthand.control import pid_error_response, pid_overshoot_pct, pid_poles


def test_poles_of_paper_gains():
    p = np.sort_complex(pid_poles(100, 100, 100))
    expected = np.sort_complex(oracles.pid_poles(100, 100, 100))  # np.roots of s^3 + kd s^2 + kp s + ki
    # s^3 + 100 s^2 + 100 s + 100: a fast real pole and a pair with damping ratio ~0.5
    assert p[0].real == pytest.approx(expected[0].real, abs=1e-6)
    pair = p[1]
    zeta = -pair.real / abs(pair)
    assert zeta == pytest.approx(-expected[1].real / abs(expected[1]), abs=1e-3)
    np.testing.assert_allclose(np.poly(p).real, [1, 100, 100, 100], rtol=1e-12)


def test_response_matches_ode():
    # z''' + kd z'' + kp z' + ki z = 0 with e = z', integrated independently by solve_ivp.
    kp, ki, kd = 100.0, 100.0, 100.0
    t = np.linspace(0, 10, 101)
    sol = solve_ivp(
        lambda _, x: [x[1], x[2], -ki * x[0] - kp * x[1] - kd * x[2]],
        (0, 10),
        [0, 1.0, 0.0],
        method="Radau",
        rtol=1e-12,
        atol=1e-14,
        t_eval=t,
    )
    np.testing.assert_allclose(pid_error_response(kp, ki, kd, [1.0], [0.0], t)[:, 0], sol.y[1], atol=1e-9)


def test_overshoot_value_and_limits():
    # the oracle integrates e''' + kd e'' + kp e' + ki e = 0 (solve_ivp, rtol 1e-12) and reads -e at its extrema
    assert pid_overshoot_pct(100, 100, 100) == pytest.approx(oracles.pid_overshoot_pct(100, 100, 100), abs=1e-8)
    # without integral action and with critical damping (kd^2 = 4 kp), no overshoot
    assert pid_overshoot_pct(100, 0, 20) == 0.0
