r"""The joint-limited workspace of a spatial finger, sampled, and reachability checks of 3D fingertip targets.

The spatial counterpart of `smarthand.kinematics.workspace`. Configurations are drawn in the independent
coordinates :math:`\theta` (:math:`q = S\theta`), uniformly in the box their joint limits imply
(`SpatialFinger.independent_limits`, the rule of `smarthand.models.Finger.independent_limits`; an
unbounded side is taken at :math:`\pm\pi`), and kept when every joint is within its limits. A target is
reachable when some configuration within the limits puts the fingertip on it (multi-start damped
least-squares Newton, `SpatialNewtonIK`, to 1e-9 m); one farther from the knuckle (the first joint's
origin) than `SpatialFinger.reach` is refused without a search. Errors use the wording of the planar checks
(`smarthand.simulation.preparation`): "... is outside the joint-limited workspace of finger ...".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError
from smarthand.kinematics.spatial import fingertip_position
from smarthand.kinematics.spatial_ik.base import (
    POSITION_TOLERANCE,
    as_targets,
    knuckle,
    sample_independent,
)
from smarthand.kinematics.spatial_ik.newton import SpatialNewtonIK
from smarthand.models.spatial import SpatialFinger

__all__ = [
    "SpatialWorkspace",
    "TargetOutsideWorkspaceError",
    "check_spatial_reachability",
    "spatial_reachability_errors",
    "spatial_workspace_samples",
    "unreachable_spatial_targets",
]


class TargetOutsideWorkspaceError(SmarthandError):
    """A fingertip target is outside the joint-limited workspace of a spatial finger."""


@dataclass(frozen=True, eq=False)
class SpatialWorkspace:
    """Seeded samples of a spatial finger's joint-limited workspace.

    Attributes
    ----------
    theta : ndarray, shape (m, k)
        Independent coordinates [rad], uniform in the box of ``finger.independent_limits``.
    q : ndarray, shape (m, n)
        Joint angles ``S theta`` [rad], each within the joint limits.
    points : ndarray, shape (m, 3)
        Fingertip positions in the finger's base frame [m].
    """

    theta: NDArray[np.float64]
    q: NDArray[np.float64]
    points: NDArray[np.float64]


def spatial_workspace_samples(
    finger: SpatialFinger, n: int = 2000, *, rng: np.random.Generator | int | None = 0
) -> SpatialWorkspace:
    """`n` seeded samples of the joint-limited workspace (uniform in the box of independent coordinates).

    Parameters
    ----------
    finger : SpatialFinger
    n : int
        Number of samples, >= 1.
    rng : numpy.random.Generator, int or None
        Seed of the draws: the same seed gives the same samples.

    Returns
    -------
    SpatialWorkspace

    Raises
    ------
    SmarthandError
        If `n` is not a positive int, or if the coupling leaves almost nothing of the box within the joint
        limits (`sample_independent`).
    """
    theta = sample_independent(finger, n, rng=rng)
    q = theta @ finger.coupling_matrix.T
    return SpatialWorkspace(theta=theta, q=q, points=fingertip_position(finger, q))


def unreachable_spatial_targets(
    finger: SpatialFinger, targets: ArrayLike, *, tolerance: float = POSITION_TOLERANCE
) -> NDArray[np.bool_]:
    """Which targets no configuration within the joint limits reaches (multi-start Newton, `SpatialNewtonIK`).

    Parameters
    ----------
    finger : SpatialFinger
    targets : array_like, shape (m, 3)
        Fingertip positions in the finger's base frame [m].
    tolerance : float
        Distance within which a target counts as reached [m].

    Returns
    -------
    unreachable : ndarray of bool, shape (m,)
    """
    p = as_targets(targets)
    far = np.linalg.norm(p - knuckle(finger), axis=-1) > finger.reach * (1 + 1e-12) + tolerance
    out = far.copy()
    near = np.flatnonzero(~far)
    if len(near):
        out[near] = ~SpatialNewtonIK(finger, tolerance=tolerance).solve(p[near]).reachable
    return out


def spatial_reachability_errors(finger: SpatialFinger, targets: ArrayLike, *, name: str = "targets") -> list[str]:
    """One line per target outside the joint-limited workspace, naming it as ``name[i]``.

    Parameters
    ----------
    finger : SpatialFinger
    targets : array_like, shape (m, 3)
        Fingertip positions in the finger's base frame [m].
    name : str
        What the targets are called in the messages (a key path, e.g. ``fingers.index.trajectory.start``).

    Returns
    -------
    list of str
        ``"name[i]: target [x, y, z] m is outside the joint-limited workspace of finger 'f' (distance d m from
        its knuckle, reach r m)"``; empty if every target is reachable.
    """
    p = as_targets(targets)
    with np.errstate(all="ignore"):  # a target at 1e300 m overflows in the norms; it is reported all the same
        bad = np.flatnonzero(unreachable_spatial_targets(finger, p))
        dist = np.linalg.norm(p - knuckle(finger), axis=-1)
    reach = finger.reach
    return [
        f"{name}[{i}]: target {p[i].tolist()} m is outside the joint-limited workspace of finger {finger.name!r} "
        f"(distance {dist[i]:.4g} m from its knuckle, reach {reach:.4g} m)"
        for i in bad
    ]


def check_spatial_reachability(finger: SpatialFinger, targets: ArrayLike, *, name: str = "targets") -> None:
    """Refuse targets outside the joint-limited workspace of `finger`.

    Parameters
    ----------
    finger : SpatialFinger
    targets : array_like, shape (m, 3)
        Fingertip positions in the finger's base frame [m].
    name : str
        What the targets are called in the message.

    Raises
    ------
    TargetOutsideWorkspaceError
        In one line: the first unreachable target (`spatial_reachability_errors`) and how many others there are.
    """
    errors = spatial_reachability_errors(finger, targets, name=name)
    if errors:
        more = f" (and {len(errors) - 1} more unreachable target(s))" if len(errors) > 1 else ""
        raise TargetOutsideWorkspaceError(errors[0] + more)
