r"""Evolutionary inverse kinematics of spatial fingers: differential evolution, then a Newton polish.

Minimises :math:`\lVert p(S\theta) - p^*\rVert^2` over the box of independent coordinates the joint limits imply
(`SpatialFinger.independent_limits`) with SciPy's `scipy.optimize.differential_evolution`, as the planar
`smarthand.kinematics.ik.ga.GeneticIK` does (vectorised populations; each target's search seeded from the user's
seed and the target's own coordinates, so a target's answer does not depend on the rest of the batch). The
evolution locates the basin; a few damped least-squares Newton steps (`spatial_newton_solve`) from its best
member then polish the answer to round-off. The polish is kept only if it stays inside the box and lands
closer to the target, so the answer is always within the limits the search respected; a target that is not
reached keeps its miss (flagged, never clipped).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smarthand.kinematics.ik.base import PathIndependent, target_seed
from smarthand.kinematics.spatial import fingertip_position
from smarthand.kinematics.spatial_ik.base import (
    POSITION_TOLERANCE,
    SpatialIKResult,
    bounded_box,
    make_spatial_result,
    register_spatial_ik_method,
)
from smarthand.kinematics.spatial_ik.newton import spatial_newton_solve
from smarthand.models.spatial import SpatialFinger

__all__ = ["SpatialGeneticIK"]


@register_spatial_ik_method("ga")
class SpatialGeneticIK(PathIndependent):
    """Differential evolution on the squared fingertip miss within the joint limits, then a Newton polish.

    Parameters
    ----------
    finger : SpatialFinger
    rng : numpy.random.Generator, int or None
        Seed. `solve` draws one integer from it and seeds each target's search with that integer and the
        target itself: the same seed and target give the same solution, whatever else is in the batch.
    popsize : int
        Population size multiplier (SciPy's ``popsize``).
    maxiter : int
        Maximum generations.
    tol, atol : float
        SciPy's relative and absolute convergence tolerances on the spread of the population's costs (squared
        misses in units of the reach squared, `SpatialFinger.reach`): the default stops once the misses agree within
        about 1e-5 reach, enough for the polish to converge.
    polish_iterations : int
        Newton steps of the polish (0: the evolution's best member as it is).
    tolerance : float
        Position tolerance for `SpatialIKResult.reachable` [m].
    """

    name = "ga"

    def __init__(
        self,
        finger: SpatialFinger,
        *,
        rng: np.random.Generator | int | None = 0,
        popsize: int = 15,
        maxiter: int = 300,
        tol: float = 0.0,
        atol: float = 1e-10,
        polish_iterations: int = 20,
        tolerance: float = POSITION_TOLERANCE,
    ):
        self.finger = finger
        self.rng = rng
        self.popsize = popsize
        self.maxiter = maxiter
        self.tol = tol
        self.atol = atol
        self.polish_iterations = polish_iterations
        self.tolerance = float(tolerance)

    def solve(self, targets: NDArray[np.float64], *, initial: NDArray[np.float64] | None = None) -> SpatialIKResult:
        """One seeded differential-evolution search per target, each polished by Newton steps.

        Parameters
        ----------
        targets : ndarray, shape (m, 3)
            Fingertip positions in the base frame [m].
        initial : ndarray, shape (m, n), optional
            Ignored: each search starts from its own random population.

        Returns
        -------
        SpatialIKResult
            Searches that did not converge are named in its message.
        """
        from scipy.optimize import differential_evolution  # here, not at import (0.2 s)

        f = self.finger
        S = f.coupling_matrix
        targets = np.asarray(targets, dtype=float)
        box = bounded_box(f)
        bounds = list(map(tuple, box))
        scale = 1.0 / f.reach
        seed = int(np.random.default_rng(self.rng).integers(2**63))
        theta = np.empty((len(targets), f.n_independent))
        failures = []
        for i, target in enumerate(targets):

            def cost(th: NDArray[np.float64], target=target) -> NDArray[np.float64]:
                # vectorized: th has shape (k, popsize); lengths in units of the reach, so tolerances are well posed
                d = (fingertip_position(f, np.atleast_2d(th.T) @ S.T) - target) * scale
                return np.sum(d * d, axis=-1)

            res = differential_evolution(
                cost,
                bounds,
                rng=np.random.default_rng(target_seed(seed, target)),
                popsize=self.popsize,
                maxiter=self.maxiter,
                tol=self.tol,
                atol=self.atol,
                polish=False,
                vectorized=True,
                updating="deferred",
            )
            theta[i] = res.x
            if not res.success:
                failures.append((i, target, str(res.message)))
        if self.polish_iterations > 0 and len(targets):
            polished = spatial_newton_solve(f, targets, theta, max_iterations=self.polish_iterations)
            err = np.linalg.norm(fingertip_position(f, theta @ S.T) - targets, axis=-1)
            err_p = np.linalg.norm(fingertip_position(f, polished @ S.T) - targets, axis=-1)
            inside = np.all((polished >= box[:, 0]) & (polished <= box[:, 1]), axis=-1)
            better = inside & (err_p < err)
            theta[better] = polished[better]
        note = ""
        if failures:
            i, (x, y, z), reason = failures[0]
            note = (
                f"differential evolution did not converge for {len(failures)} target(s) "
                f"(first: #{i}, at ({x:.6g}, {y:.6g}, {z:.6g}) m): {reason}"
            )
        return make_spatial_result(f, targets, theta, self.name, self.tolerance, note=note)
