"""Compiled Newton continuation along a fingertip path (`smarthand.kinematics.ik.newton`), in plain Python.

This file is not imported as a module: `smarthand.kinematics.ik.newton` copies
its text into a generated module in the on-disk cache (`smarthand._cache`) and
compiles `newton_path` there with ``numba.njit(cache=True)``.
"""

import numpy as np

from smarthand.kinematics.ik.small_solve import solve_small


def newton_path(base, L, S, theta0, targets, unit, damping, max_iterations, out):
    r"""Damped Newton along `targets`, each point started from the previous one's solution.

    The same iteration as `newton_solve` on one target:
    :math:`\Delta\theta = -(J^T J + \mu I)^{-1} J^T f`, lengths in units of the reach, stopped when the
    step is below 1e-15 rad or after `max_iterations`.

    Parameters
    ----------
    base : ndarray, shape (2,)
        Position of the finger's base [m].
    L : ndarray, shape (n,)
        Link lengths [m].
    S : ndarray, shape (n, k)
        Coupling matrix, ``q = S theta``.
    theta0 : ndarray, shape (k,)
        Start of the first point [rad].
    targets : ndarray, shape (m, 2)
        Fingertip positions along the path [m].
    unit : float
        1 / reach [1/m].
    damping : float
        :math:`\mu`.
    max_iterations : int
        Newton steps per point at most.
    out : ndarray, shape (m, k)
        Filled with the solutions [rad].
    """
    n = S.shape[0]
    k = S.shape[1]
    m = targets.shape[0]
    th = theta0.copy()
    q = np.empty(n)
    phi = np.empty(n)
    Jq = np.empty((2, n))
    Jt = np.empty((2, k))
    H = np.empty((k, k))
    g = np.empty(k)
    step = np.empty(k)
    for i in range(m):
        for _ in range(max_iterations):
            for a in range(n):
                acc = 0.0
                for b in range(k):
                    acc += S[a, b] * th[b]
                q[a] = acc
            x = base[0]
            y = base[1]
            acc = 0.0
            for a in range(n):
                acc += q[a]
                phi[a] = acc
                x += L[a] * np.cos(acc)
                y += L[a] * np.sin(acc)
            sx = 0.0
            sy = 0.0
            for a in range(n - 1, -1, -1):
                sx -= L[a] * np.sin(phi[a])
                sy += L[a] * np.cos(phi[a])
                Jq[0, a] = sx
                Jq[1, a] = sy
            r0 = (x - targets[i, 0]) * unit
            r1 = (y - targets[i, 1]) * unit
            for b in range(k):
                j0 = 0.0
                j1 = 0.0
                for a in range(n):
                    j0 += Jq[0, a] * S[a, b]
                    j1 += Jq[1, a] * S[a, b]
                Jt[0, b] = j0 * unit
                Jt[1, b] = j1 * unit
            for a in range(k):
                g[a] = Jt[0, a] * r0 + Jt[1, a] * r1
                for b in range(k):
                    H[a, b] = Jt[0, a] * Jt[0, b] + Jt[1, a] * Jt[1, b] + (damping if a == b else 0.0)
            solve_small(H, g, step)  # H step = -g
            big = 0.0
            for a in range(k):
                th[a] += step[a]
                big = max(big, abs(step[a]))
            if big < 1e-15:
                break
        for a in range(k):
            out[i, a] = th[a]
