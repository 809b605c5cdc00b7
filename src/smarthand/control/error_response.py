r"""Closed-form tracking-error responses under perfect feedback linearization.

With :math:`\ddot e = u` exactly, each controller's error obeys a linear ODE.
For the PID, with :math:`z = \int e\,dt`, every joint obeys

.. math:: \dddot z + K_D \ddot z + K_P \dot z + K_I z = 0,

with characteristic polynomial :math:`s^3 + K_D s^2 + K_P s + K_I`
(paper gains: roots :math:`-99.0` and :math:`-0.49995 \pm 0.87187j`, a
lightly damped pair, :math:`\zeta \approx 0.50`, hence the overshoot and
oscillation of figures 5-6). From :math:`e(0) = e_0`, :math:`\dot e(0) = 0`,
:math:`z(0) = 0` the response is :math:`e(t) = e_0\,\epsilon(t)` with a shape
:math:`\epsilon` common to every joint, so the overshoot in percent is the same
for every joint.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["pid_error_matrix", "pid_error_response", "pid_overshoot_pct", "pid_poles"]


def pid_error_matrix(kp: float, ki: float, kd: float) -> NDArray[np.float64]:
    """State matrix of ``[z, e, de]`` for one joint under PID.

    Parameters
    ----------
    kp : float
        Proportional gain :math:`K_P` [1/s^2].
    ki : float
        Integral gain :math:`K_I` [1/s^3].
    kd : float
        Derivative gain :math:`K_D` [1/s].

    Returns
    -------
    A : ndarray, shape (3, 3)
        :math:`\\dot x = A x` for :math:`x = [z, e, \\dot e]`.
    """
    return np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-ki, -kp, -kd]])


def pid_poles(kp: float, ki: float, kd: float) -> NDArray[np.complex128]:
    """Roots of :math:`s^3 + K_D s^2 + K_P s + K_I`.

    Parameters
    ----------
    kp : float
        Proportional gain :math:`K_P` [1/s^2].
    ki : float
        Integral gain :math:`K_I` [1/s^3].
    kd : float
        Derivative gain :math:`K_D` [1/s].

    Returns
    -------
    poles : ndarray of complex, shape (3,)
        [1/s].
    """
    return np.roots([1.0, kd, kp, ki])


def pid_error_response(
    kp: float, ki: float, kd: float, e0: ArrayLike, de0: ArrayLike, t: ArrayLike
) -> NDArray[np.float64]:
    """Exact error :math:`e(t)` per joint, with ``z(0) = 0``.

    Parameters
    ----------
    kp : float
        Proportional gain :math:`K_P` [1/s^2].
    ki : float
        Integral gain :math:`K_I` [1/s^3].
    kd : float
        Derivative gain :math:`K_D` [1/s].
    e0 : array_like, shape (n,)
        Initial error of each joint [rad].
    de0 : array_like, shape (n,)
        Initial error rate of each joint [rad/s].
    t : array_like
        Times [s]; the initial condition holds at its first element.

    Returns
    -------
    e : ndarray, shape ``t.shape + (n,)``
        [rad].
    """
    t = np.asarray(t, dtype=float)
    e0 = np.atleast_1d(np.asarray(e0, dtype=float))
    de0 = np.atleast_1d(np.asarray(de0, dtype=float))
    from scipy.linalg import expm  # SciPy's submodules load on use: a compiled run never pays for them

    A = pid_error_matrix(kp, ki, kd)
    x0 = np.stack([np.zeros_like(e0), e0, de0])  # (3, n)
    Phi = expm(A * (t.ravel() - t.flat[0])[:, None, None]) if t.size else np.zeros((0, 3, 3))
    return (Phi[:, 1, :] @ x0).reshape(t.shape + e0.shape)


def pid_overshoot_pct(kp: float, ki: float, kd: float, *, horizon: float = 60.0) -> float:
    r"""Overshoot [%] of the error from :math:`e(0)=1`, :math:`\dot e(0)=0`, :math:`z(0)=0`.

    The largest value of :math:`-e(t)` on ``[0, horizon]``, found by a dense
    scan (the exact propagator over 6001 evenly spaced times, 0.01 s apart at
    the default horizon) refined with a bounded scalar minimisation.

    Parameters
    ----------
    kp : float
        Proportional gain :math:`K_P` [1/s^2].
    ki : float
        Integral gain :math:`K_I` [1/s^3].
    kd : float
        Derivative gain :math:`K_D` [1/s].
    horizon : float
        End of the scanned interval [s].

    Returns
    -------
    overshoot : float
        [%]; 0 if the error stays non-negative on the scanned grid.
    """
    from scipy.linalg import expm
    from scipy.optimize import minimize_scalar

    A = pid_error_matrix(kp, ki, kd)
    x0 = np.array([0.0, 1.0, 0.0])

    def e(t: float) -> float:
        return float((expm(A * t) @ x0)[1])

    ts = np.linspace(0.0, horizon, 6001)
    step = expm(A * (ts[1] - ts[0]))  # one exponential, then exact propagation over the uniform grid
    x = np.empty((len(ts), 3))
    x[0] = x0
    for k in range(1, len(ts)):
        x[k] = step @ x[k - 1]
    vals = x[:, 1]
    i = int(np.argmin(vals))
    if vals[i] >= 0:
        return 0.0
    lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
    res = minimize_scalar(e, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
    return 100.0 * max(0.0, -min(res.fun, vals[i]))
