"""Closed forms shared by the test modules (``from oracles import ...``)."""

import numpy as np
from scipy.linalg import expm, solve_continuous_lyapunov


def pid_ise(gains, e0, T):
    """sum_j int_0^T e_j^2 dt of the feedback-linearized PID on a perfect model [rad^2 s].

    There e(t) = e(0) eps(t) whatever the motion: x = [z, e, de], x' = A x, x(0) = [0, e0, 0], and the
    integral is x0' (W - e^(A'T) W e^(AT)) x0 with A' W + W A = -C'C, C = [0, 1, 0].
    """
    kp, ki, kd = gains
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-ki, -kp, -kd]])
    C = np.array([[0.0, 1.0, 0.0]])
    W = solve_continuous_lyapunov(A.T, -C.T @ C)
    E = expm(A * T)
    return float(np.sum(np.asarray(e0) ** 2) * (W - E.T @ W @ E)[1, 1])


def pid_poles(kp, ki, kd):
    """Poles of the feedback-linearized PID's error dynamics: the roots of s^3 + kd s^2 + kp s + ki."""
    return np.roots([1.0, kd, kp, ki])


def pid_overshoot_pct(kp, ki, kd, *, horizon=60.0):
    """Overshoot [%] of the PID's error from e(0) = 1, e'(0) = 0 (and a zero integral), by numerical integration.

    The error obeys e''' + kd e'' + kp e' + ki e = 0 (the derivative of e'' + kd e' + kp e + ki int e = 0),
    so e''(0) = -kp. A dense `solve_ivp` (rtol 1e-12) locates every extremum (e' = 0) as an event; the
    overshoot is the largest of -e there, in percent of e(0).
    """
    from scipy.integrate import solve_ivp

    def rhs(t, x):
        return [x[1], x[2], -ki * x[0] - kp * x[1] - kd * x[2]]

    def extremum(t, x):
        return x[1]

    sol = solve_ivp(
        rhs,
        (0.0, horizon),
        [1.0, 0.0, -kp],
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        events=extremum,
        dense_output=True,
    )
    assert sol.success, sol.message
    e = np.concatenate([sol.y_events[0][:, 0], [sol.y[0, -1]]])
    return 100.0 * max(0.0, -float(e.min()))
