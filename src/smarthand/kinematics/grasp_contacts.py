r"""Where a finger's pad meets an object: the posture nearest a start at which the pad touches the surface.

The pad is a sphere of radius :math:`r` centred on the fingertip :math:`x(q)`; it presses a depth :math:`d` into
the object when the object's signed distance (`smarthand.models.mjcf.GraspObject.signed_distance`) at the
fingertip is :math:`\ell = r - d`. `surface_posture` solves the one equation
:math:`g(\theta) = \mathrm{sd}(x(S\theta)) - \ell = 0` in the finger's independent coordinates :math:`\theta`
(:math:`q = S\theta`) by minimum-norm Newton steps from the start,

.. math:: \theta \leftarrow \theta - \frac{g}{\|\nabla g\|^2} \nabla g, \qquad
          \nabla g = (R\,J(q)\,S)^T \nabla\mathrm{sd},

so that among the postures on the surface it finds one near the start (the finger's closed posture: the finger
closes onto the object), each step's joints clipped to their limits; five steps in a row that do not halve the
best :math:`|g|` so far end the search (a joint held at its limit: out of reach). :math:`R` turns the finger's
base frame into the hand frame, :math:`J` is the fingertip Jacobian
(`smarthand.kinematics.fingertip.FingertipKinematics`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand.kinematics.fingertip import FingertipKinematics
from smarthand.kinematics.spatial import fingertip_jacobian
from smarthand.models.mjcf import GraspObject
from smarthand.models.spatial import Mount, SpatialFinger

__all__ = ["reach_direction", "surface_posture"]


def surface_posture(
    finger: SpatialFinger,
    mount: Mount,
    obj: GraspObject,
    level: float,
    start: ArrayLike,
    *,
    tol: float = 1e-10,
    max_iter: int = 60,
) -> NDArray[np.float64] | None:
    """Joint angles near `start` placing the fingertip at signed distance `level` from `obj` (module docstring).

    Parameters
    ----------
    finger : SpatialFinger
    mount : Mount
        The finger's base frame in the hand frame.
    obj : GraspObject
        In the hand frame.
    level : float
        The fingertip's signed distance from the surface [m] (the pad's radius less its press).
    start : array_like, shape (n,)
        Joint angles the steps start from [rad].
    tol : float
        Accepted :math:`|g|` [m].
    max_iter : int
        Newton steps at most.

    Returns
    -------
    ndarray, shape (n,) or None
        The joint angles [rad], within the limits; None where the steps do not reach the surface (out of reach).
    """
    S = finger.coupling_matrix
    S_pinv = np.linalg.pinv(S)
    lo = np.array([j.lower for j in finger.joints])
    hi = np.array([j.upper for j in finger.joints])
    R, o = mount.rotation, np.asarray(mount.xyz)
    chain = FingertipKinematics(finger)
    theta = S_pinv @ np.clip(np.asarray(start, dtype=float), lo, hi)
    best, stalled = np.inf, 0
    for _ in range(max_iter):
        q = S @ theta
        tip, J = chain.evaluate(q)
        x = R @ tip + o
        g = float(obj.signed_distance(x)) - level
        if abs(g) < tol:
            inside = np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)  # a coupled joint may pass its limit
            return q if inside else None
        stalled = stalled + 1 if abs(g) > 0.5 * best else 0
        if stalled > 4:  # held at a joint limit: out of reach
            return None
        best = min(best, abs(g))
        grad = (R @ J @ S).T @ obj.surface_normal(x)
        norm2 = float(grad @ grad)
        if norm2 < 1e-16:
            return None
        theta = S_pinv @ np.clip(S @ (theta - g / norm2 * grad), lo, hi)
    return None


def reach_direction(finger: SpatialFinger, mount: Mount, q: ArrayLike, direction: ArrayLike) -> NDArray[np.float64]:
    r"""The part of `direction` the fingertip can move along at `q`: its projection on the range of :math:`R J S`.

    A planar finger's fingertip moves in its plane only: the approach to a contact whose normal leaves the plane
    runs along the normal's projection on it.

    Parameters
    ----------
    finger : SpatialFinger
    mount : Mount
    q : array_like, shape (n,)
        Joint angles [rad].
    direction : array_like, shape (3,)
        In the hand frame.

    Returns
    -------
    ndarray, shape (3,)
        The projection (not normalised), hand frame: its length is the cosine of the direction's angle to the
        fingertip's range of motion.
    """
    A = mount.rotation @ fingertip_jacobian(finger, np.asarray(q, dtype=float)) @ finger.coupling_matrix
    return A @ np.linalg.lstsq(A, np.asarray(direction, dtype=float), rcond=None)[0]
