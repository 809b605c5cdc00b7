"""A small dense solve for the compiled Newton iterations, in plain Python (compiled where it is used).

`smarthand.kinematics.ik.newton_kernels` and `smarthand.kinematics.spatial_ik.newton_kernels` call it; the modules
generated from them in the cache (`smarthand.kinematics.ik.newton`, `smarthand.kinematics.spatial_ik.newton`)
append this text and compile it with ``numba.njit(cache=True)`` beside their own functions.
"""


def solve_small(H, g, step):  # pragma: no cover - compiled
    """``step = -H^{-1} g`` by Gaussian elimination with partial pivoting; `H` is overwritten.

    Parameters
    ----------
    H : ndarray, shape (k, k)
        The matrix (k small: the Newton iterations' independent coordinates).
    g : ndarray, shape (k,)
        The right-hand side, negated.
    step : ndarray, shape (k,)
        Output.
    """
    k = g.shape[0]
    for a in range(k):
        step[a] = -g[a]
    for c in range(k):
        p = c
        for a in range(c + 1, k):
            if abs(H[a, c]) > abs(H[p, c]):
                p = a
        if p != c:
            for b in range(k):
                tmp = H[c, b]
                H[c, b] = H[p, b]
                H[p, b] = tmp
            tmp = step[c]
            step[c] = step[p]
            step[p] = tmp
        for a in range(c + 1, k):
            f = H[a, c] / H[c, c]
            for b in range(c, k):
                H[a, b] -= f * H[c, b]
            step[a] -= f * step[c]
    for a in range(k - 1, -1, -1):
        acc = step[a]
        for b in range(a + 1, k):
            acc -= H[a, b] * step[b]
        step[a] = acc / H[a, a]
