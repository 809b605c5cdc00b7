r"""Joint rates from fingertip rates through the Jacobian (eqs. 14-15).

For a coupled finger, :math:`q = S\theta` and the square map is
:math:`J_\theta = J S`: :math:`\dot\theta = J_\theta^{-1} v` and
:math:`\ddot\theta = J_\theta^{-1}(a - \dot J_\theta \dot\theta)`, then
:math:`\dot q = S\dot\theta`, :math:`\ddot q = S\ddot\theta`.

A spatial finger's :math:`J_\theta` is 3 x k with k <= 3 independent coordinates: for k = 3 it is square; for
k < 3 (a finger flexing in its own plane) the fingertip moves on a surface or curve and its velocity must lie
in the range of :math:`J_\theta`, which the least-squares solution then reproduces exactly (checked to a
relative 1e-8). More than three independent coordinates are redundant for a fingertip position and refused.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError
from smarthand.kinematics.forward import coupled_jacobian, jacobian_dot
from smarthand.kinematics.spatial import fingertip_jacobian, jacobian_dot_times_rate
from smarthand.models.finger import Finger
from smarthand.models.spatial import SpatialFinger

__all__ = ["joint_velocities", "joint_accelerations", "joint_rates", "SingularConfigurationError"]

#: Smallest admissible ratio of the singular values of J S; below it the
#: configuration is treated as singular (a straight finger, the reach boundary).
MIN_CONDITION_RATIO = 1e-8


class SingularConfigurationError(SmarthandError):
    """The Jacobian is singular or nearly so, and joint rates are undefined."""


def _solve(finger: Finger, q: NDArray[np.float64], rhs: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    return _cramer(_planar_inverse(finger, q, rhs, name), rhs)


def _planar_inverse(finger: Finger, q: NDArray[np.float64], rhs: NDArray[np.float64], name: str) -> tuple:
    """The entries ``(a, b, c, d)`` of :math:`J_\\theta` at `q` and its determinant, checked (and `rhs`'s shape)."""
    Jt = coupled_jacobian(finger, q)
    if rhs.shape != q.shape[:-1] + (2,):
        raise SmarthandError(f"`{name}` must have shape {q.shape[:-1] + (2,)} to match `q`, got {rhs.shape}")
    if Jt.shape[-2] != Jt.shape[-1]:
        raise SmarthandError(
            f"finger {finger.name!r} has {Jt.shape[-1]} independent coordinates; joint rates from fingertip "
            "rates need exactly 2 (use a coupling)"
        )
    # 2 x 2 in closed form (a batched SVD and LU cost ~1 us per matrix, this ~10 ns): with
    # F = |J|_F^2 = s1^2 + s2^2 and det = s1 s2, s1^2 = (F + sqrt(F^2 - 4 det^2)) / 2 and s2 / s1 = |det| / s1^2
    (a, b), (c, d) = np.moveaxis(Jt, (-2, -1), (0, 1))
    det = a * d - b * c
    frob = a * a + b * b + c * c + d * d
    s1_sq = 0.5 * (frob + np.sqrt(np.maximum(frob * frob - 4.0 * det * det, 0.0)))
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(s1_sq > 0.0, np.abs(det) / s1_sq, 0.0)
    if np.any(ratio < MIN_CONDITION_RATIO):
        bad = np.unravel_index(np.argmin(ratio), ratio.shape) if ratio.ndim else ()
        raise SingularConfigurationError(
            f"the Jacobian of finger {finger.name!r} is singular at q = {np.round(q[bad], 6).tolist()} rad "
            f"(singular-value ratio {ratio[bad]:.2e} < {MIN_CONDITION_RATIO:.0e}); "
            "the fingertip velocity does not determine the joint rates there"
        )
    return a, b, c, d, det


def _cramer(inverse: tuple, rhs: NDArray[np.float64]) -> NDArray[np.float64]:
    """:math:`J_\\theta^{-1}` rhs by Cramer's rule, from `_planar_inverse`'s entries and determinant."""
    a, b, c, d, det = inverse
    r0, r1 = rhs[..., 0], rhs[..., 1]
    return np.stack([d * r0 - b * r1, a * r1 - c * r0], axis=-1) / det[..., None]


def _solve_spatial(finger: SpatialFinger, q: NDArray[np.float64], rhs: NDArray[np.float64], name: str):
    S = finger.coupling_matrix
    if S.shape[1] > 3:
        raise SmarthandError(
            f"finger {finger.name!r} has {S.shape[1]} independent coordinates; joint rates from fingertip rates "
            "need at most 3 (a fingertip position does not fix a redundant chain: add a coupling)"
        )
    if rhs.shape != q.shape[:-1] + (3,):
        raise SmarthandError(f"`{name}` must have shape {q.shape[:-1] + (3,)} to match `q`, got {rhs.shape}")
    Jt = fingertip_jacobian(finger, q) @ S
    sv = np.linalg.svd(Jt, compute_uv=False)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(sv[..., 0] > 0.0, sv[..., -1] / sv[..., 0], 0.0)
    if np.any(ratio < MIN_CONDITION_RATIO):
        bad = np.unravel_index(np.argmin(ratio), ratio.shape) if ratio.ndim else ()
        raise SingularConfigurationError(
            f"the Jacobian of finger {finger.name!r} is singular at q = {np.round(q[bad], 6).tolist()} rad "
            f"(singular-value ratio {ratio[bad]:.2e} < {MIN_CONDITION_RATIO:.0e}); "
            "the fingertip velocity does not determine the joint rates there"
        )
    if S.shape[1] == 3:
        x = np.linalg.solve(Jt, rhs[..., None])[..., 0]
    else:  # least squares through the thin QR: R x = Q^T rhs
        Qf, Rf = np.linalg.qr(Jt)
        x = np.linalg.solve(Rf, np.einsum("...ji,...j->...i", Qf, rhs)[..., None])[..., 0]
    miss = np.linalg.norm(np.einsum("...ij,...j->...i", Jt, x) - rhs, axis=-1)
    scale = np.linalg.norm(rhs, axis=-1)
    if np.any(miss > 1e-8 * scale + 1e-15):
        worst = np.unravel_index(np.argmax(miss - 1e-8 * scale), miss.shape) if miss.ndim else ()
        raise SmarthandError(
            f"`{name}` of finger {finger.name!r} at q = {np.round(q[worst], 6).tolist()} rad points where the "
            f"fingertip cannot move (off the range of its Jacobian by {miss[worst]:.3g})"
        )
    return x


def joint_velocities(finger: Finger | SpatialFinger, q: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """Joint rates that give fingertip velocity `v` at `q` (eq. 14).

    Parameters
    ----------
    finger : Finger or SpatialFinger
        A planar finger with exactly two independent coordinates (``n_independent == 2``), so that :math:`J S`
        is square; a spatial one with at most three (see the module docstring).
    q : array_like, shape (..., n)
        Joint angles [rad].
    v : array_like, shape (..., d)
        Fingertip velocity [m/s], ``d = 2`` (planar) or 3 (spatial).

    Returns
    -------
    dq : ndarray, shape (..., n)
        [rad/s], consistent with the coupling.
    """
    q = np.asarray(q, dtype=float)
    solve = _solve_spatial if isinstance(finger, SpatialFinger) else _solve
    dtheta = solve(finger, q, np.asarray(v, dtype=float), "v")
    return dtheta @ finger.coupling_matrix.T


def joint_accelerations(
    finger: Finger | SpatialFinger, q: ArrayLike, dq: ArrayLike, a: ArrayLike
) -> NDArray[np.float64]:
    """Joint accelerations that give fingertip acceleration `a` (eq. 15).

    Parameters
    ----------
    finger : Finger or SpatialFinger
        As for `joint_velocities`.
    q, dq : array_like, shape (..., n)
        Joint angles [rad] and rates [rad/s].
    a : array_like, shape (..., d)
        Fingertip acceleration [m/s^2], ``d = 2`` (planar) or 3 (spatial).

    Returns
    -------
    ddq : ndarray, shape (..., n)
        [rad/s^2].
    """
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    spatial = isinstance(finger, SpatialFinger)
    dJq = jacobian_dot_times_rate(finger, q, dq) if spatial else (jacobian_dot(finger, q, dq) @ dq[..., None])[..., 0]
    a = _checked_acceleration(a, dJq)
    ddtheta = (_solve_spatial if spatial else _solve)(finger, q, a - dJq, "a")
    return ddtheta @ finger.coupling_matrix.T


def _checked_acceleration(a: ArrayLike, dJq: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.asarray(a, dtype=float)
    if a.shape != dJq.shape:
        raise SmarthandError(f"`a` must have shape {dJq.shape} to match `q`, got {a.shape}")
    return a


def joint_rates(
    finger: Finger | SpatialFinger, q: ArrayLike, v: ArrayLike, a: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint rates and accelerations that give fingertip velocity `v` and acceleration `a` (eqs. 14-15).

    `joint_velocities` and then `joint_accelerations`, with the same results; for a planar finger the
    Jacobian at `q` is built and checked once for both.

    Parameters
    ----------
    finger : Finger or SpatialFinger
        As for `joint_velocities`.
    q : array_like, shape (..., n)
        Joint angles [rad].
    v, a : array_like, shape (..., d)
        Fingertip velocity [m/s] and acceleration [m/s^2], ``d = 2`` (planar) or 3 (spatial).

    Returns
    -------
    dq, ddq : ndarray, shape (..., n)
        [rad/s], [rad/s^2].
    """
    if isinstance(finger, SpatialFinger):
        dq = joint_velocities(finger, q, v)
        return dq, joint_accelerations(finger, q, dq, a)
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    S = finger.coupling_matrix
    inverse = _planar_inverse(finger, q, v, "v")
    dq = _cramer(inverse, v) @ S.T
    dJq = (jacobian_dot(finger, q, dq) @ dq[..., None])[..., 0]
    a = _checked_acceleration(a, dJq)
    return dq, _cramer(inverse, a - dJq) @ S.T
