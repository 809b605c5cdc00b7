"""The inverse-kinematics protocol, its result object and the method registry."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._registry import Registry
from smarthand._validation import as_array
from smarthand.kinematics.forward import forward_kinematics
from smarthand.models.finger import Finger

__all__ = [
    "IKResult",
    "IKSolver",
    "IK_METHODS",
    "PathIndependent",
    "concatenate_results",
    "inverse_kinematics",
    "make_ik_solver",
    "make_result",
    "register_ik_method",
    "judged",
    "target_seed",
]

#: A solution counts as reaching its target when the fingertip lands within this distance [m].
POSITION_TOLERANCE = 1e-9
#: How far outside a joint limit [rad] an exact method's solution may be put back onto it: at the
#: straight-finger boundary (a singular configuration) its angles carry ~1e-8 rad of round-off.
LIMIT_SLACK = 1e-6


def target_seed(seed: int, target: NDArray[np.float64]) -> np.random.SeedSequence:
    """The seed of one target's search: `seed` and the target's float64 bytes, as integers, for entropy.

    Parameters
    ----------
    seed : int
        A non-negative integer drawn once per solve from the user's `rng` (the planar and the spatial GA).
    target : ndarray, shape (d,)
        Fingertip position [m].

    Returns
    -------
    numpy.random.SeedSequence
        The same for the same `seed` and target, whatever the rest of the batch.
    """
    # + 0.0 turns -0.0 into 0.0: the seed depends on the target's value, not on the sign of a zero
    words = (np.ascontiguousarray(target, dtype=np.float64) + 0.0).view(np.uint64)
    return np.random.SeedSequence([int(seed), *(int(w) for w in words)])


@dataclass(frozen=True)
class IKResult:
    """Solutions of inverse kinematics for a batch of fingertip targets.

    Attributes
    ----------
    q : ndarray, shape (m, n)
        Joint angles [rad]. For an unreachable target, the closest solution the
        method found (flagged in `reachable`), never NaN.
    position_error : ndarray, shape (m,)
        Distance from ``forward_kinematics(q)`` to each target [m].
    within_limits : ndarray of bool, shape (m,)
        Whether each ``q`` respects the joint limits.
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
    position_error: NDArray[np.float64]
    within_limits: NDArray[np.bool_]
    reachable: NDArray[np.bool_]
    tolerance: float
    method: str
    success: bool
    message: str


def make_result(
    finger: Finger,
    targets: NDArray[np.float64],
    q: NDArray[np.float64],
    method: str,
    tolerance: float,
    *,
    note: str = "",
) -> IKResult:
    """Build an `IKResult`, measuring errors and limits independently of the method.

    Parameters
    ----------
    finger : Finger
    targets : ndarray, shape (m, 2)
        Fingertip positions [m].
    q : ndarray, shape (m, n)
        The method's joint angles [rad].
    method : str
        Name of the method, stored in the result.
    tolerance : float
        Distance from a target within which it counts as reached [m].
    note : str
        If not empty, appended to the message (e.g. a solver's convergence failures).

    Returns
    -------
    IKResult
    """
    err = np.linalg.norm(forward_kinematics(finger, q) - targets, axis=-1)
    inside = finger.within_limits(q)
    ok, success, msg = judged(err, inside, tolerance, note)
    return IKResult(
        q=q,
        position_error=err,
        within_limits=inside,
        reachable=ok,
        tolerance=tolerance,
        method=method,
        success=success,
        message=msg,
    )


def judged(
    error: NDArray[np.float64], inside: NDArray[np.bool_], tolerance: float, note: str = ""
) -> tuple[NDArray[np.bool_], bool, str]:
    """Which solutions reach their targets, whether all do, and the one-line summary (planar and spatial IK).

    Parameters
    ----------
    error : ndarray, shape (m,)
        Distance of each solution's fingertip from its target [m].
    inside : ndarray of bool, shape (m,)
        Whether each solution is within the joint limits.
    tolerance : float
        Distance within which a target counts as reached [m].
    note : str
        If not empty, appended to the message.

    Returns
    -------
    reachable : ndarray of bool, shape (m,)
    success : bool
    message : str
    """
    ok = inside & (error <= tolerance)
    n_bad = int(np.count_nonzero(~ok))
    msg = "all targets reached" if n_bad == 0 else f"{n_bad} of {len(ok)} targets not reached within the joint limits"
    return ok, n_bad == 0, f"{msg}; {note}" if note else msg


class IKSolver(Protocol):
    """What every inverse-kinematics method provides."""

    name: str

    def solve(self, targets: NDArray[np.float64], *, initial: NDArray[np.float64] | None = None) -> IKResult:
        """Joint angles that place the fingertip at each of `targets`.

        Parameters
        ----------
        targets : ndarray, shape (m, 2)
            Fingertip positions [m].
        initial : ndarray, shape (m, n), optional
            Starting joint angles of iterative methods [rad]; methods that need none ignore it.

        Returns
        -------
        IKResult
        """
        ...


class PathIndependent:
    """Mixin of a method whose solution of a target does not depend on the others or on a seed.

    Its `solve_path` is `solve` on the whole path at once (what `smarthand.kinematics.reference.solve_path`
    calls), the same answers as solving node by node.
    """

    def solve_path(self, targets: NDArray[np.float64]) -> IKResult:
        """Solve every target of a path in one call.

        Parameters
        ----------
        targets : ndarray, shape (m, 2) or (m, 3)
            Fingertip positions along the path [m] (planar, or spatial in the finger's base frame).
        """
        return self.solve(targets)


def concatenate_results(results: list[IKResult]) -> IKResult:
    """One `IKResult` for consecutive batches of targets (e.g. the nodes of a path solved one by one).

    Parameters
    ----------
    results : list of IKResult
        Of one method and tolerance, at least one.
    """
    ok = np.concatenate([r.reachable for r in results])
    n_bad = int(np.count_nonzero(~ok))
    notes = [r.message for r in results if not r.success]
    msg = "all targets reached" if n_bad == 0 else f"{n_bad} of {len(ok)} targets not reached within the joint limits"
    return IKResult(
        q=np.concatenate([r.q for r in results]),
        position_error=np.concatenate([r.position_error for r in results]),
        within_limits=np.concatenate([r.within_limits for r in results]),
        reachable=ok,
        tolerance=results[0].tolerance,
        method=results[0].method,
        success=n_bad == 0,
        message=msg if not notes else f"{msg}; first: {notes[0]}",
    )


#: The registered IK methods: name -> factory ``factory(finger, **options) -> IKSolver``.
IK_METHODS: Registry[Callable[..., IKSolver]] = Registry("method")


def register_ik_method(name: str) -> Callable[[Callable[..., IKSolver]], Callable[..., IKSolver]]:
    """Class decorator adding an IK method factory ``factory(finger, **options)`` to `IK_METHODS`.

    Parameters
    ----------
    name : str
        What users select the method by (``method=``, ``--method``, ``fingers.<name>.ik``).
    """
    return IK_METHODS.register(name)


def make_ik_solver(method: str, finger: Finger, **options) -> IKSolver:
    """Instantiate the registered IK method `method` for `finger`.

    Parameters
    ----------
    method : str
        A key of `IK_METHODS`.
    finger : Finger
    **options
        Passed to the method's factory.

    Raises
    ------
    SmarthandError
        If `method` is not registered.
    """
    return IK_METHODS.lookup(method)(finger, **options)


def inverse_kinematics(
    finger: Finger, targets: ArrayLike, *, method: str = "newton", initial: ArrayLike | None = None, **options
) -> IKResult:
    """Joint angles that place the fingertip at each target (eqs. 10-11, 18-19).

    Parameters
    ----------
    finger : Finger
    targets : array_like, shape (m, 2) or (2,)
        Fingertip positions [m].
    method : str
        A registered method: see `IK_METHODS`.
    initial : array_like, shape (m, n), optional
        Starting joint angles for iterative methods [rad].
    **options
        Passed to the method's factory.

    Returns
    -------
    IKResult

    Examples
    --------
    Recover the configuration of the paper's thumb from its fingertip position:

    >>> from smarthand.kinematics import forward_kinematics, inverse_kinematics
    >>> from smarthand.models import paper_thumb
    >>> thumb = paper_thumb()
    >>> target = forward_kinematics(thumb, [0.3, -0.6])
    >>> result = inverse_kinematics(thumb, target, method="analytic")
    >>> result.success, result.message
    (True, 'all targets reached')
    >>> result.q.round(6)
    array([[ 0.3, -0.6]])
    """
    p = as_array(targets, "targets")
    if p.shape == (2,):
        p = p[None]
    p = as_array(p, "targets", (None, 2))
    q0 = None
    if initial is not None:
        q0 = as_array(initial, "initial")
        q0 = as_array(q0[None] if q0.ndim == 1 else q0, "initial", (len(p), finger.n_joints))
    return make_ik_solver(method, finger, **options).solve(p, initial=q0)
