r"""A bound on a finger's inverse-dynamics torques from the size of its motion alone, for any posture.

For a serial chain of revolute joints (unit axes :math:`z_k` through the origins :math:`o_k`; link
:math:`i` of mass :math:`m_i`, centre of mass :math:`p_i`, inertia :math:`I_i` about it), the Newton-Euler
equations give the torque of joint :math:`j` as the moment about its axis of the wrenches of the links it
carries:

.. math::

    \tau_j = z_j \cdot \sum_{i \ge j} \big[(p_i - o_j) \times m_i (a_i - g)
             + I_i \alpha_i + \omega_i \times I_i \omega_i\big].

With :math:`A = \sum_k |\ddot q_k|` and :math:`V = \sum_k |\dot q_k|`: :math:`|\omega_i| \le V`;
:math:`|\alpha_i| \le A + V^2` (:math:`\alpha_i = \sum_{k \le i} z_k \ddot q_k + \omega_{k-1} \times z_k
\dot q_k`); and :math:`p_i - o_1` is a sum of segments :math:`r_k` fixed in link :math:`k` (the joint
offsets, the centre of mass last), each with :math:`|\ddot r_k| \le |r_k|(|\alpha_k| + |\omega_k|^2)`,
so :math:`|a_i| \le R_i (A + 2V^2)`, :math:`R_i = \sum_{k \le i} |r_k|`. With :math:`\rho_{ji}` the length
of the segments from :math:`o_j` to :math:`p_i` (at least :math:`|p_i - o_j|`) and :math:`\lambda_i` the
largest principal moment of :math:`I_i`,

.. math::

    |\tau_j| \le (A + 2V^2) \sum_{i \ge j} (m_i \rho_{ji} R_i + \lambda_i)
                + |g| \sum_{i \ge j} m_i \rho_{ji}.

The constants depend on the finger and the gravity's magnitude only, so the bound costs a few operations
where the torque costs the dynamics: the compiled engine's exactly linearized loop checks ``max_torque`` at
every stage by it, and evaluates the torque itself only where the bound does not clear the limit. A planar
`Finger` is the special case `smarthand.models.spatial.spatial_from_planar` describes (offsets
:math:`L_k`, centres of mass :math:`c_k`, :math:`\lambda_k = I_k`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand.dynamics.finger_dynamics import gravity_vector
from smarthand.models.finger import Finger
from smarthand.models.spatial import SpatialFinger

__all__ = ["TorqueBound", "torque_bound"]

#: Relative margin on the bound's constants, far above the rounding of the torque's evaluation.
MARGIN = 1e-9


@dataclass(frozen=True)
class TorqueBound:
    r""":math:`\max_j |\tau_j| \le c_I\,(A + 2V^2) + c_G` for every posture (the module docstring).

    Attributes
    ----------
    inertial : float
        :math:`c_I = \max_j \sum_{i \ge j} (m_i \rho_{ji} R_i + \lambda_i)` [kg m^2].
    gravity : float
        :math:`c_G = |g| \max_j \sum_{i \ge j} m_i \rho_{ji}` [N m].
    """

    inertial: float
    gravity: float

    def __call__(self, dq: ArrayLike, ddq: ArrayLike) -> float:
        r"""The bound at a motion, for every posture.

        Parameters
        ----------
        dq : array_like, shape (n,)
            Joint rates [rad/s].
        ddq : array_like, shape (n,)
            Joint accelerations [rad/s^2].

        Returns
        -------
        float
            :math:`c_I (\lVert \ddot q \rVert_1 + 2 \lVert \dot q \rVert_1^2) + c_G` [N m], at least every
            :math:`|\tau_j|`.
        """
        v = float(np.sum(np.abs(dq)))
        return self.inertial * (float(np.sum(np.abs(ddq))) + 2.0 * v * v) + self.gravity

    @property
    def vector(self) -> NDArray[np.float64]:
        """``[inertial, gravity]``, shape (2,): the form the compiled engine's kernels take."""
        return np.array([self.inertial, self.gravity])


def _chain(finger: Finger | SpatialFinger) -> tuple[list[float], list[float], list[float], list[float]]:
    """Joint offsets |o_{k+1} - o_k| (n - 1), centre-of-mass offsets |p_k - o_k|, masses, largest moments."""
    if isinstance(finger, SpatialFinger):
        offsets = [math.dist(j.xyz, (0.0, 0.0, 0.0)) for j in finger.joints[1:]]
        coms = [math.dist(link.com, (0.0, 0.0, 0.0)) for link in finger.links]
        masses = [link.mass for link in finger.links]
        moments = [float(np.linalg.eigvalsh(link.inertia_matrix)[-1]) for link in finger.links]
        return offsets, coms, masses, moments
    return list(finger.lengths[:-1]), list(finger.com), list(finger.masses), list(finger.inertias)


@functools.lru_cache(maxsize=64)
def _constants(finger: Finger | SpatialFinger, g: float) -> TorqueBound:
    offsets, coms, masses, moments = _chain(finger)
    n = len(masses)
    start = [0.0]  # the length of the segments from o_1 to o_k
    for length in offsets:
        start.append(start[-1] + length)
    reach = [start[i] + coms[i] for i in range(n)]  # R_i
    inertial = gravity = 0.0
    for j in range(n):
        rho = [start[i] - start[j] + coms[i] for i in range(j, n)]  # rho_ji
        inertial = max(inertial, sum(masses[i] * r * reach[i] + moments[i] for i, r in zip(range(j, n), rho)))
        gravity = max(gravity, g * sum(masses[i] * r for i, r in zip(range(j, n), rho)))
    return TorqueBound((1.0 + MARGIN) * inertial, (1.0 + MARGIN) * gravity)


def torque_bound(finger: Finger | SpatialFinger, gravity: float | ArrayLike) -> TorqueBound:
    """The posture-free bound on `finger`'s inverse-dynamics torques (the module docstring).

    Parameters
    ----------
    finger : Finger or SpatialFinger
        In its full joint coordinates (a coupling plays no part: the bound holds for every motion).
    gravity : float or array_like of shape (3,)
        Gravity in the finger's base frame [m/s^2] (`smarthand.dynamics.finger_dynamics.gravity_vector`):
        only its magnitude enters.

    Returns
    -------
    TorqueBound
        Memoised per finger and gravity magnitude.
    """
    return _constants(finger, float(np.linalg.norm(gravity_vector(gravity))))
