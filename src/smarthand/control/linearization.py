r"""Feedback linearization to a double integrator in the tracking error (eqs. 24-34).

With :math:`e = q_d - q` and the torque

.. math:: \tau = M(q)\,(\ddot q_d - u) + N(q, \dot q) \qquad \text{(eqs. 32, 40)}

the plant :math:`M\ddot q + N = \tau` gives :math:`\ddot e = u` exactly, so
:math:`x = [e, \dot e]` obeys :math:`\dot x = A x + B u` with
:math:`A = [[0, I], [0, 0]]`, :math:`B = [[0], [I]]` (eq. 33). Every
feedback-linearized controller chooses only the outer-loop input ``u``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smarthand.dynamics.finger_dynamics import finger_mass_matrix_and_bias
from smarthand.models.finger import Finger

__all__ = ["error_dynamics", "computed_torque"]


def error_dynamics(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The Brunovsky double integrator ``(A, B)`` of an ``n``-joint finger (eq. 33).

    Parameters
    ----------
    n : int
        Number of joints.

    Returns
    -------
    A : ndarray, shape (2n, 2n)
    B : ndarray, shape (2n, n)
    """
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    B = np.vstack([np.zeros((n, n)), np.eye(n)])
    return A, B


def computed_torque(
    finger: Finger,
    q: NDArray[np.float64],
    dq: NDArray[np.float64],
    ddq_d: NDArray[np.float64],
    u: NDArray[np.float64],
    *,
    g: float,
) -> NDArray[np.float64]:
    """Torque :math:`\\tau = M(q)(\\ddot q_d - u) + N(q, \\dot q)` [N m] (eq. 32).

    Parameters
    ----------
    finger : Finger
        The controller's model of the plant.
    q, dq : ndarray, shape (n,)
        Measured joint angles [rad] and rates [rad/s].
    ddq_d : ndarray, shape (n,)
        Desired joint accelerations [rad/s^2].
    u : ndarray, shape (n,)
        Outer-loop input, the commanded error acceleration [rad/s^2].
    g : float or array_like of shape (3,)
        Gravity the controller's model assumes: its magnitude along -y of a planar finger's plane [m/s^2], or
        the vector in the finger's base frame (`smarthand.models.Scenario.gravity_vector`).
    """
    M, N = finger_mass_matrix_and_bias(finger, q, dq, gravity=g)
    return M @ (ddq_d - u) + N
