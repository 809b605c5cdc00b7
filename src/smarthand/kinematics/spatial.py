r"""Forward kinematics and fingertip Jacobians of spatial fingers (`smarthand.models.spatial`).

Link ``k``'s frame in the finger's base frame is :math:`(R_k, p_k)` with

.. math:: R_k = R_{k-1} P_k \,\mathrm{Rot}(a_k, q_k), \qquad p_k = p_{k-1} + R_{k-1}\, x_k,

(:math:`P_k` the joint's ``rpy`` rotation, :math:`x_k` its ``xyz``, :math:`a_k` its axis). The fingertip is
:math:`p = p_n + R_n t`. With the joint axes :math:`z_k = R_k a_k` in the base frame, column ``k`` of the
position Jacobian is :math:`z_k \times (p - p_k)`, and the classical acceleration of the fingertip at
:math:`\ddot q = 0` is

.. math:: \dot J \dot q = \sum_k \left[(\omega_k \times z_k) \times (p - p_k) + z_k \times (v - v_k)\right] \dot q_k,

with :math:`\omega_k = \sum_{j \le k} z_j \dot q_j`, :math:`v_k = \sum_{j < k} z_j \times (p_k - p_j) \dot q_j`
the velocity of joint ``k``'s origin and :math:`v = J \dot q`. The coupled versions take the independent
coordinates :math:`\theta` (:math:`q = S\theta`): :math:`J_\theta = J S`, :math:`\dot J_\theta \dot\theta = \dot J
\dot q`. Every function accepts a batch of configurations, shape (..., n); results are in the base frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError
from smarthand.models.spatial import Hand, SpatialFinger

__all__ = [
    "LinkFrames",
    "axis_rotation",
    "coupled_fingertip_jacobian",
    "coupled_jacobian_dot_times_rate",
    "fingertip_jacobian",
    "fingertip_position",
    "hand_fingertip_position",
    "hand_link_points",
    "jacobian_dot_times_rate",
    "link_frames",
]


@dataclass(frozen=True, eq=False)
class LinkFrames:
    """The frames of a finger's links in its base frame.

    Attributes
    ----------
    positions : ndarray, shape (..., n, 3)
        Origin of each link frame (the joint's origin) [m].
    rotations : ndarray, shape (..., n, 3, 3)
        Orientation of each link frame, base <- link.
    tip : ndarray, shape (..., 3)
        The fingertip [m].
    """

    positions: NDArray[np.float64]
    rotations: NDArray[np.float64]
    tip: NDArray[np.float64]


def _coordinates(finger: SpatialFinger, values: ArrayLike, name: str, size: int) -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise SmarthandError(f"`{name}` must have shape (..., {size}) for finger {finger.name!r}, got {arr.shape}")
    return arr


def axis_rotation(axis: ArrayLike, angle: ArrayLike) -> NDArray[np.float64]:
    r"""Rotation by `angle` about the unit `axis` (Rodrigues): :math:`1 + \sin q\,K + (1 - \cos q) K^2`.

    Parameters
    ----------
    axis : array_like, shape (3,)
        Unit axis.
    angle : array_like, shape (...)
        Angles [rad].

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
    """
    a = np.asarray(axis, dtype=float)
    q = np.asarray(angle, dtype=float)[..., None, None]
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(q) * K + (1.0 - np.cos(q)) * (K @ K)


def link_frames(finger: SpatialFinger, q: ArrayLike) -> LinkFrames:
    """Positions and orientations of every link frame, and the fingertip.

    Parameters
    ----------
    finger : SpatialFinger
    q : array_like, shape (..., n)
        Joint angles [rad].

    Returns
    -------
    LinkFrames
    """
    q = _coordinates(finger, q, "q", finger.n_joints)
    batch = q.shape[:-1]
    R = np.broadcast_to(np.eye(3), batch + (3, 3))
    p = np.zeros(batch + (3,))
    positions, rotations = [], []
    for k, joint in enumerate(finger.joints):
        p = p + R @ np.asarray(joint.xyz)
        R = (R @ joint.rotation) @ axis_rotation(joint.axis, q[..., k])
        positions.append(p)
        rotations.append(R)
    tip = p + R @ np.asarray(finger.tip)
    return LinkFrames(np.stack(positions, axis=-2), np.stack(rotations, axis=-3), tip)


def fingertip_position(finger: SpatialFinger, q: ArrayLike) -> NDArray[np.float64]:
    """The fingertip in the finger's base frame.

    Parameters
    ----------
    finger : SpatialFinger
    q : array_like, shape (..., n)
        Joint angles [rad].

    Returns
    -------
    p : ndarray, shape (..., 3)
        [m].
    """
    return link_frames(finger, q).tip


def _axes(finger: SpatialFinger, frames: LinkFrames) -> NDArray[np.float64]:
    axes = np.array([j.axis for j in finger.joints])  # (n, 3), each in its link frame
    return np.einsum("...kij,kj->...ki", frames.rotations, axes)


def fingertip_jacobian(finger: SpatialFinger, q: ArrayLike) -> NDArray[np.float64]:
    r"""The fingertip's position Jacobian :math:`J = \partial p / \partial q`, base-frame components.

    Parameters
    ----------
    finger : SpatialFinger
    q : array_like, shape (..., n)
        Joint angles [rad].

    Returns
    -------
    J : ndarray, shape (..., 3, n)
        [m/rad].
    """
    frames = link_frames(finger, q)
    z = _axes(finger, frames)
    return np.swapaxes(np.cross(z, frames.tip[..., None, :] - frames.positions), -1, -2)


def jacobian_dot_times_rate(finger: SpatialFinger, q: ArrayLike, dq: ArrayLike) -> NDArray[np.float64]:
    r"""The fingertip's classical acceleration at :math:`\ddot q = 0`, :math:`\dot J(q, \dot q)\,\dot q`.

    Parameters
    ----------
    finger : SpatialFinger
    q, dq : array_like, shape (..., n)
        Joint angles [rad] and rates [rad/s].

    Returns
    -------
    dJdq : ndarray, shape (..., 3)
        [m/s^2].
    """
    n = finger.n_joints
    q = _coordinates(finger, q, "q", n)
    dq = _coordinates(finger, dq, "dq", n)
    frames = link_frames(finger, q)
    z, pk, p = _axes(finger, frames), frames.positions, frames.tip
    w = z * dq[..., None]  # each joint's angular-velocity contribution z_k dq_k
    omega = np.cumsum(w, axis=-2)
    v = np.cross(w, p[..., None, :] - pk).sum(axis=-2)
    out = np.zeros(np.broadcast_shapes(q.shape, dq.shape)[:-1] + (3,))
    for k in range(n):
        vk = np.cross(w[..., :k, :], pk[..., k : k + 1, :] - pk[..., :k, :]).sum(axis=-2)
        zdot = np.cross(omega[..., k, :], z[..., k, :])
        out = out + (np.cross(zdot, p - pk[..., k, :]) + np.cross(z[..., k, :], v - vk)) * dq[..., k, None]
    return out


def _joint_angles(finger: SpatialFinger, theta: ArrayLike, name: str) -> NDArray[np.float64]:
    return _coordinates(finger, theta, name, finger.n_independent) @ finger.coupling_matrix.T


def coupled_fingertip_jacobian(finger: SpatialFinger, theta: ArrayLike) -> NDArray[np.float64]:
    r"""The fingertip Jacobian in the independent coordinates, :math:`J_\theta = J(S\theta)\,S`.

    Parameters
    ----------
    finger : SpatialFinger
    theta : array_like, shape (..., k)
        Independent coordinates [rad], ``k = finger.n_independent``.

    Returns
    -------
    J_theta : ndarray, shape (..., 3, k)
        [m/rad].
    """
    return fingertip_jacobian(finger, _joint_angles(finger, theta, "theta")) @ finger.coupling_matrix


def coupled_jacobian_dot_times_rate(finger: SpatialFinger, theta: ArrayLike, dtheta: ArrayLike) -> NDArray[np.float64]:
    r""":math:`\dot J_\theta \dot\theta`: :math:`\dot J \dot q` at :math:`q = S\theta`, :math:`\dot q = S\dot\theta`.

    Parameters
    ----------
    finger : SpatialFinger
    theta, dtheta : array_like, shape (..., k)
        Independent coordinates [rad] and their rates [rad/s].

    Returns
    -------
    dJdtheta : ndarray, shape (..., 3)
        [m/s^2].
    """
    q = _joint_angles(finger, theta, "theta")
    dq = _joint_angles(finger, dtheta, "dtheta")
    return jacobian_dot_times_rate(finger, q, dq)


def hand_fingertip_position(hand: Hand, finger_name: str, q: ArrayLike) -> NDArray[np.float64]:
    """The fingertip of one finger of `hand`, in the hand frame (through its mount pose).

    Parameters
    ----------
    hand : Hand
    finger_name : str
        A finger of the hand (an unknown one is refused, listing the hand's fingers).
    q : array_like, shape (..., n)
        That finger's joint angles [rad].

    Returns
    -------
    p : ndarray, shape (..., 3)
        [m].
    """
    return hand_link_points(hand, finger_name, q)[..., -1, :]


def hand_link_points(hand: Hand, finger_name: str, q: ArrayLike) -> NDArray[np.float64]:
    """The points that draw one finger of `hand` as a chain, in the hand frame: each joint's origin, then the tip.

    Parameters
    ----------
    hand : Hand
    finger_name : str
        A finger of the hand (an unknown one is refused, listing the hand's fingers).
    q : array_like, shape (..., n)
        That finger's joint angles [rad].

    Returns
    -------
    points : ndarray, shape (..., n + 1, 3)
        [m].
    """
    mount = hand.mount(finger_name)
    frames = link_frames(hand.finger(finger_name), q)
    points = np.concatenate([frames.positions, frames.tip[..., None, :]], axis=-2)
    return points @ mount.rotation.T + np.asarray(mount.xyz)
