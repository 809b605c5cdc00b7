r"""The spatial inverse-kinematics protocol, its result object and the method registry.

The spatial analogue of `smarthand.kinematics.ik.base`: a method is a factory
``factory(finger: SpatialFinger, **options)`` registered in `SPATIAL_IK_METHODS`, whose
``solve(targets, *, initial=None)`` takes fingertip targets in the finger's base frame, shape (m, 3) [m], and
returns a `SpatialIKResult` built by `make_spatial_result`, which measures the errors and the limits with
`smarthand.kinematics.spatial.fingertip_position`, independently of the method.

Also here, because every method needs them: the box of independent coordinates a spatial finger's joint
limits imply (`SpatialFinger.independent_limits`, the rule of `Finger.independent_limits`) and a bound on its reach
(`SpatialFinger.reach`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._registry import Registry
from smarthand._validation import SmarthandError, as_array
from smarthand.kinematics.ik.base import LIMIT_SLACK, POSITION_TOLERANCE, judged
from smarthand.kinematics.spatial import fingertip_position
from smarthand.models.spatial import SpatialFinger

__all__ = [
    "LIMIT_SLACK",
    "POSITION_TOLERANCE",
    "SPATIAL_IK_METHODS",
    "SpatialIKResult",
    "SpatialIKSolver",
    "make_spatial_ik_solver",
    "make_spatial_result",
    "sample_independent",
    "register_spatial_ik_method",
    "spatial_inverse_kinematics",
]


def bounded_box(finger: SpatialFinger) -> NDArray[np.float64]:
    r"""``finger.independent_limits`` with each unbounded side taken at :math:`\pm\pi`, shape (k, 2) [rad].

    Where iterative methods start and samplers draw (as `smarthand.kinematics.ik.newton.NewtonIK` does).

    Parameters
    ----------
    finger : SpatialFinger

    Returns
    -------
    box : ndarray, shape (k, 2)
        [rad].
    """
    box = finger.independent_limits
    return np.where(np.isfinite(box), box, np.sign(box) * np.pi)


#: Draws per requested sample after which `sample_independent` gives up (a coupling that leaves almost nothing
#: of the box within the joint limits).
MAX_DRAWS_PER_SAMPLE = 100


def sample_independent(
    finger: SpatialFinger, n: int, *, rng: np.random.Generator | int | None = 0
) -> NDArray[np.float64]:
    """`n` seeded independent coordinates, uniform in `bounded_box`, whose joint angles are within the limits.

    What `smarthand.kinematics.spatial_workspace.spatial_workspace_samples` and the ANFIS training draw.

    Parameters
    ----------
    finger : SpatialFinger
    n : int
        Number of samples, >= 1.
    rng : numpy.random.Generator, int or None
        Seed of the draws: the same seed gives the same samples.

    Returns
    -------
    theta : ndarray, shape (n, k)
        [rad].

    Raises
    ------
    SmarthandError
        If `n` is not a positive int, or if fewer than one draw in `MAX_DRAWS_PER_SAMPLE` lands within the
        joint limits.
    """
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise SmarthandError(f"`n` must be a positive int, got {n!r}")
    gen = np.random.default_rng(rng)
    box = bounded_box(finger)
    S = finger.coupling_matrix
    kept: list[NDArray[np.float64]] = []
    count, drawn = 0, 0
    while count < n:
        if drawn >= MAX_DRAWS_PER_SAMPLE * n:
            raise SmarthandError(
                f"finger {finger.name!r}: only {count} of {drawn} draws of the independent coordinates are within "
                f"its joint limits; its coupling leaves almost nothing of the box {box.tolist()} rad"
            )
        theta = gen.uniform(box[:, 0], box[:, 1], size=(n, len(box)))
        drawn += n
        theta = theta[finger.within_limits(theta @ S.T, tol=0.0)]
        kept.append(theta)
        count += len(theta)
    return np.concatenate(kept)[:n]


def knuckle(finger: SpatialFinger) -> NDArray[np.float64]:
    """The first joint's origin in the base frame, ``joints[0].xyz``, shape (3,) [m].

    Parameters
    ----------
    finger : SpatialFinger

    Returns
    -------
    origin : ndarray, shape (3,)
        [m].
    """
    return np.array(finger.joints[0].xyz)


@dataclass(frozen=True, eq=False)
class SpatialIKResult:
    """Solutions of inverse kinematics of a spatial finger for a batch of 3D fingertip targets.

    Attributes
    ----------
    q : ndarray, shape (m, n)
        Joint angles [rad], ``q = S theta``. For an unreachable target, the closest solution the method
        found (flagged in `reachable`), never NaN and never clipped onto the workspace.
    theta : ndarray, shape (m, k)
        Independent coordinates [rad].
    position_error : ndarray, shape (m,)
        Distance from ``fingertip_position(finger, q)`` to each target [m].
    within_limits : ndarray of bool, shape (m,)
        Whether each ``q`` respects the joint limits (``finger.within_limits``, 1e-9 rad slack).
    reachable : ndarray of bool, shape (m,)
        Within limits and within `tolerance` of the target.
    tolerance : float
        Position tolerance used for `reachable` [m].
    method : str
        Name of the method that produced the result.
    success : bool
        Whether every target was reached.
    message : str
        A one-line summary.
    """

    q: NDArray[np.float64]
    theta: NDArray[np.float64]
    position_error: NDArray[np.float64]
    within_limits: NDArray[np.bool_]
    reachable: NDArray[np.bool_]
    tolerance: float
    method: str
    success: bool
    message: str


def make_spatial_result(
    finger: SpatialFinger,
    targets: NDArray[np.float64],
    theta: NDArray[np.float64],
    method: str,
    tolerance: float,
    *,
    note: str = "",
) -> SpatialIKResult:
    """Build a `SpatialIKResult`, measuring errors and limits independently of the method.

    Parameters
    ----------
    finger : SpatialFinger
    targets : ndarray, shape (m, 3)
        Fingertip positions in the base frame [m].
    theta : ndarray, shape (m, k)
        The method's independent coordinates [rad].
    method : str
        Name of the method, stored in the result.
    tolerance : float
        Distance from a target within which it counts as reached [m].
    note : str
        If not empty, appended to the message (e.g. a solver's convergence failures).

    Returns
    -------
    SpatialIKResult
    """
    theta = np.asarray(theta, dtype=float).reshape(len(targets), finger.n_independent)
    q = theta @ finger.coupling_matrix.T
    err = np.linalg.norm(fingertip_position(finger, q) - targets, axis=-1)
    inside = finger.within_limits(q)
    ok, success, msg = judged(err, inside, tolerance, note)
    return SpatialIKResult(
        q=q,
        theta=theta,
        position_error=err,
        within_limits=inside,
        reachable=ok,
        tolerance=float(tolerance),
        method=method,
        success=success,
        message=msg,
    )


class SpatialIKSolver(Protocol):
    """What every spatial inverse-kinematics method provides."""

    name: str

    def solve(self, targets: NDArray[np.float64], *, initial: NDArray[np.float64] | None = None) -> SpatialIKResult:
        """Joint angles that place the fingertip at each of `targets`.

        Parameters
        ----------
        targets : ndarray, shape (m, 3)
            Fingertip positions in the base frame [m].
        initial : ndarray, shape (m, n), optional
            Starting joint angles of iterative methods [rad]; methods that need none ignore it.

        Returns
        -------
        SpatialIKResult
        """
        ...


#: The registered spatial IK methods: name -> factory ``factory(finger, **options) -> SpatialIKSolver``.
SPATIAL_IK_METHODS: Registry[Callable[..., SpatialIKSolver]] = Registry("method")


def register_spatial_ik_method(name: str) -> Callable[[Callable[..., SpatialIKSolver]], Callable[..., SpatialIKSolver]]:
    """Class decorator adding a spatial IK method factory ``factory(finger, **options)`` to `SPATIAL_IK_METHODS`.

    Parameters
    ----------
    name : str
        What users select the method by (``method=``).
    """
    return SPATIAL_IK_METHODS.register(name)


def make_spatial_ik_solver(method: str, finger: SpatialFinger, **options) -> SpatialIKSolver:
    """Instantiate the registered spatial IK method `method` for `finger`.

    Parameters
    ----------
    method : str
        A key of `SPATIAL_IK_METHODS`.
    finger : SpatialFinger
    **options
        Passed to the method's factory.

    Returns
    -------
    SpatialIKSolver

    Raises
    ------
    SmarthandError
        If `method` is not registered, listing the registered ones.
    """
    return SPATIAL_IK_METHODS.lookup(method)(finger, **options)


def as_targets(targets: ArrayLike, name: str = "targets") -> NDArray[np.float64]:
    """`targets` as a finite float array of shape (m, 3); a single point, shape (3,), becomes (1, 3).

    Parameters
    ----------
    targets : array_like, shape (m, 3) or (3,)
        Fingertip positions [m].
    name : str
        The argument's name, used in the error message.

    Returns
    -------
    targets : ndarray, shape (m, 3)
        [m].
    """
    p = as_array(targets, name)
    if p.shape == (3,):
        p = p[None]
    return as_array(p, name, (None, 3))


def spatial_inverse_kinematics(
    finger: SpatialFinger,
    targets: ArrayLike,
    *,
    method: str = "newton",
    initial: ArrayLike | None = None,
    **options,
) -> SpatialIKResult:
    """Joint angles that place the fingertip of a spatial finger at each 3D target.

    Parameters
    ----------
    finger : SpatialFinger
    targets : array_like, shape (m, 3) or (3,)
        Fingertip positions in the finger's base frame [m].
    method : str
        A registered method: see `SPATIAL_IK_METHODS`.
    initial : array_like, shape (m, n) or (n,), optional
        Starting joint angles for iterative methods [rad].
    **options
        Passed to the method's factory.

    Returns
    -------
    SpatialIKResult

    Examples
    --------
    >>> import numpy as np
    >>> from smarthand.kinematics.spatial import fingertip_position
    >>> from smarthand.kinematics.spatial_ik import spatial_inverse_kinematics
    >>> from smarthand.models import paper_thumb
    >>> from smarthand.models.spatial import SpatialFinger
    >>> thumb = SpatialFinger.from_planar(paper_thumb())
    >>> target = fingertip_position(thumb, [0.3, -0.6])
    >>> result = spatial_inverse_kinematics(thumb, target, method="analytic")
    >>> result.success, result.q.round(6)
    (True, array([[ 0.3, -0.6]]))
    """
    p = as_targets(targets)
    q0 = None
    if initial is not None:
        q0 = as_array(initial, "initial")
        q0 = as_array(q0[None] if q0.ndim == 1 else q0, "initial", (len(p), finger.n_joints))
    if not isinstance(finger, SpatialFinger):
        raise SmarthandError(f"`finger` must be a SpatialFinger, got {type(finger).__name__}")
    return make_spatial_ik_solver(method, finger, **options).solve(p, initial=q0)
