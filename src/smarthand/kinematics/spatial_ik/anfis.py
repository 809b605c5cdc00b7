r"""Inverse kinematics of spatial fingers by ANFIS networks: `SpatialANFISIK`.

One `~smarthand.learning.ANFISRegressor` per independent coordinate, trained on seeded samples of the finger's
joint-limited workspace (`sample_independent`, what `smarthand.kinematics.spatial_workspace` samples), as the planar
`smarthand.kinematics.ik.anfis.ANFISIK` is. The networks see the target through one of three transforms:

``"cartesian"``
    the three coordinates of the target relative to the knuckle (the first joint's origin), base frame; any
    chain.
``"polar"``, ``"stretch"``
    for a chain of the structure of `decompose` (an optional abduction joint, then a planar chain): the
    in-plane distance :math:`r` of the target from the base flexion joint once the abduction is undone, or
    :math:`\sqrt{1 - r/L}` (:math:`L` the planar chain's reach, unfolding the square-root singularity at the
    stretched finger), the direction :math:`\varphi` of the target in the flexion plane and, with an abduction
    joint, its angle from the target's azimuth about the abduction axis (`SpatialAnalyticIK`'s first branch).
    The angles are unwrapped around their values at the centre of the joint box. In these features the
    abduction coordinate is the azimuth itself, the base coordinate is :math:`\varphi - g(r)` and the shape
    coordinate :math:`h(r)`: rules linear in the angles need no partition of them, so the default sixteen
    membership functions on the radial input and one on each angle suffice, as in the planar case.

A three-joint planar finger (`SpatialFinger.from_planar`) has two independent coordinates and its targets lie
in the plane z = 0: its features are two, the axial coordinate being no input (a target off the plane is then
flagged by its error, never projected silently).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError
from smarthand.kinematics.ik.anfis import IK_TOLERANCE
from smarthand.kinematics.ik.base import PathIndependent
from smarthand.kinematics.spatial import fingertip_position
from smarthand.kinematics.spatial_ik.analytic import SpatialAnalyticIK
from smarthand.kinematics.spatial_ik.base import (
    SpatialIKResult,
    as_targets,
    bounded_box,
    knuckle,
    make_spatial_result,
    register_spatial_ik_method,
    sample_independent,
)
from smarthand.learning import ANFISRegressor
from smarthand.models.spatial import SpatialFinger

__all__ = ["SPATIAL_IK_INPUTS", "SpatialANFISIK"]

#: Input transforms of the fingertip target offered by `SpatialANFISIK` (see the module docstring).
SPATIAL_IK_INPUTS = ("cartesian", "polar", "stretch")


def _unwrap(angle: NDArray[np.float64], around: float) -> NDArray[np.float64]:
    return around + (angle - around + np.pi) % (2 * np.pi) - np.pi


@register_spatial_ik_method("anfis")
class SpatialANFISIK(PathIndependent):
    """Inverse kinematics of a spatial finger by ANFIS networks, one per independent coordinate.

    Parameters
    ----------
    finger : SpatialFinger
        Its box of independent coordinates must be bounded; ``"polar"`` and ``"stretch"`` need the structure
        of `decompose`.
    inputs : {"stretch", "polar", "cartesian"}
        Transform of the target fed to the networks (see the module docstring).
    n_mfs : int or tuple of int, optional
        Membership functions per input (`ANFISRegressor`). Default: sixteen on the radial input and one on each
        angle for ``"polar"``/``"stretch"``, four per coordinate for ``"cartesian"``.
    mf : {"gauss", "gbell"}
        Membership family.
    epochs : int
        Epochs of hybrid learning per network.
    n_train : int
        Training samples of the joint-limited workspace.
    rng : numpy.random.Generator, int or None
        Seed of the training samples: the same seed gives the same networks.
    tolerance : float
        Position tolerance [m] of `SpatialIKResult.reachable` (default 1e-4 m, the paper's ANFIS accuracy).
    callback : callable, optional
        ``callback(coordinate, epoch, train_error, check_error)`` after each epoch of each network; returning
        True stops that network's training.

    Attributes
    ----------
    models : list of ANFISRegressor
    """

    name = "anfis"

    def __init__(
        self,
        finger: SpatialFinger,
        *,
        inputs: str = "stretch",
        n_mfs: int | tuple[int, ...] | None = None,
        mf: str = "gauss",
        epochs: int = 50,
        n_train: int = 2000,
        rng: np.random.Generator | int | None = 0,
        tolerance: float = IK_TOLERANCE,
        callback: Callable[[int, int, float, float], bool | None] | None = None,
    ):
        if inputs not in SPATIAL_IK_INPUTS:
            raise SmarthandError(f"`inputs` must be one of {list(SPATIAL_IK_INPUTS)}, got {inputs!r}")
        if not (isinstance(tolerance, (int, float)) and tolerance > 0):
            raise SmarthandError(f"`tolerance` must be a number > 0 [m], got {tolerance!r}")
        if not np.all(np.isfinite(finger.independent_limits)):
            raise SmarthandError(
                f"finger {finger.name!r} has an unbounded independent coordinate: ANFIS needs a bounded box"
            )
        self.finger = finger
        self.inputs = inputs
        self.tolerance = float(tolerance)
        self._knuckle = knuckle(finger)
        self._analytic = None
        if inputs != "cartesian":
            try:
                self._analytic = SpatialAnalyticIK(finger)
            except SmarthandError as exc:
                raise SmarthandError(
                    f"`inputs` {inputs!r} needs the analytic structure: {exc}; or use 'cartesian'"
                ) from None
            dec = self._analytic.decomposition
            #: The planar chain's reach [m], the length of the stretched chain (the radial input's scale).
            self._length = float(np.sum(np.linalg.norm(dec.segments, axis=1)))
            q_centre = finger.coupling_matrix @ bounded_box(finger).mean(axis=1)
            # the angles at the centre of the joint box, around which the targets' angles are unwrapped
            self._psi0 = float(q_centre[0]) if dec.abduction is not None else 0.0
            self._phi0 = 0.0
            w, _ = self._reduced(fingertip_position(finger, q_centre)[None])
            self._phi0 = float(np.arctan2(w[0, 1], w[0, 0]))
        n_features = len(self.features(self._knuckle[None])[0])
        if n_mfs is None:
            n_mfs = (4,) * n_features if inputs == "cartesian" else (16,) + (1,) * (n_features - 1)
        theta = sample_independent(finger, n_train, rng=rng)
        F = self.features(fingertip_position(finger, theta @ finger.coupling_matrix.T))
        self.models = []
        for j in range(finger.n_independent):
            cb = None if callback is None else (lambda e, t, c, j=j: callback(j, e, t, c))
            model = ANFISRegressor(n_mfs=n_mfs, mf=mf, epochs=epochs)
            self.models.append(model.fit(F, theta[:, j], callback=cb))

    def _reduced(self, targets: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each target in the flexion plane once the abduction is undone, shape (m, 2) [m], relative to the base
        joint, and the abduction angle, shape (m,) [rad] (the first branch of `SpatialAnalyticIK`)."""
        dec = self._analytic.decomposition
        if dec.abduction is None:
            return (targets - dec.base_origin) @ dec.plane_basis.T, np.zeros(len(targets))
        a, b = dec.flexion_axis, dec.abduction_axis
        c = np.cross(b, a)
        rel = targets - dec.knuckle
        A, C, B = rel @ a, rel @ c, rel @ b
        h = dec.offset
        gam = np.sqrt(np.maximum(A * A + C * C - h * h, 0.0))
        # of the two branches (pi apart when h = 0), the one nearer the abduction at the centre of the joint box:
        # continuous over a workspace whose abduction range is narrower than the branches' separation
        psi = np.stack([np.arctan2(C, A) - np.arctan2(sg * gam, h) for sg in (1.0, -1.0)])
        near = np.argmin(np.abs(_unwrap(psi, self._psi0) - self._psi0), axis=0)
        sg = np.where(near == 0, 1.0, -1.0)
        planar = dec.knuckle + h * a + (sg * gam)[:, None] * c + B[:, None] * b
        return (planar - dec.base_origin) @ dec.plane_basis.T, psi[near, np.arange(len(targets))]

    def features(self, targets: ArrayLike) -> NDArray[np.float64]:
        """Network inputs of fingertip targets (see the module docstring).

        Parameters
        ----------
        targets : array_like, shape (m, 3)
            Fingertip positions in the base frame [m].

        Returns
        -------
        features : ndarray, shape (m, d)
            ``d = 3`` for ``"cartesian"``; 2 (no abduction) or 3 otherwise.
        """
        p = as_targets(targets)
        if self.inputs == "cartesian":
            return p - self._knuckle
        w, psi = self._reduced(p)
        r = np.hypot(w[:, 0], w[:, 1])
        radial = r if self.inputs == "polar" else np.sqrt(np.maximum(1.0 - r / self._length, 0.0))
        columns = [radial, _unwrap(np.arctan2(w[:, 1], w[:, 0]), self._phi0)]
        if self._analytic.decomposition.abduction is not None:
            columns.append(_unwrap(psi, self._psi0))
        return np.column_stack(columns)

    def solve(self, targets: NDArray[np.float64], *, initial: NDArray[np.float64] | None = None) -> SpatialIKResult:
        """Independent coordinates predicted by the networks; nothing is clipped, the result flags misses.

        Parameters
        ----------
        targets : ndarray, shape (m, 3)
            Fingertip positions in the base frame [m].
        initial : ndarray, shape (m, n), optional
            Ignored (the networks are not iterative).

        Returns
        -------
        SpatialIKResult
        """
        p = as_targets(targets)
        F = self.features(p)
        theta = np.column_stack([model.predict(F) for model in self.models])
        return make_spatial_result(self.finger, p, theta, self.name, self.tolerance)
