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
