"""Closed-form elbow-up inverse kinematics of a two-link finger (eqs. 10-11)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.kinematics.ik.base import (
    LIMIT_SLACK,
    POSITION_TOLERANCE,
    IKResult,
    PathIndependent,
    make_result,
    register_ik_method,
)
from smarthand.models.finger import Finger

__all__ = ["AnalyticIK", "two_link_elbow_up"]


def two_link_elbow_up(finger: Finger, targets: NDArray[np.float64]) -> NDArray[np.float64]:
    r"""Elbow-up solution :math:`q_2 \le 0` of a two-link finger (eqs. 10-11).

    :math:`q_2 = -\arccos\frac{x^2 + y^2 - L_1^2 - L_2^2}{2 L_1 L_2}`,
    :math:`q_1 = \operatorname{atan2}(y, x) - \operatorname{atan2}(L_2\sin q_2, L_1 + L_2\cos q_2)`,
    with ``(x, y)`` relative to the base. ``atan2`` is the quadrant-correct form
    of the paper's :math:`\tan^{-1}(Y/X)`. Targets out of reach get the arccos
    argument clipped to [-1, 1]: the closest configuration, to be flagged by the caller.

    Parameters
    ----------
    finger : Finger
        A two-link finger (only its lengths and base are read).
    targets : ndarray, shape (m, 2)
        Fingertip positions in the hand frame [m].

    Returns
    -------
    q : ndarray, shape (m, 2)
        [rad].
    """
    L1, L2 = finger.lengths
    x, y = (targets - np.asarray(finger.base)).T
    c = (x**2 + y**2 - L1**2 - L2**2) / (2 * L1 * L2)
    q2 = -np.arccos(np.clip(c, -1.0, 1.0))
    q1 = np.arctan2(y, x) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
    q1 = (q1 + np.pi) % (2 * np.pi) - np.pi
    return np.stack([q1, q2], axis=-1)


@register_ik_method("analytic")
class AnalyticIK(PathIndependent):
    """The thumb's closed form: a two-link finger without coupling only.

    Parameters
    ----------
    finger : Finger
        Two joints and no coupling, else a `SmarthandError`.
    tolerance : float
        Distance from a target within which it counts as reached [m].
    """

    name = "analytic"

    def __init__(self, finger: Finger, *, tolerance: float = POSITION_TOLERANCE):
        if finger.n_joints != 2 or finger.n_independent != 2:
            raise SmarthandError(
                f"analytic inverse kinematics needs a two-link finger without coupling; finger {finger.name!r} "
                f"has {finger.n_joints} joints and {finger.n_independent} independent coordinates: use 'newton'"
            )
        self.finger = finger
        self.tolerance = tolerance

    def solve(self, targets: NDArray[np.float64], *, initial: NDArray[np.float64] | None = None) -> IKResult:
        """The elbow-up solution of each target (`two_link_elbow_up`), angles within `LIMIT_SLACK` put on the limits.

        Parameters
        ----------
        targets : ndarray, shape (m, 2)
            Fingertip positions [m].
        initial : ndarray, shape (m, 2), optional
            Ignored: the closed form needs no starting point.

        Returns
        -------
        IKResult
        """
        q = two_link_elbow_up(self.finger, targets)
        # next to the straight finger eq. 10's arccos loses digits (~1e-8 rad): an angle nominally
        # outside a limit by less than LIMIT_SLACK is put on it, then judged on its true position error
        lim = self.finger.limits_array
        near = (q >= lim[:, 0] - LIMIT_SLACK) & (q <= lim[:, 1] + LIMIT_SLACK)
        q = np.where(near, np.clip(q, lim[:, 0], lim[:, 1]), q)
        return make_result(self.finger, targets, q, self.name, self.tolerance)
