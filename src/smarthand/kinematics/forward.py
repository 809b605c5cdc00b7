r"""Forward kinematics of planar serial fingers (eqs. 8-9, 12, 17).

With absolute link angles :math:`\phi_k = q_1 + \dots + q_k`, the fingertip is

.. math:: p = b + \sum_k L_k [\cos\phi_k, \sin\phi_k]^T,

and column ``j`` of the Jacobian :math:`J = \partial p / \partial q` is
:math:`\sum_{k \ge j} L_k [-\sin\phi_k, \cos\phi_k]^T`. All functions accept
a batch of configurations, shape (..., n).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError
from smarthand.models.finger import Finger

__all__ = ["forward_kinematics", "link_points", "jacobian", "jacobian_dot", "coupled_jacobian"]


def _joints(finger: Finger, q: ArrayLike, name: str = "q") -> NDArray[np.float64]:
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != finger.n_joints:
        raise SmarthandError(
            f"`{name}` must have shape (..., {finger.n_joints}) for finger {finger.name!r}, got {q.shape}"
        )
    return q


def link_points(finger: Finger, q: ArrayLike) -> NDArray[np.float64]:
    """Positions of the base, every joint and the fingertip [m].

    Parameters
    ----------
    finger : Finger
    q : array_like, shape (..., n)
        Joint angles [rad].

    Returns
    -------
    points : ndarray, shape (..., n + 1, 2)
    """
    q = _joints(finger, q)
    phi = np.cumsum(q, axis=-1)
    L = np.asarray(finger.lengths)
    steps = np.stack([L * np.cos(phi), L * np.sin(phi)], axis=-1)
    base = np.broadcast_to(np.asarray(finger.base), q.shape[:-1] + (1, 2))
    return np.concatenate([base, base + np.cumsum(steps, axis=-2)], axis=-2)


def forward_kinematics(finger: Finger, q: ArrayLike) -> NDArray[np.float64]:
    """Fingertip position (eqs. 8-9, 17).

    Parameters
    ----------
    finger : Finger
    q : array_like, shape (..., n)
        Joint angles [rad].

    Returns
    -------
    p : ndarray, shape (..., 2)
        Fingertip position ``(X, Y)`` [m].
    """
    q = _joints(finger, q)
    phi = _cumulative(q)
    L = np.asarray(finger.lengths)
    return np.asarray(finger.base) + np.stack([_total(L * np.cos(phi)), _total(L * np.sin(phi))], axis=-1)


# NumPy's cumsum and sum along a short last axis cost ~5 us each on a few hundred rows; the same sums, left to
# right as NumPy does them, column by column cost a fraction of that


def _cumulative(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """``np.cumsum(q, axis=-1)``, the same sums, column by column."""
    out = np.empty(np.shape(q))
    out[..., 0] = q[..., 0]
    for k in range(1, q.shape[-1]):
        out[..., k] = out[..., k - 1] + q[..., k]
    return out


def _total(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``x.sum(-1)``, the same sums (left to right), column by column."""
    out = x[..., 0].copy()
    for k in range(1, x.shape[-1]):
        out += x[..., k]
    return out


def jacobian(finger: Finger, q: ArrayLike) -> NDArray[np.float64]:
    """Fingertip Jacobian :math:`J = \\partial p/\\partial q` (eq. 12).

    Parameters
    ----------
    finger : Finger
    q : array_like, shape (..., n)
        Joint angles [rad].

    Returns
    -------
    J : ndarray, shape (..., 2, n)
        [m/rad].
    """
    q = _joints(finger, q)
    phi = np.cumsum(q, axis=-1)
    L = np.asarray(finger.lengths)
    # reverse cumulative sums: column j sums links k >= j
    jx = -np.flip(np.cumsum(np.flip(L * np.sin(phi), -1), -1), -1)
    jy = np.flip(np.cumsum(np.flip(L * np.cos(phi), -1), -1), -1)
    return np.stack([jx, jy], axis=-2)


def jacobian_dot(finger: Finger, q: ArrayLike, dq: ArrayLike) -> NDArray[np.float64]:
    """Time derivative of the Jacobian, :math:`\\dot J(q, \\dot q)` (eq. 15).

    Parameters
    ----------
    finger : Finger
    q, dq : array_like, shape (..., n)
        Joint angles [rad] and rates [rad/s].

    Returns
    -------
    dJ : ndarray, shape (..., 2, n)
        [m/(rad s)].
    """
    q = _joints(finger, q)
    dq = _joints(finger, dq, "dq")
    phi = np.cumsum(q, axis=-1)
    dphi = np.cumsum(dq, axis=-1)
    L = np.asarray(finger.lengths)
    djx = -np.flip(np.cumsum(np.flip(L * np.cos(phi) * dphi, -1), -1), -1)
    djy = -np.flip(np.cumsum(np.flip(L * np.sin(phi) * dphi, -1), -1), -1)
    return np.stack([djx, djy], axis=-2)


def coupled_jacobian(finger: Finger, q: ArrayLike) -> NDArray[np.float64]:
    r"""Jacobian with respect to the independent coordinates, :math:`J S`.

    Parameters
    ----------
    finger : Finger
    q : array_like, shape (..., n)
        Joint angles [rad].

    Returns
    -------
    J_theta : ndarray, shape (..., 2, k)
        [m/rad], ``k = finger.n_independent``.
    """
    return jacobian(finger, q) @ finger.coupling_matrix
