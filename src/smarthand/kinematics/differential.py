r"""Joint rates from fingertip rates through the Jacobian (eqs. 14-15).

For a coupled finger, :math:`q = S\theta` and the square map is
:math:`J_\theta = J S`: :math:`\dot\theta = J_\theta^{-1} v` and
:math:`\ddot\theta = J_\theta^{-1}(a - \dot J_\theta \dot\theta)`, then
:math:`\dot q = S\dot\theta`, :math:`\ddot q = S\ddot\theta`.

A spatial finger's :math:`J_\theta` is 3 x k with k <= 3 independent coordinates: for k = 3 it is square; for
k < 3 (a finger flexing in its own plane) the fingertip moves on a surface or curve and its velocity must lie
in the range of :math:`J_\theta`, which the least-squares solution then reproduces exactly (checked to a
relative 1e-8). More than three independent coordinates are redundant for a fingertip position and refused.

A planar finger's rates run in compiled code (`rates_kernels.py`, generated into the on-disk cache by
`smarthand._cache.source_module`): the 2 x 2 Jacobian in closed form, its singular-value check, Cramer's rule
and :math:`\dot J \dot q` in one loop over the configurations, the sums of `smarthand.kinematics.forward`'s.
"""

from __future__ import annotations

import math
from functools import lru_cache
from importlib import resources
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._cache import source_module
from smarthand._validation import SmarthandError
from smarthand.kinematics.forward import _joints
from smarthand.kinematics.spatial import fingertip_jacobian, jacobian_dot_times_rate
from smarthand.models.finger import Finger
from smarthand.models.spatial import SpatialFinger

__all__ = ["joint_velocities", "joint_accelerations", "joint_rates", "SingularConfigurationError"]

#: Smallest admissible ratio of the singular values of J S; below it the
#: configuration is treated as singular (a straight finger, the reach boundary).
MIN_CONDITION_RATIO = 1e-8


class SingularConfigurationError(SmarthandError):
    """The Jacobian is singular or nearly so, and joint rates are undefined."""


@lru_cache(maxsize=1)
def _kernels() -> ModuleType:
    """The compiled planar rates (`rates_kernels.py`), from the on-disk cache."""
    text = resources.files("smarthand.kinematics").joinpath("rates_kernels.py").read_text(encoding="utf-8")
    names = ("coupled_inverse", "jacobian_dot_times_rate", "cramer_into", "planar_rates")
    body = (
        text
        + "\n\nfrom numba import njit as _njit  # noqa: E402\n\n"
        + "".join(f"{name} = _njit(cache=True)({name})\n" for name in names)
    )
    return source_module("planar_rates", body)


def _planar(finger: Finger, q, v, a, dq=None, *, mode: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rates (mode 1), accelerations from `dq` (mode 2) or both (mode 0) of a planar finger, checked.

    The Jacobian :math:`J_\\theta` at each `q`, its singular-value check, Cramer's rule and
    :math:`\\dot J \\dot q` run in one compiled loop (`rates_kernels.planar_rates`).
    """
    n = finger.n_joints
    q = _joints(finger, q)
    batch = q.shape[:-1]
    if mode == 2:  # q and dq broadcast against each other
        dq = _joints(finger, dq, "dq")
        try:
            batch = np.broadcast_shapes(batch, dq.shape[:-1])
        except ValueError:
            raise SmarthandError(f"`dq` of shape {dq.shape} must broadcast against `q` of shape {q.shape}") from None
        q, dq = np.broadcast_to(q, batch + (n,)), np.broadcast_to(dq, batch + (n,))
    rhs, name = (a, "a") if mode == 2 else (v, "v")
    if rhs.shape != batch + (2,):
        raise SmarthandError(f"`{name}` must have shape {batch + (2,)} to match `q`, got {rhs.shape}")
    if finger.n_independent != 2:
        raise SmarthandError(
            f"finger {finger.name!r} has {finger.n_independent} independent coordinates; joint rates from fingertip "
            "rates need exactly 2 (use a coupling)"
        )
    if mode == 0 and a.shape != batch + (2,):
        raise SmarthandError(f"`a` must have shape {batch + (2,)} to match `q`, got {a.shape}")
    m = math.prod(batch)
    flat = lambda x, width: np.ascontiguousarray(x, dtype=float).reshape(m, width)  # noqa: E731
    out_dq = np.empty((m, n))
    out_ddq = np.empty((m, n)) if mode != 1 else out_dq
    ratio = np.empty(m)
    dummy = np.empty((0, 0))
    bad = _kernels().planar_rates(
        np.asarray(finger.lengths, dtype=float), _coupling(finger), flat(q, n),
        flat(v, 2) if mode != 2 else dummy, flat(a, 2) if mode != 1 else dummy,
        flat(dq, n) if mode == 2 else dummy, out_dq, out_ddq, ratio, MIN_CONDITION_RATIO, mode,
    )  # fmt: skip
    if bad:
        ratio = ratio.reshape(batch)
        worst = np.unravel_index(np.argmin(ratio), batch) if batch else ()
        raise SingularConfigurationError(
            f"the Jacobian of finger {finger.name!r} is singular at q = {np.round(q[worst], 6).tolist()} rad "
            f"(singular-value ratio {ratio[worst]:.2e} < {MIN_CONDITION_RATIO:.0e}); "
            "the fingertip velocity does not determine the joint rates there"
        )
    return out_dq.reshape(q.shape), out_ddq.reshape(q.shape)


@lru_cache(maxsize=64)
def _coupling(finger: Finger) -> NDArray[np.float64]:
    """`finger`'s coupling matrix, C-contiguous, built once per finger (read only)."""
    S = np.ascontiguousarray(finger.coupling_matrix, dtype=float)
    S.flags.writeable = False
    return S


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
    v = np.asarray(v, dtype=float)
    if not isinstance(finger, SpatialFinger):
        return _planar(finger, q, v, None, mode=1)[0]
    return _solve_spatial(finger, q, v, "v") @ finger.coupling_matrix.T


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
    if not isinstance(finger, SpatialFinger):
        return _planar(finger, q, None, np.asarray(a, dtype=float), dq, mode=2)[1]
    dJq = jacobian_dot_times_rate(finger, q, dq)
    a = _checked_acceleration(a, dJq)
    return _solve_spatial(finger, q, a - dJq, "a") @ finger.coupling_matrix.T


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
    return _planar(finger, np.asarray(q, dtype=float), np.asarray(v, dtype=float), np.asarray(a, dtype=float), mode=0)
