"""The fingertip's position and Jacobian at one configuration, fast: a chain's constant parts cached.

`FingertipKinematics` serves loops that evaluate one posture at a time (the grasp controller every control
period, the grasp planner's Newton steps): scalar arithmetic on 3x3 matrices held as tuples of floats, several
times faster at this size than NumPy's calls, equal to `smarthand.kinematics.spatial.fingertip_position` and
`fingertip_jacobian` to 1e-15 (tests).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from smarthand.models.spatial import SpatialFinger

__all__ = ["FingertipKinematics"]


def _matmul(A: tuple[float, ...], B: tuple[float, ...]) -> tuple[float, ...]:
    """The product of two 3x3 matrices, each a row-major 9-tuple of floats."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return (
        a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
        a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
        a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8,
    )  # fmt: skip


def _matvec(A: tuple[float, ...], v: tuple[float, float, float]) -> tuple[float, float, float]:
    """A 3x3 matrix (a row-major 9-tuple) times a 3-vector."""
    x, y, z = v
    return A[0] * x + A[1] * y + A[2] * z, A[3] * x + A[4] * y + A[5] * z, A[6] * x + A[7] * y + A[8] * z


class FingertipKinematics:
    """The fingertip's position and Jacobian at one configuration, the constant parts of the chain cached.

    The same frames as `smarthand.kinematics.spatial.link_frames` (joint placements, Rodrigues rotations about
    the axes), for one ``q`` at a time, without re-validating the finger (module docstring).

    Parameters
    ----------
    finger : SpatialFinger
    """

    def __init__(self, finger: SpatialFinger) -> None:
        self._joints = [
            (
                tuple(float(v) for v in j.xyz),
                None if np.array_equal(j.rotation, np.eye(3)) else tuple(float(v) for v in np.ravel(j.rotation)),
                tuple(float(v) for v in j.axis),
            )
            for j in finger.joints
        ]  # a placement without rotation (the usual one) as None: no product
        self._tip = tuple(float(v) for v in finger.tip)

    def evaluate(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        r"""The fingertip and its Jacobian.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Joint angles [rad].

        Returns
        -------
        x : ndarray, shape (3,)
            Fingertip in the base frame [m].
        J : ndarray, shape (3, n)
            :math:`\partial x / \partial q` [m/rad].
        """
        R = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        px = py = pz = 0.0
        origins, axes = [], []
        for k, (xyz, place, axis) in enumerate(self._joints):
            dx, dy, dz = _matvec(R, xyz)
            px, py, pz = px + dx, py + dy, pz + dz
            if place is not None:
                R = _matmul(R, place)  # the joint frame before its rotation: its axis is the same after it
            axes.append(_matvec(R, axis))
            origins.append((px, py, pz))
            x, y, z = axis
            s, c = math.sin(q[k]), math.cos(q[k])
            w = 1.0 - c  # Rodrigues: 1 + s K + (1 - c) K^2 about the unit axis
            R = _matmul(
                R,
                (c + w * x * x, w * x * y - s * z, w * x * z + s * y,
                 w * x * y + s * z, c + w * y * y, w * y * z - s * x,
                 w * x * z - s * y, w * y * z + s * x, c + w * z * z),
            )  # fmt: skip
        dx, dy, dz = _matvec(R, self._tip)
        tx, ty, tz = px + dx, py + dy, pz + dz
        J = np.empty((3, len(self._joints)))
        for k, ((ox, oy, oz), (ax, ay, az)) in enumerate(zip(origins, axes)):
            rx, ry, rz = tx - ox, ty - oy, tz - oz  # column k: z_k x (x - p_k)
            J[0, k], J[1, k], J[2, k] = ay * rz - az * ry, az * rx - ax * rz, ax * ry - ay * rx
        return np.array((tx, ty, tz)), J
