r"""Damped least-squares Newton inverse kinematics of spatial fingers, in the independent coordinates.

Solves :math:`f(\theta) = p(S\theta) - p^* = 0` (three equations, ``k`` unknowns) with damped least-squares
steps (Levenberg's form),

.. math:: \Delta\theta = -(J_\theta^T J_\theta + \mu I)^{-1} J_\theta^T f
          = -J_\theta^T (J_\theta J_\theta^T + \mu I)^{-1} f,

the first form for ``k <= 3`` (a square or tall system: Gauss-Newton on a consistent least-squares problem,
quadratic where the target is reached) and the second, the same step, for redundant chains (``k > 3``: the
minimum-norm step, which leaves the null space of :math:`J_\theta` alone); a step is shortened so that no
coordinate moves by more than `MAX_STEP`. Lengths are in units of
`SpatialFinger.reach`, so :math:`\mu` and the stopping rule do not depend on the finger's size. Each target starts
from the given joint angles (path continuation) or from a seeded set of starts in the joint-limited box
(its centre first); the first solution within the joint limits and the tolerance is kept.
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from smarthand._cache import source_module
from smarthand._validation import SmarthandError
from smarthand.kinematics.ik.newton import damped_newton
from smarthand.kinematics.spatial import coupled_fingertip_jacobian, fingertip_position
from smarthand.kinematics.spatial_ik.base import (
    LIMIT_SLACK,
    POSITION_TOLERANCE,
    SpatialIKResult,
    bounded_box,
    make_spatial_result,
    register_spatial_ik_method,
)
from smarthand.models.spatial import SpatialFinger

__all__ = ["MAX_STEP", "SpatialNewtonIK", "spatial_newton_solve"]

#: The largest change of any independent coordinate in one Newton step [rad].
MAX_STEP = 0.5


def spatial_newton_solve(
    finger: SpatialFinger,
    targets: NDArray[np.float64],
    theta0: NDArray[np.float64],
    *,
    max_iterations: int = 50,
    damping: float = 1e-14,
    fixed: NDArray[np.bool_] | None = None,
) -> NDArray[np.float64]:
    r"""Damped least-squares Newton iterations from `theta0` for `targets` (see the module docstring).

    Each target iterates until its largest step is below 1e-15 rad, or for `max_iterations`.

    Parameters
    ----------
    finger : SpatialFinger
    targets : ndarray, shape (m, 3)
        Fingertip positions in the base frame [m].
    theta0 : ndarray, shape (m, k)
        Starting independent coordinates [rad].
    max_iterations : int
        Largest number of steps.
    damping : float
        :math:`\mu` (dimensionless: the Jacobian is in units of the reach per radian).
    fixed : ndarray of bool, shape (m, k), optional
        Coordinates held at their starting values (the reduced problem on a joint limit).

    Returns
    -------
    theta : ndarray, shape (m, k)
        Independent coordinates [rad]; not checked against the targets or the limits.
    """
    S = finger.coupling_matrix

    def residual_and_jacobian(th, active):
        return fingertip_position(finger, th @ S.T) - targets[active], coupled_fingertip_jacobian(finger, th)

    # a step longer than MAX_STEP is shortened to it: far from a solution (near a singular Jacobian) a full
    # step throws the coordinates many turns away, where a coupled joint cannot be brought back
    return damped_newton(
        residual_and_jacobian, theta0, unit=1.0 / finger.reach, max_iterations=max_iterations, damping=damping,
        fixed=fixed, max_step=MAX_STEP,
    )  # fmt: skip


@lru_cache(maxsize=1)
def _kernels() -> ModuleType:
    """The compiled continuation (`newton_kernels.py`), from the on-disk cache."""
    text = "\n\n".join(
        resources.files(package).joinpath(f).read_text(encoding="utf-8")
        for package, f in (
            ("smarthand.kinematics.spatial_ik", "newton_kernels.py"),
            ("smarthand.kinematics.ik", "small_solve.py"),
        )
    )  # the solve's text in the same generated module (compiled and cached with it, its text in the cache key)
    names = ("solve_small", "_newton", "_work", "spatial_newton_path", "spatial_newton_each")
    body = (
        text
        + "\n\nfrom numba import njit as _njit  # noqa: E402\n\n"
        + "".join(f"{name} = _njit(cache=True)({name})\n" for name in names)
    )
    return source_module("spatial_newton_path", body)


def _chain_arrays(finger: SpatialFinger) -> tuple[NDArray[np.float64], ...]:
    """The chain as the compiled continuation reads it: placements' rotations and origins, axes, the tip."""
    return (
        np.array([j.rotation for j in finger.joints]),
        np.array([j.xyz for j in finger.joints]),
        np.array([j.axis for j in finger.joints]),
        np.array(finger.tip, dtype=float),
    )


@register_spatial_ik_method("newton")
class SpatialNewtonIK:
    """Damped least-squares Newton for any spatial chain, with its joint limits and coupling.

    Parameters
    ----------
    finger : SpatialFinger
    tolerance : float
        Distance from a target within which it counts as reached [m].
    starts : int
        Starting points tried in turn for a target not yet reached: the centre of the joint-limited box of
        independent coordinates (`SpatialFinger.independent_limits`, an unbounded side taken at :math:`\\pm\\pi`), then
        ``starts - 1`` seeded uniform draws in it.
    max_iterations : int
        Largest number of steps from each start.
    rng : numpy.random.Generator, int or None
        Seed of the starts (drawn once, when the solver is built).
    """

    name = "newton"

    def __init__(
        self,
        finger: SpatialFinger,
        *,
        tolerance: float = POSITION_TOLERANCE,
        starts: int = 32,
        max_iterations: int = 50,
        rng: np.random.Generator | int | None = 0,
    ):
        if not isinstance(starts, (int, np.integer)) or isinstance(starts, bool) or starts < 1:
            raise SmarthandError(f"`starts` must be a positive int, got {starts!r}")
        if not isinstance(max_iterations, (int, np.integer)) or isinstance(max_iterations, bool) or max_iterations < 1:
            raise SmarthandError(f"`max_iterations` must be a positive int, got {max_iterations!r}")
        self.finger = finger
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        box = bounded_box(finger)
        draws = np.random.default_rng(rng).uniform(box[:, 0], box[:, 1], size=(int(starts) - 1, len(box)))
        #: Starting independent coordinates, shape (starts, k) [rad].
        self.starts = np.vstack([box.mean(axis=1), draws])
        self._pinv = np.linalg.pinv(finger.coupling_matrix)

    def solve(self, targets: NDArray[np.float64], *, initial: NDArray[np.float64] | None = None) -> SpatialIKResult:
        """Newton from `initial`, then from each start in turn for the targets not yet reached.

        A target keeps the first solution within the joint limits and `tolerance`; one never reached keeps
        the solution from `initial` or, without it, from the first start (flagged, never clipped).

        Parameters
        ----------
        targets : ndarray, shape (m, 3)
            Fingertip positions in the base frame [m].
        initial : ndarray, shape (m, n), optional
            Starting joint angles [rad] (e.g. the previous node of a path).

        Returns
        -------
        SpatialIKResult
        """
        f = self.finger
        targets = np.asarray(targets, dtype=float)
        m, k = len(targets), f.n_independent
        best = np.zeros((m, k))
        done = np.zeros(m, dtype=bool)
        if initial is not None:
            best = self._converge(targets, np.asarray(initial, dtype=float) @ self._pinv.T)
            done = self._ok(targets, best)
        todo = np.flatnonzero(~done)
        for i, th0 in enumerate(self.starts):
            if len(todo) == 0:
                break
            theta = self._converge(targets[todo], np.tile(th0, (len(todo), 1)))
            ok = self._ok(targets[todo], theta)
            keep = ok if (initial is not None or i > 0) else np.ones(len(todo), dtype=bool)
            best[todo[keep]] = theta[keep]
            todo = todo[~ok]
        return make_spatial_result(f, targets, best, self.name, self.tolerance)

    def solve_path(self, targets: NDArray[np.float64]) -> SpatialIKResult:
        """Solve a path of targets by continuation: each node's Newton iteration starts from the previous solution.

        The first node is solved as by `solve` (from the starts). For at most three independent coordinates
        the continuation runs in compiled code (`newton_kernels.py`, the iteration of `spatial_newton_solve`),
        each node then settled into its limits as `solve` does; from the first node not reached that way on,
        and for redundant chains, node by node: a node not reached from the previous solution is solved again
        as `solve` with ``initial`` (the previous solution, then every start).

        Parameters
        ----------
        targets : ndarray, shape (m, 3)
            Fingertip positions along the path, in the base frame [m].

        Returns
        -------
        SpatialIKResult
        """
        f = self.finger
        targets = np.ascontiguousarray(targets, dtype=float)
        theta = np.empty((len(targets), f.n_independent))
        S = f.coupling_matrix
        theta[0] = self.solve(targets[:1]).theta[0]
        start = 1
        if len(targets) > 1 and f.n_independent <= 3:
            raw = np.empty((len(targets) - 1, f.n_independent))
            _kernels().spatial_newton_path(
                *_chain_arrays(f), S, theta[0].copy(), targets[1:], 1.0 / f.reach, 1e-14, MAX_STEP,
                self.max_iterations, raw,
            )  # fmt: skip
            theta[1:] = self._settle(targets[1:], raw)
            bad = np.flatnonzero(~self._ok(targets, theta))
            start = int(bad[0]) if len(bad) else len(targets)
        for i in range(max(start, 1), len(targets)):
            node = targets[i : i + 1]
            th = self._converge(node, theta[i - 1 : i])
            if not self._ok(node, th)[0]:
                th = self.solve(node, initial=theta[i - 1 : i] @ S.T).theta
            theta[i] = th[0]
        return make_spatial_result(f, targets, theta, self.name, self.tolerance)

    def _converge(self, targets: NDArray[np.float64], theta0: NDArray[np.float64]) -> NDArray[np.float64]:
        """Newton from `theta0`, then `_settle`: compiled for at most three independent coordinates
        (`newton_kernels.py`), else `spatial_newton_solve`."""
        f = self.finger
        if f.n_independent <= 3:
            theta = np.empty((len(targets), f.n_independent))
            _kernels().spatial_newton_each(
                *_chain_arrays(f), f.coupling_matrix, np.ascontiguousarray(theta0, dtype=float),
                np.ascontiguousarray(targets, dtype=float), 1.0 / f.reach, 1e-14, MAX_STEP, self.max_iterations,
                theta,
            )  # fmt: skip
        else:
            theta = spatial_newton_solve(f, targets, theta0, max_iterations=self.max_iterations)
        return self._settle(targets, theta)

    def _settle(self, targets: NDArray[np.float64], theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Converged coordinates brought into the limits where only nominally out.

        Each joint that is its own independent coordinate (coefficient 1) is shifted by whole turns towards
        the centre of its limits (the fingertip is 2 pi periodic in it) and re-converged; coordinates within
        `LIMIT_SLACK` outside the box are put on it and the others re-converged with them held there (at a
        singular corner Newton stops ~1e-8 rad outside), as the planar `NewtonIK` does.
        """
        f = self.finger
        S = f.coupling_matrix
        lim = f.limits_array
        q = theta @ S.T
        shifted = np.zeros(len(q), dtype=bool)
        for i, row in enumerate(S):
            nz = np.flatnonzero(row)
            if len(nz) == 1 and np.count_nonzero(S[:, nz[0]]) == 1 and abs(row[nz[0]]) == 1.0:
                turns = np.round((q[:, i] - lim[i].mean()) / (2 * np.pi))
                q[:, i] -= 2 * np.pi * turns
                shifted |= turns != 0
        theta = q @ self._pinv.T
        if shifted.any():
            theta[shifted] = spatial_newton_solve(f, targets[shifted], theta[shifted], max_iterations=5)
        box = f.independent_limits
        near = (theta >= box[:, 0] - LIMIT_SLACK) & (theta <= box[:, 1] + LIMIT_SLACK)
        clipped = near & ((theta < box[:, 0]) | (theta > box[:, 1]))
        theta = np.where(near, np.clip(theta, box[:, 0], box[:, 1]), theta)
        rows = clipped.any(axis=1)
        if rows.any():
            theta[rows] = spatial_newton_solve(f, targets[rows], theta[rows], max_iterations=20, fixed=clipped[rows])
        return theta

    def _ok(self, targets: NDArray[np.float64], theta: NDArray[np.float64]) -> NDArray[np.bool_]:
        q = theta @ self.finger.coupling_matrix.T
        err = np.linalg.norm(fingertip_position(self.finger, q) - targets, axis=-1)
        return self.finger.within_limits(q) & (err <= self.tolerance)
