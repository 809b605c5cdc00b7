r"""The internal forces of a multi-finger grasp: normal-force set-points that balance, friction for the rest.

A grasp of :math:`m` point contacts with friction (positions :math:`p_i`, inward unit normals :math:`n_i`,
tangents :math:`t_{i1}, t_{i2}`) holds an object without moving it when the contact forces
:math:`f_i = \lambda_i n_i + \beta_{i1} t_{i1} + \beta_{i2} t_{i2}` have no net wrench about the object's centre
:math:`c`:

.. math:: \sum_i f_i = 0, \qquad \sum_i (p_i - c) \times f_i = 0,

each inside its friction cone. `internal_forces` solves the linear programme (SciPy's HiGHS)

.. math:: \max\; s - 10^{-3} \sum_i (|\beta_{i1}| + |\beta_{i2}|) \quad \text{s.t. the balance above}, \quad
          s \le \lambda_i \le 1, \quad |\beta_{i1}| + |\beta_{i2}| \le \mu\,\lambda_i :

the most even normal forces (the smallest as large as it can be against the largest) that balance with at most
the friction :math:`\mu` (a pyramid inside the cone of that coefficient), and among those the least friction. It
is solved first with :math:`\mu = 0`: where the normals alone balance with the smallest force at least a
quarter of the largest (two opposite pads; pads round a ball whose normals span the origin), that is the answer
and no friction is asked — friction left unused is what holds the object's weight. Otherwise it is solved with
the friction given. The normal forces, scaled to the largest, are the fingers' set-points' shares. The weight is
left out of the balance: it is carried by friction once the support is removed, and whether it is, is what the
grasp run measures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError

__all__ = ["InternalForces", "internal_forces"]

#: The smallest share (against the largest) at which the normals alone are an answer.
_EVEN_ENOUGH = 0.25


@dataclass(frozen=True, eq=False)
class InternalForces:
    """The solution of `internal_forces`.

    Attributes
    ----------
    shares : ndarray, shape (m,)
        Each contact's normal force over the largest, in (0, 1].
    friction_needed : ndarray, shape (m,)
        Each contact's tangential over normal force in the balance (the L1 norm of the two tangential components).
    tangential : ndarray, shape (m, 3)
        The tangential forces, in units of the largest normal force.
    """

    shares: NDArray[np.float64]
    friction_needed: NDArray[np.float64]
    tangential: NDArray[np.float64]


def _tangents(n: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    a = np.eye(3)[int(np.argmin(np.abs(n)))]
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def internal_forces(points: ArrayLike, normals: ArrayLike, centre: ArrayLike, friction: float) -> InternalForces:
    """Normal-force shares and the friction that make a grasp's contact forces balance (module docstring).

    Parameters
    ----------
    points : array_like, shape (m, 3)
        Contact points [m].
    normals : array_like, shape (m, 3)
        Inward normals (the directions the fingers push; normalised here).
    centre : array_like, shape (3,)
        The point moments are taken about (the object's centre) [m].
    friction : float
        The friction coefficient the balance may use at each contact, >= 0.

    Returns
    -------
    InternalForces

    Raises
    ------
    SmarthandError
        If no contact forces with positive normal components balance within `friction` (e.g. every finger
        pushing one way).
    """
    from scipy.optimize import linprog  # here: SciPy's optimize costs a command that plans nothing 0.3 s

    p = np.asarray(points, dtype=float)
    n = np.asarray(normals, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape != n.shape or len(p) < 2:
        raise SmarthandError(
            f"`points` and `normals` must both have shape (m, 3) with m >= 2, got {p.shape} and {n.shape}"
        )
    length = np.linalg.norm(n, axis=1)
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(n)) and np.all(length > 0)):
        raise SmarthandError("`points` and `normals` must be finite, each normal nonzero")
    friction = float(friction)
    if not (np.isfinite(friction) and friction >= 0):
        raise SmarthandError(f"`friction` must be finite and >= 0, got {friction!r}")
    n = n / length[:, None]
    m = len(p)
    r = p - np.asarray(centre, dtype=float).reshape(3)
    # variables: lambda_i (m), beta+_ik and beta-_ik (4 m), s
    basis = [_tangents(n[i]) for i in range(m)]
    columns = [np.concatenate([n[i], np.cross(r[i], n[i])]) for i in range(m)]
    for sign in (1.0, -1.0):
        for i in range(m):
            for t in basis[i]:
                columns.append(sign * np.concatenate([t, np.cross(r[i], t)]))
    A_eq = np.hstack([np.array(columns).T, np.zeros((6, 1))])

    def most_even(mu: float):
        A_ub = np.zeros((2 * m, 5 * m + 1))
        for i in range(m):
            A_ub[i, i], A_ub[i, -1] = -1.0, 1.0  # s <= lambda_i
            A_ub[m + i, i] = -mu  # sum |beta_i| <= mu lambda_i
            for part in (m + 2 * i, m + 2 * i + 1, 3 * m + 2 * i, 3 * m + 2 * i + 1):
                A_ub[m + i, part] = 1.0
        cost = np.concatenate([np.zeros(m), np.full(4 * m, 1e-3), [-1.0]])
        bounds = [(0.0, 1.0)] * m + [(0.0, None)] * (4 * m) + [(0.0, 1.0)]
        sol = linprog(cost, A_ub=A_ub, b_ub=np.zeros(2 * m), A_eq=A_eq, b_eq=np.zeros(6), bounds=bounds,
                      method="highs")  # fmt: skip
        return sol if sol.status == 0 and sol.x[-1] >= 1e-9 else None

    sol = most_even(0.0)  # the normals alone, if they balance evenly enough
    if sol is None or sol.x[-1] < _EVEN_ENOUGH:
        sol = most_even(friction) or sol
    if sol is None:
        raise SmarthandError(
            f"the {m} contacts cannot balance within friction {friction:g}: no contact forces pushing into the "
            "object have zero net wrench"
        )
    lam = sol.x[:m]
    beta = sol.x[m : 3 * m].reshape(m, 2) - sol.x[3 * m : 5 * m].reshape(m, 2)
    tangential = np.array([beta[i, 0] * basis[i][0] + beta[i, 1] * basis[i][1] for i in range(m)])
    top = lam.max()
    return InternalForces(lam / top, np.abs(beta).sum(axis=1) / lam, tangential / top)
