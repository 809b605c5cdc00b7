"""Compiled Newton continuation along a spatial fingertip path (`smarthand.kinematics.spatial_ik.newton`).

This file is not imported as a module: `smarthand.kinematics.spatial_ik.newton` copies its text into a
generated module in the on-disk cache (`smarthand._cache`) and compiles its functions there with
``numba.njit(cache=True)``: `spatial_newton_path` (continuation along a path) and `spatial_newton_each` (each
target from its own start), both on `_newton`, the iteration on one target.
"""

import numpy as np

from smarthand.kinematics.ik.small_solve import solve_small


def _newton(
    rotations, translations, axes, tip, S, th, target, unit, damping, max_step, max_iterations, work
):  # pragma: no cover
    r"""Damped least-squares Newton on one target from `th`, in place (see `spatial_newton_path`).

    `work` is the scratch, shape (17 + 2n + k, max(3, n, k)) (`_work`).
    """
    n = S.shape[0]
    k = S.shape[1]
    q = work[0, :n]
    P = work[1, :3]
    r = work[2, :3]
    g = work[3, :k]
    step = work[4, :k]
    R = work[5:8, :3]
    T = work[8:11, :3]
    Z = work[11 : 11 + n, :3]
    Org = work[11 + n : 11 + 2 * n, :3]
    Jq = work[11 + 2 * n : 14 + 2 * n, :n]
    Jt = work[14 + 2 * n : 17 + 2 * n, :k]
    H = work[17 + 2 * n : 17 + 2 * n + k, :k]
    for _ in range(max_iterations):
        for a in range(n):
            acc = 0.0
            for b in range(k):
                acc += S[a, b] * th[b]
            q[a] = acc
        # forward kinematics: R, P the pose of link a in the base frame
        for u in range(3):
            P[u] = 0.0
            for v in range(3):
                R[u, v] = 1.0 if u == v else 0.0
        for a in range(n):
            for u in range(3):
                P[u] += R[u, 0] * translations[a, 0] + R[u, 1] * translations[a, 1] + R[u, 2] * translations[a, 2]
            for u in range(3):
                for v in range(3):
                    T[u, v] = R[u, 0] * rotations[a, 0, v] + R[u, 1] * rotations[a, 1, v] + R[u, 2] * rotations[a, 2, v]
            x, y, z = axes[a, 0], axes[a, 1], axes[a, 2]
            s, c = np.sin(q[a]), np.cos(q[a])
            w = 1.0 - c
            # Rodrigues: the joint's rotation about its axis
            E00, E01, E02 = c + w * x * x, w * x * y - s * z, w * x * z + s * y
            E10, E11, E12 = w * x * y + s * z, c + w * y * y, w * y * z - s * x
            E20, E21, E22 = w * x * z - s * y, w * y * z + s * x, c + w * z * z
            for u in range(3):
                Z[a, u] = T[u, 0] * x + T[u, 1] * y + T[u, 2] * z
                Org[a, u] = P[u]
                R[u, 0] = T[u, 0] * E00 + T[u, 1] * E10 + T[u, 2] * E20
                R[u, 1] = T[u, 0] * E01 + T[u, 1] * E11 + T[u, 2] * E21
                R[u, 2] = T[u, 0] * E02 + T[u, 1] * E12 + T[u, 2] * E22
        for u in range(3):
            r[u] = P[u] + R[u, 0] * tip[0] + R[u, 1] * tip[1] + R[u, 2] * tip[2]
        # position Jacobian: z_a x (p - o_a)
        for a in range(n):
            dx, dy, dz = r[0] - Org[a, 0], r[1] - Org[a, 1], r[2] - Org[a, 2]
            Jq[0, a] = Z[a, 1] * dz - Z[a, 2] * dy
            Jq[1, a] = Z[a, 2] * dx - Z[a, 0] * dz
            Jq[2, a] = Z[a, 0] * dy - Z[a, 1] * dx
        for u in range(3):
            r[u] = (r[u] - target[u]) * unit
        for b in range(k):
            for u in range(3):
                acc = 0.0
                for a in range(n):
                    acc += Jq[u, a] * S[a, b]
                Jt[u, b] = acc * unit
        for a in range(k):
            g[a] = Jt[0, a] * r[0] + Jt[1, a] * r[1] + Jt[2, a] * r[2]
            for b in range(k):
                H[a, b] = Jt[0, a] * Jt[0, b] + Jt[1, a] * Jt[1, b] + Jt[2, a] * Jt[2, b] + (damping if a == b else 0.0)
        solve_small(H, g, step)  # H step = -g
        big = 0.0
        for a in range(k):
            big = max(big, abs(step[a]))
        scale = min(1.0, max_step / max(big, 1e-300))
        for a in range(k):
            th[a] += step[a] * scale
        if big * scale < 1e-15:
            break


def _work(n, k):  # pragma: no cover - compiled
    return np.empty((17 + 2 * n + k, max(3, n, k)))


def spatial_newton_path(
    rotations, translations, axes, tip, S, theta0, targets, unit, damping, max_step, max_iterations, out
):  # pragma: no cover - compiled
    r"""Damped least-squares Newton along `targets`, each point started from the previous one's solution.

    The iteration of `spatial_newton_solve` for ``k <= 3`` independent coordinates:
    :math:`\Delta\theta = -(J_\theta^T J_\theta + \mu I)^{-1} J_\theta^T f`, lengths in units of the reach, a
    step whose largest component exceeds `max_step` shortened to it, stopped when the largest component is
    below 1e-15 rad or after `max_iterations`.

    Parameters
    ----------
    rotations : ndarray, shape (n, 3, 3)
        Joint placements' rotations, parent <- joint (`smarthand.dynamics.spatial.SpatialModel`'s layout).
    translations : ndarray, shape (n, 3)
        Joint origins in the parent link's frame [m].
    axes : ndarray, shape (n, 3)
        Unit joint axes in the joint frames.
    tip : ndarray, shape (3,)
        The fingertip in the last link's frame [m].
    S : ndarray, shape (n, k)
        Coupling matrix, ``q = S theta``.
    theta0 : ndarray, shape (k,)
        Start of the first point [rad].
    targets : ndarray, shape (m, 3)
        Fingertip positions along the path, in the base frame [m].
    unit : float
        1 / reach [1/m].
    damping : float
        :math:`\mu`.
    max_step : float
        Largest change of a coordinate in one step [rad].
    max_iterations : int
        Newton steps per point at most.
    out : ndarray, shape (m, k)
        Filled with the solutions [rad].
    """
    work = _work(S.shape[0], S.shape[1])
    th = theta0.copy()
    for i in range(targets.shape[0]):
        _newton(rotations, translations, axes, tip, S, th, targets[i], unit, damping, max_step, max_iterations, work)
        out[i] = th


def spatial_newton_each(
    rotations, translations, axes, tip, S, theta0, targets, unit, damping, max_step, max_iterations, out
):  # pragma: no cover - compiled
    """`spatial_newton_path`'s iteration on each target from its own start.

    Parameters
    ----------
    rotations, translations, axes, tip, S
        The chain, as for `spatial_newton_path`.
    theta0 : ndarray, shape (m, k)
        Each target's start [rad].
    targets : ndarray, shape (m, 3)
        Fingertip positions in the base frame [m].
    unit, damping, max_step, max_iterations
        As for `spatial_newton_path`.
    out : ndarray, shape (m, k)
        Filled with the solutions [rad].
    """
    work = _work(S.shape[0], S.shape[1])
    for i in range(targets.shape[0]):
        th = theta0[i].copy()
        _newton(rotations, translations, axes, tip, S, th, targets[i], unit, damping, max_step, max_iterations, work)
        out[i] = th
