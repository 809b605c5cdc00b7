r"""Desired joint trajectory from a fingertip trajectory (eqs. 10-19).

Positions come from inverse kinematics, rates from the Jacobian (eqs. 14-15).
Inverse kinematics is solved on a grid of nodes along the path in one call
(`IKSolver.solve_path`: an iterative method follows the path continuously,
each node seeded by the previous one, in compiled code for Newton's method).
The nodes carry ``q``, ``dq`` and ``ddq`` from eqs. 14-15, and between nodes
the reference is their quintic Hermite interpolant (`smarthand._hermite`,
compiled), so ``dq_d`` and ``ddq_d`` are the exact time derivatives of
``q_d`` and a simulator pays no inverse kinematics per step. With the default 401 nodes over the paper's 20 s motion
the interpolant is within 1e-14 rad (q), 1e-13 rad/s and 1e-11 rad/s^2 of
inverse kinematics solved at the same instant (see `JointReference.exact`
and its test).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._hermite import compiled_hermite
from smarthand._validation import SmarthandError
from smarthand.kinematics.differential import joint_rates
from smarthand.kinematics.finger_ik import make_finger_ik_solver
from smarthand.kinematics.ik.base import IKResult, IKSolver, concatenate_results
from smarthand.models.finger import Finger
from smarthand.models.spatial import SpatialFinger
from smarthand.trajectory.cubic import CubicTrajectory

__all__ = ["JointReference", "PathOutsideWorkspaceError", "joint_reference", "solve_path"]


class PathOutsideWorkspaceError(SmarthandError):
    """The fingertip path leaves the joint-limited workspace."""


@dataclass(frozen=True)
class JointReference:
    """The desired joint motion :math:`q_d(t), \\dot q_d(t), \\ddot q_d(t)`.

    Call it with times [s] (scalar or array) to get a tuple
    ``(q_d, dq_d, ddq_d)``, each of shape ``t.shape + (n,)``, in rad, rad/s,
    rad/s^2. Outside ``[t0, tf]`` the reference rests at its end points.

    Attributes
    ----------
    finger : Finger
    path : CubicTrajectory
        The fingertip trajectory.
    solver : IKSolver
        The inverse-kinematics method used at the nodes.
    t_nodes : ndarray, shape (m,)
        Node times [s].
    q_nodes : ndarray, shape (m, n)
        Inverse-kinematics solutions at the nodes [rad].
    dq_nodes, ddq_nodes : ndarray, shape (m, n)
        Joint rates [rad/s] and accelerations [rad/s^2] at the nodes (eqs. 14-15).
    """

    finger: Finger | SpatialFinger
    path: CubicTrajectory
    solver: IKSolver
    t_nodes: NDArray[np.float64]
    q_nodes: NDArray[np.float64]
    dq_nodes: NDArray[np.float64]
    ddq_nodes: NDArray[np.float64]

    def __call__(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        t = np.asarray(t, dtype=float)
        flat = t.ravel()
        out = np.empty((flat.size, 3, self.q_nodes.shape[1]))
        if np.all(flat[1:] >= flat[:-1]):  # already in order (a simulator's times): no sorting
            compiled_hermite()(*self.node_values, np.ascontiguousarray(flat), out)
            res = out
        else:
            order = np.argsort(flat, kind="stable")
            compiled_hermite()(*self.node_values, np.ascontiguousarray(flat[order]), out)
            res = np.empty_like(out)
            res[order] = out
        shape = t.shape + (self.q_nodes.shape[1],)
        return res[:, 0].reshape(shape), res[:, 1].reshape(shape), res[:, 2].reshape(shape)

    @cached_property
    def node_values(self) -> tuple[NDArray[np.float64], ...]:
        """Node times and ``q_d, dq_d, ddq_d`` there, each C-contiguous, shapes (m,), (m, n).

        What the compiled quintic Hermite interpolant (`smarthand._hermite`) evaluates.
        """
        return tuple(
            np.ascontiguousarray(a, dtype=float) for a in (self.t_nodes, self.q_nodes, self.dq_nodes, self.ddq_nodes)
        )

    def exact(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The reference from inverse kinematics solved at `t` itself (no interpolation).

        The interpolant at `t` seeds the solver; rates and accelerations follow from the path's
        through the Jacobian (eqs. 14-15).

        Parameters
        ----------
        t : array_like, shape (m,) or scalar
            Times [s].

        Returns
        -------
        q_d, dq_d, ddq_d : ndarray, shape (m, n)
            Desired joint angles [rad], rates [rad/s] and accelerations [rad/s^2].
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        p, v, a = self.path.evaluate(t)
        q = self.solver.solve(p, initial=self(t)[0]).q
        return (q, *joint_rates(self.finger, q, v, a))


def joint_reference(
    finger: Finger | SpatialFinger,
    path: CubicTrajectory,
    *,
    method: str = "newton",
    grid: int = 401,
    solver: IKSolver | None = None,
) -> JointReference:
    """Build the desired joint trajectory of `finger` along `path`.

    Parameters
    ----------
    finger : Finger or SpatialFinger
    path : CubicTrajectory
        Fingertip trajectory, eqs. 1-7 (2D in a planar finger's plane, 3D in a spatial finger's base frame).
    method : str
        Registered inverse-kinematics method (ignored if `solver` is given): of `IK_METHODS` for a planar
        finger, of `smarthand.kinematics.spatial_ik.SPATIAL_IK_METHODS` for a spatial one.
    grid : int
        Number of continuation points over ``[t0, tf]``.
    solver : IKSolver, optional
        An already built solver (e.g. a trained ANFIS).

    Raises
    ------
    PathOutsideWorkspaceError
        If some point of the path has no solution inside the joint limits.
    """
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or grid < 2:
        raise SmarthandError(f"`grid` must be an integer >= 2 (nodes over [t0, tf]), got {grid!r}")
    solver = make_finger_ik_solver(method, finger) if solver is None else solver
    t = np.linspace(path.t0, path.tf, grid)
    p, v, a = path.evaluate(t)
    r = solve_path(solver, p)
    bad = np.flatnonzero(~r.reachable)
    if len(bad):
        i = bad[0]
        raise PathOutsideWorkspaceError(
            f"the fingertip path of finger {finger.name!r} leaves the joint-limited workspace at "
            f"t = {t[i]:.4g} s, p = {np.round(p[i], 6).tolist()} m"
        )
    q = r.q
    dq, ddq = joint_rates(finger, q, v, a)
    return JointReference(finger=finger, path=path, solver=solver, t_nodes=t, q_nodes=q, dq_nodes=dq, ddq_nodes=ddq)


def solve_path(solver: IKSolver, targets: NDArray[np.float64]) -> IKResult:
    """Inverse kinematics along a path of fingertip targets, each continuing from the one before.

    A solver that has ``solve_path`` (every built-in method) solves the whole path in one call; any other
    solves node by node, each seeded by the previous solution.

    Parameters
    ----------
    solver : IKSolver
    targets : ndarray, shape (m, 2)
        Fingertip positions along the path [m].

    Returns
    -------
    IKResult
        One result for the whole path; targets past the first unreachable one may be left unsolved.
    """
    path_solve = getattr(solver, "solve_path", None)
    if path_solve is not None:
        return path_solve(targets)
    q = None
    results = []
    for i in range(len(targets)):
        r = solver.solve(targets[i : i + 1], initial=q)
        results.append(r)
        if not r.reachable[0]:
            break
        q = r.q
    return concatenate_results(results)
