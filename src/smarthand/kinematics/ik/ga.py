r"""Evolutionary inverse kinematics as the paper states it (eqs. 18-19).

Minimises :math:`f_1^2 + f_2^2`, the squared fingertip miss, over the box of
independent coordinates allowed by the joint limits, with SciPy's
`scipy.optimize.differential_evolution` (an evolutionary algorithm of the
genetic family: mutation, crossover, selection). It was chosen over DEAP and
PyGAD because it is maintained with SciPy (already a dependency), is seeded by
a `numpy.random.Generator`, evaluates a whole population per call
(``vectorized=True``), and can finish with a gradient polish (L-BFGS-B within
the bounds). Each target's search is seeded from the user's seed and the
target's own coordinates (`target_seed`), so a target's solution does not
depend on the others in the batch, nor on its position there.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smarthand.kinematics.forward import forward_kinematics
from smarthand.kinematics.ik.base import (
    POSITION_TOLERANCE,
    IKResult,
    PathIndependent,
    make_result,
    register_ik_method,
    target_seed,
)
from smarthand.models.finger import Finger

__all__ = ["GeneticIK"]


@register_ik_method("ga")
class GeneticIK(PathIndependent):
    """Differential evolution on :math:`f_1^2 + f_2^2` within the joint limits.

    Parameters
    ----------
    finger : Finger
    rng : numpy.random.Generator, int or None
        Seed. `solve` draws one integer from it and seeds each target's
        search with that integer and the target itself, so the same seed and
        target give the same solution, whatever else is in the batch.
    popsize : int
        Population size multiplier (SciPy's ``popsize``).
    maxiter : int
        Maximum generations.
    tol : float
        SciPy's relative convergence tolerance on the population's spread.
    polish : bool
        Finish each search with L-BFGS-B inside the bounds.
    tolerance : float
        Position tolerance for `IKResult.reachable` [m].
    """

    name = "ga"

    def __init__(
        self,
        finger: Finger,
        *,
        rng: np.random.Generator | int | None = 0,
        popsize: int = 20,
        maxiter: int = 400,
        tol: float = 1e-12,
        polish: bool = False,
        tolerance: float = POSITION_TOLERANCE,
    ):
        self.finger = finger
        self.rng = rng
        self.popsize = popsize
        self.maxiter = maxiter
        self.tol = tol
        self.polish = polish
        self.tolerance = tolerance

    def solve(self, targets: NDArray[np.float64], *, initial: NDArray[np.float64] | None = None) -> IKResult:
        """One seeded differential-evolution search per target over the box of independent coordinates.

        Parameters
        ----------
        targets : ndarray, shape (m, 2)
            Fingertip positions [m].
        initial : ndarray, shape (m, n), optional
            Ignored: each search starts from its own random population.

        Returns
        -------
        IKResult
            Searches that did not converge are named in its message.
        """
        f = self.finger
        S = f.coupling_matrix
        bounds = list(map(tuple, f.independent_limits))
        seed = int(np.random.default_rng(self.rng).integers(2**63))
        q = np.empty((len(targets), f.n_joints))
        failures = []
        from scipy.optimize import differential_evolution  # here, not at import (0.2 s)

        for i, target in enumerate(targets):

            def cost(theta: NDArray[np.float64], target=target) -> NDArray[np.float64]:
                # vectorized: theta has shape (k, popsize); scale to mm^2 so tolerances are well posed
                d = forward_kinematics(f, (S @ np.atleast_2d(theta.T).T).T) - target
                return 1e6 * np.sum(d * d, axis=-1)

            res = differential_evolution(
                cost,
                bounds,
                rng=np.random.default_rng(target_seed(seed, target)),
                popsize=self.popsize,
                maxiter=self.maxiter,
                tol=self.tol,
                atol=1e-24,
                polish=self.polish,
                vectorized=True,
                updating="deferred",
            )
            q[i] = S @ res.x
            if not res.success:
                failures.append((i, target, str(res.message)))
        note = ""
        if failures:
            i, (x, y), reason = failures[0]
            note = (
                f"differential evolution did not converge for {len(failures)} target(s) "
                f"(first: #{i}, at ({x:.6g}, {y:.6g}) m): {reason}"
            )
        return make_result(f, targets, q, self.name, self.tolerance, note=note)
