"""The joint-limited workspace of a fingertip (figure 4) and reachability checks."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smarthand.kinematics.forward import forward_kinematics
from smarthand.kinematics.ik.base import make_ik_solver
from smarthand.models.finger import Finger

__all__ = ["workspace_samples", "workspace_boundary", "unreachable_targets"]


def _box(finger: Finger) -> NDArray[np.float64]:
    return finger.independent_limits


def workspace_samples(finger: Finger, n: int = 60) -> NDArray[np.float64]:
    """Fingertip positions over an ``n``-per-coordinate grid of the joint-limited box.

    Parameters
    ----------
    finger : Finger
    n : int
        Grid points per independent coordinate, ends of its range included.

    Returns
    -------
    p : ndarray, shape (m, 2)
        [m]; ``m <= n**k``, as grid points with a joint outside its limits are left out.
    """
    axes = [np.linspace(lo, hi, n) for lo, hi in _box(finger)]
    theta = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
    q = theta @ finger.coupling_matrix.T
    return forward_kinematics(finger, q[finger.within_limits(q)])


def workspace_boundary(finger: Finger, n: int = 200) -> NDArray[np.float64]:
    """Image of the boundary of the joint-limited box: a closed polygon, shape (4 n, 2) [m].

    For a finger with two independent coordinates whose fingertip map has no
    singularity inside the box (both paper fingers), this polygon bounds the
    workspace.

    Parameters
    ----------
    finger : Finger
        With two independent coordinates.
    n : int
        Points per edge of the box.

    Returns
    -------
    p : ndarray, shape (4 n, 2)
        [m], counter-clockwise in the independent coordinates from the corner of their lower limits.
    """
    (a0, a1), (b0, b1) = _box(finger)
    s = np.linspace(0.0, 1.0, n, endpoint=False)
    edges = [
        np.stack([a0 + (a1 - a0) * s, np.full(n, b0)], -1),
        np.stack([np.full(n, a1), b0 + (b1 - b0) * s], -1),
        np.stack([a1 - (a1 - a0) * s, np.full(n, b1)], -1),
        np.stack([np.full(n, a0), b1 - (b1 - b0) * s], -1),
    ]
    theta = np.concatenate(edges)
    return forward_kinematics(finger, theta @ finger.coupling_matrix.T)


def unreachable_targets(finger: Finger, targets: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which targets no joint configuration inside the limits reaches (multi-start Newton, `NewtonIK`).

    Parameters
    ----------
    finger : Finger
    targets : array_like, shape (m, 2)
        Fingertip positions [m].

    Returns
    -------
    unreachable : ndarray of bool, shape (m,)
    """
    return ~make_ik_solver("newton", finger).solve(np.asarray(targets, dtype=float)).reachable
