r"""Evolutionary inverse kinematics as the paper states it (eqs. 18-19).

Minimises :math:`f_1^2 + f_2^2`, the squared fingertip miss, over the box of
independent coordinates allowed by the joint limits, with SciPy's
`scipy.optimize.differential_evolution` (an evolutionary algorithm of the
genetic family: mutation, crossover, selection). It was chosen over DEAP and
PyGAD because it is maintained with SciPy (already a dependency), is seeded by
a `numpy.random.Generator`, evaluates a whole population per call
(``vectorized=True``), and can finish with a gradient polish (L-BFGS-B within
the bounds). Each target gets its own child seed, so a target's solution does
not depend on the others in the batch.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import differential_evolution

from smarthand.kinematics.forward import forward_kinematics
from smarthand.kinematics.ik.base import POSITION_TOLERANCE, IKResult, make_result, register_ik_method
from smarthand.models.finger import Finger

__all__ = ["GeneticIK"]


@register_ik_method("ga")
class GeneticIK:
    """Differential evolution on :math:`f_1^2 + f_2^2` within the joint limits.

    Parameters
    ----------
    finger : Finger
    rng : numpy.random.Generator, int or None
        Seed; the same seed and targets give the same solutions.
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
        f = self.finger
        S = f.coupling_matrix
        bounds = list(map(tuple, f.independent_limits))
        seeds = np.random.SeedSequence(int(np.random.default_rng(self.rng).integers(2**63))).spawn(len(targets))
        q = np.empty((len(targets), f.n_joints))
        failures = []
        for i, (target, seed) in enumerate(zip(targets, seeds)):

            def cost(theta: NDArray[np.float64], target=target) -> NDArray[np.float64]:
                # vectorized: theta has shape (k, popsize); scale to mm^2 so tolerances are well posed
                d = forward_kinematics(f, (S @ np.atleast_2d(theta.T).T).T) - target
                return 1e6 * np.sum(d * d, axis=-1)

            res = differential_evolution(
                cost,
                bounds,
                rng=np.random.default_rng(seed),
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
                failures.append(i)
                reason = str(res.message)
        note = ""
        if failures:
            note = (
                f"differential evolution did not converge for {len(failures)} target(s) "
                f"(first: #{failures[0]}): {reason}"
            )
        return make_result(f, targets, q, self.name, self.tolerance, note=note)
