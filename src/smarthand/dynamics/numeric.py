r"""Numeric equations of motion of a finger, generated from the symbolic derivation.

Free functions in the Pinocchio style, model first:
``mass_matrix(finger, q)``, ``coriolis(finger, q, dq)``, ``gravity_vector(finger, q)``,
``inverse_dynamics(finger, q, dq, ddq)`` (:math:`\tau`) and
``forward_dynamics(finger, q, dq, tau)`` (:math:`\ddot q`), eqs. 22-25.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import as_array
from smarthand.models.finger import Finger
from smarthand.models.spatial import STANDARD_GRAVITY  # gravity used when none is given [m/s^2]

__all__ = [
    "STANDARD_GRAVITY",
    "mass_matrix",
    "mass_matrix_and_bias",
    "coriolis",
    "gravity_vector",
    "nonlinear_terms",
    "inverse_dynamics",
    "forward_dynamics",
    "kinetic_energy",
    "potential_energy",
]


@lru_cache(maxsize=8)
def _compiled(n: int) -> dict[str, Callable]:
    import sympy as sp  # only here: the compiled route never loads SymPy

    from smarthand.dynamics.symbolic import derive_dynamics

    d = derive_dynamics(n)
    args = (*d.q, *d.dq, *d.parameters)
    return {
        name: sp.lambdify(args, expr, modules="numpy", cse=True)
        for name, expr in (("M", d.M), ("C", d.C), ("G", d.G), ("V", d.V), ("MN", [d.M, d.C + d.G]))
    }


def _params(finger: Finger, g: float) -> tuple[float, ...]:
    return (*finger.lengths, *finger.masses, *finger.inertias, *finger.com, float(g))


def _state(finger: Finger, q: ArrayLike, dq: ArrayLike | None = None) -> tuple:
    n = finger.n_joints
    q = as_array(q, "q", (n,))
    dq = np.zeros(n) if dq is None else as_array(dq, "dq", (n,))
    return (*q, *dq)


def mass_matrix(finger: Finger, q: ArrayLike) -> NDArray[np.float64]:
    """Inertia matrix :math:`M(q)` (eq. 22).

    Parameters
    ----------
    finger : Finger
    q : array_like, shape (n,)
        Joint angles [rad].

    Returns
    -------
    M : ndarray, shape (n, n)
        Symmetric positive definite [kg m^2].
    """
    return np.asarray(_compiled(finger.n_joints)["M"](*_state(finger, q), *_params(finger, 0.0)), dtype=float)


def coriolis(finger: Finger, q: ArrayLike, dq: ArrayLike) -> NDArray[np.float64]:
    """Coriolis/centripetal vector :math:`C(q, \\dot q)` (eq. 22).

    Parameters
    ----------
    finger : Finger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].

    Returns
    -------
    C : ndarray, shape (n,)
        [N m].
    """
    return np.asarray(_compiled(finger.n_joints)["C"](*_state(finger, q, dq), *_params(finger, 0.0)), dtype=float)[:, 0]


def gravity_vector(finger: Finger, q: ArrayLike, *, g: float = STANDARD_GRAVITY) -> NDArray[np.float64]:
    """Gravity vector :math:`G(q)` (eq. 22).

    Parameters
    ----------
    finger : Finger
    q : array_like, shape (n,)
        Joint angles [rad].
    g : float
        Gravitational acceleration along :math:`-y` of the finger plane [m/s^2].

    Returns
    -------
    G : ndarray, shape (n,)
        [N m].
    """
    return np.asarray(_compiled(finger.n_joints)["G"](*_state(finger, q), *_params(finger, g)), dtype=float)[:, 0]


def nonlinear_terms(finger: Finger, q: ArrayLike, dq: ArrayLike, *, g: float = STANDARD_GRAVITY) -> NDArray[np.float64]:
    """:math:`N(q, \\dot q) = C(q, \\dot q) + G(q)` (eq. 23).

    Parameters
    ----------
    finger : Finger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].
    g : float
        Gravitational acceleration along :math:`-y` of the finger plane [m/s^2].

    Returns
    -------
    N : ndarray, shape (n,)
        [N m].
    """
    return coriolis(finger, q, dq) + gravity_vector(finger, q, g=g)


def mass_matrix_and_bias(
    finger: Finger, q: ArrayLike, dq: ArrayLike, *, g: float = STANDARD_GRAVITY
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:math:`M(q)` and :math:`N(q, \\dot q)` in one evaluation (the simulator's hot path).

    Parameters
    ----------
    finger : Finger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].
    g : float
        Gravitational acceleration along :math:`-y` of the finger plane [m/s^2].

    Returns
    -------
    M : ndarray, shape (n, n)
        [kg m^2].
    N : ndarray, shape (n,)
        [N m].
    """
    M, N = _compiled(finger.n_joints)["MN"](*_state(finger, q, dq), *_params(finger, g))
    return np.asarray(M, dtype=float), np.asarray(N, dtype=float)[:, 0]


def inverse_dynamics(
    finger: Finger, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike, *, g: float = STANDARD_GRAVITY
) -> NDArray[np.float64]:
    """Joint torques :math:`\\tau = M\\ddot q + C + G`.

    Parameters
    ----------
    finger : Finger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].
    ddq : array_like, shape (n,)
        Joint accelerations [rad/s^2].
    g : float
        Gravitational acceleration along :math:`-y` of the finger plane [m/s^2].

    Returns
    -------
    tau : ndarray, shape (n,)
        [N m].
    """
    ddq = as_array(ddq, "ddq", (finger.n_joints,))
    return mass_matrix(finger, q) @ ddq + nonlinear_terms(finger, q, dq, g=g)


def forward_dynamics(
    finger: Finger, q: ArrayLike, dq: ArrayLike, tau: ArrayLike, *, g: float = STANDARD_GRAVITY
) -> NDArray[np.float64]:
    """Joint accelerations :math:`\\ddot q = M^{-1}(\\tau - N)` (eq. 25).

    Parameters
    ----------
    finger : Finger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].
    tau : array_like, shape (n,)
        Joint torques [N m].
    g : float
        Gravitational acceleration along :math:`-y` of the finger plane [m/s^2].

    Returns
    -------
    ddq : ndarray, shape (n,)
        [rad/s^2].
    """
    tau = as_array(tau, "tau", (finger.n_joints,))
    M, N = mass_matrix_and_bias(finger, q, dq, g=g)
    return np.linalg.solve(M, tau - N)


def kinetic_energy(finger: Finger, q: ArrayLike, dq: ArrayLike) -> float:
    """Kinetic energy :math:`T = \\tfrac12 \\dot q^T M(q) \\dot q` [J].

    Parameters
    ----------
    finger : Finger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].

    Returns
    -------
    T : float
        [J].
    """
    dq = as_array(dq, "dq", (finger.n_joints,))
    return float(0.5 * dq @ mass_matrix(finger, q) @ dq)


def potential_energy(finger: Finger, q: ArrayLike, *, g: float = STANDARD_GRAVITY) -> float:
    """Potential energy :math:`V = \\sum_k m_k g\\, y_{c,k}` [J], zero at the height of joint 1.

    Parameters
    ----------
    finger : Finger
    q : array_like, shape (n,)
        Joint angles [rad].
    g : float
        Gravitational acceleration along :math:`-y` of the finger plane [m/s^2].

    Returns
    -------
    V : float
        [J].
    """
    return float(_compiled(finger.n_joints)["V"](*_state(finger, q), *_params(finger, g)))
