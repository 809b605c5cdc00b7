"""Compiled Newton continuation along a fingertip path (`smarthand.kinematics.ik.newton`), in plain Python.

This file is not imported as a module: `smarthand.kinematics.ik.newton` copies
its text into a generated module in the on-disk cache (`smarthand._cache`) and
compiles its functions there with ``numba.njit(cache=True)``: `newton_path` (the continuation) and
`newton_nodes` (the whole of `NewtonIK.solve_path` where it needs no NumPy re-convergence).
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
    cos_phi = np.empty(n)
    sin_phi = np.empty(n)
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
            for a in range(n):  # each link's cosine and sine once, for the position and the Jacobian
                acc += q[a]
                cos_phi[a] = np.cos(acc)
                sin_phi[a] = np.sin(acc)
                x += L[a] * cos_phi[a]
                y += L[a] * sin_phi[a]
            sx = 0.0
            sy = 0.0
            for a in range(n - 1, -1, -1):
                sx -= L[a] * sin_phi[a]
                sy += L[a] * cos_phi[a]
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


def wrapped_node(S, pinv, own, centre, box, slack, theta, i, q_row, theta_row):  # pragma: no cover - compiled
    r"""Joint angles of ``theta[i]`` as `NewtonIK._wrapped` makes them, when it needs no re-convergence.

    :math:`q = S\,\mathrm{pinv}(S)\,S\theta` (the round trip of `_wrapped`). Returns False, with `q_row` unset,
    where `_wrapped` would shift a joint by whole turns or clip a coordinate onto the box and re-converge (its
    NumPy Newton iteration, which this kernel leaves to it).

    Parameters
    ----------
    S : ndarray, shape (n, k)
        Coupling matrix.
    pinv : ndarray, shape (k, n)
        Its pseudo-inverse.
    own : ndarray of int64, shape (r,)
        Joints that are their own independent coordinate.
    centre : ndarray, shape (r,)
        Their limits' centre [rad].
    box : ndarray, shape (k, 2)
        Box of the independent coordinates [rad].
    slack : float
        `LIMIT_SLACK` [rad].
    theta : ndarray, shape (m, k)
        Converged coordinates [rad].
    i : int
        The row of `theta`.
    q_row : ndarray, shape (n,)
        Filled with the joint angles [rad].
    theta_row : ndarray, shape (k,)
        Scratch.
    """
    n = S.shape[0]
    k = S.shape[1]
    for a in range(n):
        acc = 0.0
        for b in range(k):
            acc += theta[i, b] * S[a, b]
        q_row[a] = acc
    for r in range(own.shape[0]):
        if not abs((q_row[own[r]] - centre[r]) / (2 * np.pi)) <= 0.5:  # a nonzero number of turns (or NaN)
            return False
    for b in range(k):
        acc = 0.0
        for a in range(n):
            acc += q_row[a] * pinv[b, a]
        if (acc >= box[b, 0] - slack and acc < box[b, 0]) or (acc <= box[b, 1] + slack and acc > box[b, 1]):
            return False  # nominally outside the box: clipped and re-converged
        theta_row[b] = acc
    for a in range(n):
        acc = 0.0
        for b in range(k):
            acc += theta_row[b] * S[a, b]
        q_row[a] = acc
    return True


def reached(base, L, lim, q, i, target, tolerance):  # pragma: no cover - compiled
    """Whether ``q[i]`` is within the joint limits (± 1e-9 rad) and within `tolerance` of `target`, as `make_result`.

    Parameters
    ----------
    base : ndarray, shape (2,)
        Position of the finger's base [m].
    L : ndarray, shape (n,)
        Link lengths [m].
    lim : ndarray, shape (n, 2)
        Joint limits [rad].
    q : ndarray, shape (m, n)
        Joint angles [rad].
    i : int
        The row of `q`.
    target : ndarray, shape (2,)
        Fingertip position [m].
    tolerance : float
        Distance within which the target counts as reached [m].

    Returns
    -------
    ok : bool
    error : float
        Distance of the fingertip from `target` [m].
    inside : bool
    """
    n = L.shape[0]
    acc = 0.0
    x = 0.0
    y = 0.0
    inside = True
    for a in range(n):
        acc += q[i, a]
        x += L[a] * np.cos(acc)
        y += L[a] * np.sin(acc)
        if not (q[i, a] >= lim[a, 0] - 1e-9 and q[i, a] <= lim[a, 1] + 1e-9):
            inside = False
    dx = base[0] + x - target[0]
    dy = base[1] + y - target[1]
    error = np.sqrt(dx * dx + dy * dy)
    return inside and error <= tolerance, error, inside


def newton_nodes(
    base,
    L,
    S,
    pinv,
    own,
    centre,
    box,
    slack,
    lim,
    starts,
    targets,
    unit,
    damping,
    max_iterations,
    tolerance,
    q,
    error,
    inside,
):  # pragma: no cover - compiled
    r"""`NewtonIK.solve_path` in one compiled call, where it needs none of its NumPy re-convergences.

    The first target from each start in turn until one is reached, then the continuation (`newton_path`) from it
    along the others; each solution brought into the limits as `NewtonIK._wrapped` (`wrapped_node`) and judged as
    `make_result` (`reached`).

    Parameters
    ----------
    base, L, S, pinv, own, centre, box, slack, lim
        As for `newton_path`, `wrapped_node` and `reached` (``lim``: joint limits, shape (n, 2) [rad]).
    starts : ndarray, shape (s, k)
        Starting points of the first target [rad]; with none (s = 0), ``q[0]`` holds its solution.
    targets : ndarray, shape (m, 2)
        Fingertip positions along the path [m].
    unit, damping, max_iterations
        As for `newton_path`.
    tolerance : float
        Distance from a target within which it counts as reached [m].
    q : ndarray, shape (m, n)
        Filled with the joint angles [rad].
    error : ndarray, shape (m,)
        Filled with the fingertip's distance from each target [m].
    inside : ndarray of bool, shape (m,)
        Filled with whether each solution is within the joint limits.

    Returns
    -------
    int
        0: every target reached without a re-convergence. 1: a start of the first target needs one (the caller
        finds the first solution and calls again with it in ``q[0]`` and no `starts`). 2: the first target is
        not reached, or a later one needs a re-convergence or is not reached. On 1 and 2 the outputs are
        incomplete and the caller takes the NumPy route.
    """
    m = targets.shape[0]
    k = S.shape[1]
    theta = np.empty((m, k))
    theta_row = np.empty(k)
    # one compiled variant of each callee: the first index as an int64 (not a literal 0), every start writable
    first = np.int64(0)
    start = np.empty(k)
    found = starts.shape[0] == 0
    if found:  # the first solution given in q[0]
        ok, error[0], inside[0] = reached(base, L, lim, q, first, targets[0], tolerance)
    for s in range(starts.shape[0]):
        for b in range(k):
            start[b] = starts[s, b]
        newton_path(base, L, S, start, targets[:1], unit, damping, max_iterations, theta[:1])
        if not wrapped_node(S, pinv, own, centre, box, slack, theta, first, q[0], theta_row):
            return 1
        ok, error[0], inside[0] = reached(base, L, lim, q, first, targets[0], tolerance)
        if ok:
            found = True
            break
    if not found:
        return 2
    if m == 1:
        return 0
    theta0 = np.empty(k)
    for b in range(k):
        acc = 0.0
        for a in range(S.shape[0]):
            acc += q[0, a] * pinv[b, a]
        theta0[b] = acc
    newton_path(base, L, S, theta0, targets[1:], unit, damping, max_iterations, theta[1:])
    for i in range(1, m):
        if not wrapped_node(S, pinv, own, centre, box, slack, theta, i, q[i], theta_row):
            return 2
        ok, error[i], inside[i] = reached(base, L, lim, q, i, targets[i], tolerance)
        if not ok:
            return 2
    return 0
