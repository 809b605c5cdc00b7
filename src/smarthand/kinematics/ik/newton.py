r"""Newton-Raphson inverse kinematics in the independent coordinates (eqs. 18-19).

Solves :math:`f(\theta) = p(S\theta) - p^* = 0` with damped Newton steps
:math:`\Delta\theta = (J_\theta^T J_\theta + \mu I)^{-1} J_\theta^T (-f)`
(damped least squares, so a singular Jacobian slows the step instead of
dividing by a vanishing determinant). Each target is started from the given
initial joint angles (path continuation) or, without them, from a grid over
the joint-limited box; among converged solutions the first inside the joint
limits is kept.
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from smarthand._cache import source_module
from smarthand.kinematics.forward import coupled_jacobian, forward_kinematics
from smarthand.kinematics.ik.base import (
    LIMIT_SLACK,
    POSITION_TOLERANCE,
    IKResult,
    judged,
    make_result,
    register_ik_method,
)
from smarthand.models.finger import Finger

__all__ = ["NewtonIK", "damped_newton", "newton_solve"]


@lru_cache(maxsize=1)
def _kernels() -> ModuleType:
    """The compiled continuation and path solve (`newton_kernels.py`), from the on-disk cache."""
    here = resources.files("smarthand.kinematics.ik")
    # the solve's text in the same generated module (compiled and cached with it, its text in the cache key)
    text = "\n\n".join(here.joinpath(f).read_text(encoding="utf-8") for f in ("newton_kernels.py", "small_solve.py"))
    body = (
        text
        + "\n\nfrom numba import njit as _njit  # noqa: E402\n\n"
        + "".join(
            f"{name} = _njit(cache=True)({name})\n"
            for name in ("solve_small", "newton_path", "wrapped_node", "reached", "newton_nodes")
        )
    )
    return source_module("newton_path", body)


def newton_solve(
    finger: Finger,
    targets: NDArray[np.float64],
    theta0: NDArray[np.float64],
    *,
    max_iterations: int = 50,
    damping: float = 1e-14,
    fixed: NDArray[np.bool_] | None = None,
) -> NDArray[np.float64]:
    """Damped Newton iterations from `theta0` for `targets`.

    Each target iterates until its largest step is below 1e-15 rad, or for
    `max_iterations`. Lengths are measured in units of ``finger.reach``, so that
    `damping` and the stopping rule do not depend on the finger's size.

    Parameters
    ----------
    finger : Finger
    targets : ndarray, shape (m, 2)
        Fingertip positions [m].
    theta0 : ndarray, shape (m, k)
        Starting independent coordinates [rad].
    max_iterations : int
        Largest number of Newton steps.
    damping : float
        :math:`\\mu` of the damped least-squares step (dimensionless: the Jacobian is in units of the reach).
    fixed : ndarray of bool, shape (m, k), optional
        Coordinates held at their starting values (the reduced problem on a joint limit).

    Returns
    -------
    theta : ndarray, shape (m, k)
        Independent coordinates [rad]; not checked against the targets or the limits.
    """
    S = finger.coupling_matrix

    def residual_and_jacobian(th, active):
        q = th @ S.T
        return forward_kinematics(finger, q) - targets[active], coupled_jacobian(finger, q)

    # lengths in units of the reach, so the damping and the stopping rule do not depend on the finger's size
    return damped_newton(
        residual_and_jacobian, theta0, unit=1.0 / finger.reach, max_iterations=max_iterations, damping=damping,
        fixed=fixed,
    )  # fmt: skip


def damped_newton(
    residual_and_jacobian,
    theta0: NDArray[np.float64],
    *,
    unit: float,
    max_iterations: int,
    damping: float,
    fixed: NDArray[np.bool_] | None = None,
    max_step: float = np.inf,
) -> NDArray[np.float64]:
    r"""The damped least-squares Newton iteration of every finger, planar and spatial, on a batch of problems.

    :math:`\Delta\theta = -(J^T J + \mu I)^{-1} J^T f` when there are no more unknowns than equations, else the
    same step in its minimum-norm form :math:`-J^T (J J^T + \mu I)^{-1} f`; a problem stops when its largest
    step is below 1e-15 rad, or after `max_iterations`.

    Parameters
    ----------
    residual_and_jacobian : callable
        ``(theta, active) -> (f, J)``: for the coordinates ``theta``, shape (a, k), of the problems still
        iterating (``active``, a boolean mask over all of them), the residuals, shape (a, d) [m], and their
        Jacobians, shape (a, d, k) [m/rad].
    theta0 : ndarray, shape (m, k)
        Starting coordinates [rad].
    unit : float
        Residuals and Jacobians are scaled by it (1 / the reach) so `damping` and the stop are size-free [1/m].
    max_iterations : int
        Largest number of steps.
    damping : float
        :math:`\mu`, dimensionless.
    fixed : ndarray of bool, shape (m, k), optional
        Coordinates held at their starting values.
    max_step : float
        A step whose largest component exceeds it is shortened to it [rad]; default no limit.

    Returns
    -------
    theta : ndarray, shape (m, k)
        [rad]; not checked against the targets or the limits.
    """
    theta = np.array(theta0, dtype=float)
    k = theta.shape[1]
    active = np.ones(len(theta), dtype=bool)
    for _ in range(max_iterations):
        if not active.any():
            break
        th = theta[active]
        r, J = residual_and_jacobian(th, active)
        r = r * unit
        J = J * unit
        if fixed is not None:
            J = np.where(fixed[active][:, None, :], 0.0, J)
        JT = np.swapaxes(J, -1, -2)
        d = r.shape[-1]
        if k <= d:
            step = -np.linalg.solve(JT @ J + damping * np.eye(k), (JT @ r[..., None]))[..., 0]
        else:
            step = -(JT @ np.linalg.solve(J @ JT + damping * np.eye(d), r[..., None]))[..., 0]
        if np.isfinite(max_step):
            size = np.max(np.abs(step), axis=-1, keepdims=True)
            step = step * np.minimum(1.0, max_step / np.maximum(size, 1e-300))
        theta[active] = th + step
        idx = np.flatnonzero(active)
        active[idx[np.max(np.abs(step), axis=-1) < 1e-15]] = False
    return theta


@lru_cache(maxsize=64)
def _constants(finger: Finger) -> tuple:
    """`finger`'s arrays that `NewtonIK` reads, built once per finger (read only).

    The coupling S, its pseudo-inverse, the box of the independent coordinates, the joint limits, the base and the
    link lengths, and the joints that are their own independent coordinate with their limits' centre.
    """
    S = np.ascontiguousarray(finger.coupling_matrix, dtype=float)
    lim = finger.limits_array
    arrays = (S, np.linalg.pinv(S), finger.independent_limits, lim, np.asarray(finger.base, dtype=float),
              np.asarray(finger.lengths, dtype=float))  # fmt: skip
    for a in arrays:
        a.flags.writeable = False
    # joints that are their own independent coordinate (FK is 2 pi periodic in them), with their limits' centre
    own = tuple(
        (i, lim[i].mean())
        for i, row in enumerate(S)
        if len(nz := np.flatnonzero(row)) == 1 and np.count_nonzero(S[:, nz[0]]) == 1 and abs(row[nz[0]]) == 1.0
    )
    return (*arrays, own)


_NO_STARTS = np.empty((0, 8))  # `newton_nodes` with the first solution given; read only as `_starts`' arrays
_NO_STARTS.flags.writeable = False  # are (one compiled variant of `newton_nodes`)


@lru_cache(maxsize=64)
def _own_arrays(own: tuple) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """`_constants`' own joints as the arrays of the compiled route: their indices and their limits' centres.

    Shared by every caller, so read only.
    """
    arrays = np.array([i for i, _ in own], dtype=np.int64), np.array([c for _, c in own], dtype=float)
    for a in arrays:
        a.flags.writeable = False
    return arrays


@lru_cache(maxsize=64)
def _starts(finger: Finger, grid: int) -> NDArray[np.float64]:
    """The ``grid**k`` starting points inside `finger`'s box of independent coordinates (read only)."""
    box = finger.independent_limits
    box = np.where(np.isfinite(box), box, np.sign(box) * np.pi)
    axes = [np.linspace(lo, hi, grid + 2)[1:-1] for lo, hi in box]
    starts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
    starts.flags.writeable = False
    return starts


@register_ik_method("newton")
class NewtonIK:
    """Newton-Raphson for any planar finger with two independent coordinates.

    Parameters
    ----------
    finger : Finger
    tolerance : float
        Distance from a target within which it counts as reached [m].
    grid : int
        Starting points per independent coordinate, evenly spaced inside the joint-limited box (its
        edges excluded; an unbounded side is taken at :math:`\\pm\\pi`): ``grid**k`` starts in all.
    max_iterations : int
        Largest number of Newton steps from each start.
    """

    name = "newton"

    def __init__(
        self, finger: Finger, *, tolerance: float = POSITION_TOLERANCE, grid: int = 5, max_iterations: int = 50
    ):
        self.finger = finger
        self.tolerance = tolerance
        self.grid = grid
        self.max_iterations = max_iterations
        # the finger's constant arrays, built once per finger (the path's solve uses each several times)
        self._S, self._pinv, self._box, self._lim, self._base, self._lengths, self._own = _constants(finger)

    def _starts(self) -> NDArray[np.float64]:
        return _starts(self.finger, self.grid)

    def solve(self, targets: NDArray[np.float64], *, initial: NDArray[np.float64] | None = None) -> IKResult:
        """Newton from `initial`, then from each grid start in turn for the targets not yet reached.

        A target keeps the first solution within the joint limits and `tolerance`; one never reached
        keeps the solution from `initial` or, without it, from the first grid start.

        Parameters
        ----------
        targets : ndarray, shape (m, 2)
            Fingertip positions [m].
        initial : ndarray, shape (m, n), optional
            Starting joint angles [rad] (e.g. the previous sample of a path).

        Returns
        -------
        IKResult
        """
        f = self.finger
        pinv = self._pinv
        m = len(targets)
        best_q = None
        if initial is not None:
            best_q = self._wrapped(
                targets, newton_solve(f, targets, initial @ pinv.T, max_iterations=self.max_iterations)
            )
            done = self._ok(targets, best_q)
        else:
            done = np.zeros(m, dtype=bool)
        if not done.all():
            starts = self._starts()
            todo = np.flatnonzero(~done)
            for th0 in starts:
                if len(todo) == 0:
                    break
                theta = newton_solve(f, targets[todo], np.tile(th0, (len(todo), 1)), max_iterations=self.max_iterations)
                q = self._wrapped(targets[todo], theta)
                if best_q is None:
                    best_q = np.zeros((m, f.n_joints))
                    best_q[todo] = q
                ok = self._ok(targets[todo], q)
                best_q[todo[ok]] = q[ok]
                todo = todo[~ok]
        return make_result(f, targets, best_q, self.name, self.tolerance)

    def solve_path(self, targets: NDArray[np.float64]) -> IKResult:
        """Solve a path of targets, each Newton iteration started from the previous target's solution.

        The first target is solved as by `solve` (from the grid of starts); the continuation runs in compiled
        code (`newton_kernels.py`, the iteration of `newton_solve`). Targets whose solution is then not
        within the limits and the tolerance are solved again one by one from the previous solution, as
        `solve` with ``initial`` would.

        Where no solution needs `_wrapped`'s re-convergence (a shift by whole turns, a clip onto the box) and
        every target is reached, all of it (the starts, the continuation, the wrapping and the judgement of
        `make_result`) is one compiled call (`_compiled_path`); otherwise the NumPy route below.

        Parameters
        ----------
        targets : ndarray, shape (m, 2)
            Fingertip positions along the path [m].

        Returns
        -------
        IKResult
        """
        f = self.finger
        targets = np.ascontiguousarray(targets, dtype=float)
        fast = self._compiled_path(targets)
        if fast is not None:
            return fast
        q0, found = self._first(targets[:1])
        q = np.tile(q0, (len(targets), 1))
        if len(targets) == 1 or not found:
            return make_result(f, targets, q, self.name, self.tolerance)
        q[1:] = self._wrapped(targets[1:], self._continue(targets[1:], q0 @ self._pinv.T))
        result = make_result(f, targets, q, self.name, self.tolerance)
        if result.success:
            return result
        ok = result.reachable.copy()
        for i in np.flatnonzero(~ok):
            if i > 0 and ok[i - 1]:  # again from the previous node, as node-by-node continuation would
                q[i] = self.solve(targets[i : i + 1], initial=q[i - 1 : i]).q[0]
                ok[i] = self._ok(targets[i : i + 1], q[i : i + 1])[0]
        return make_result(f, targets, q, self.name, self.tolerance)

    def _first(self, first: NDArray[np.float64]) -> tuple[NDArray[np.float64], bool]:
        """The first target's solution, shape (n,), from the grid starts in turn, and whether it is reached.

        The first start's solution that is reached, as `solve` would keep (or the first start's, if none is);
        each candidate is judged on its own, so the search stops at the first good one.
        """
        for i, th0 in enumerate(self._starts()):
            candidate = self._wrapped(first, self._continue(first, th0))
            if i == 0:
                q0 = candidate[0]
            if self._ok(first, candidate)[0]:
                return candidate[0], True
        return q0, False

    def _compiled_path(self, targets: NDArray[np.float64]) -> IKResult | None:
        """`solve_path` in one compiled call (`newton_kernels.newton_nodes`), or None where it needs NumPy.

        None when some solution would be shifted by whole turns or clipped onto the box and re-converged by
        `_wrapped`, or some target is not reached (its retries): the NumPy route then solves the path.
        """
        f = self.finger
        if targets.ndim != 2 or targets.shape[1] != 2 or len(targets) == 0:
            return None
        m = len(targets)
        q = np.empty((m, f.n_joints))
        error = np.empty(m)
        inside = np.empty(m, dtype=bool)
        own, centre = _own_arrays(self._own)

        def nodes(starts):
            return _kernels().newton_nodes(
                self._base, self._lengths, self._S, self._pinv, own, centre, self._box, LIMIT_SLACK, self._lim,
                starts, targets, 1.0 / f.reach, 1e-14, self.max_iterations, self.tolerance, q, error, inside,
            )  # fmt: skip

        status = nodes(self._starts())
        if status == 1:  # a start of the first target needs `_wrapped`'s re-convergence: the NumPy search
            q0, found = self._first(targets[:1])
            if not found:
                return None
            q[0] = q0
            status = nodes(_NO_STARTS[:, : self._S.shape[1]])
        if status != 0:
            return None
        ok, success, message = judged(error, inside, self.tolerance)
        return IKResult(
            q=q, position_error=error, within_limits=inside, reachable=ok, tolerance=self.tolerance,
            method=self.name, success=success, message=message,
        )  # fmt: skip

    def _continue(self, targets: NDArray[np.float64], theta0: NDArray[np.float64]) -> NDArray[np.float64]:
        """The compiled continuation from `theta0` along `targets`, shape (m, 2): the coordinates, shape (m, k)."""
        S = self._S
        theta = np.empty((len(targets), S.shape[1]))
        _kernels().newton_path(
            self._base, self._lengths, S, np.ascontiguousarray(theta0, dtype=float),
            np.ascontiguousarray(targets, dtype=float), 1.0 / self.finger.reach, 1e-14, self.max_iterations, theta,
        )  # fmt: skip
        return theta

    def _wrapped(self, targets: NDArray[np.float64], theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Joint angles of converged `theta`, brought into the joint limits where they are only nominally out.

        Each joint that is its own independent coordinate is shifted by whole
        turns towards the centre of its limits (FK is 2 pi periodic in it) and
        re-converged, since a shift by 2 pi is not exact in floating point.
        Then coordinates within `LIMIT_SLACK` outside the box are clipped onto
        it and the others re-converged with them held there: at a
        straight-finger corner (a singular configuration) Newton converges only
        slowly and stops ~1e-8 rad outside. The result is judged afterwards on
        its true position error.
        """
        f = self.finger
        S = self._S
        q = theta @ S.T
        shifted = np.zeros(len(q), dtype=bool)
        for i, centre in self._own:
            turns = np.round((q[:, i] - centre) / (2 * np.pi))
            q[:, i] -= 2 * np.pi * turns
            shifted |= turns != 0
        theta = q @ self._pinv.T
        if shifted.any():
            theta[shifted] = newton_solve(f, targets[shifted], theta[shifted], max_iterations=5)
        box = self._box
        near = (theta >= box[:, 0] - LIMIT_SLACK) & (theta <= box[:, 1] + LIMIT_SLACK)
        clipped = near & ((theta < box[:, 0]) | (theta > box[:, 1]))
        theta = np.where(near, np.clip(theta, box[:, 0], box[:, 1]), theta)
        rows = clipped.any(axis=1)
        if rows.any():  # re-converge the free coordinates with the clipped ones held on their limits
            theta[rows] = newton_solve(f, targets[rows], theta[rows], max_iterations=20, fixed=clipped[rows])
        return theta @ S.T

    def _ok(self, targets: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.bool_]:
        err = np.linalg.norm(forward_kinematics(self.finger, q) - targets, axis=-1)
        return self.finger.within_limits(q) & (err <= self.tolerance)
