"""Compiled joint rates of a planar finger (`smarthand.kinematics.differential`), in plain Python.

This file is not imported as a module: `smarthand.kinematics.differential` copies its text into a generated
module in the on-disk cache (`smarthand._cache`) and compiles it there with ``numba.njit(cache=True)``. Each
operation follows `smarthand.kinematics.forward` (the same sums in the same order), so the rates agree with
the vectorised formulas to round-off, not bit for bit (on random states up to 1.4e-15 relative in the
rates; the reference's nodes within 2.2e-16 rad in q, 6e-14 relative in q-dot, 3e-14 in q-double-dot).
"""

import numpy as np


def coupled_inverse(L, S, q, i, cs, jx, jy):  # pragma: no cover - compiled
    r"""The entries of :math:`J_\theta = J S` at ``q[i]``, its determinant and singular-value ratio.

    Parameters
    ----------
    L : ndarray, shape (n,)
        Link lengths [m].
    S : ndarray, shape (n, 2)
        Coupling matrix, ``q = S theta``.
    q : ndarray, shape (m, n)
        Joint angles [rad].
    i : int
        The row of `q`.
    cs : ndarray, shape (2, n)
        Filled with the cosines and sines of the absolute link angles.
    jx, jy : ndarray, shape (n,)
        Scratch, filled with the rows of :math:`J` [m/rad].

    Returns
    -------
    a, b, c, d : float
        :math:`J_\theta = [[a, b], [c, d]]` [m/rad].
    det : float
        :math:`ad - bc`.
    ratio : float
        Smallest over largest singular value (0 where :math:`J_\theta = 0`).
    """
    n = L.shape[0]
    acc = 0.0
    for j in range(n):
        acc += q[i, j]
        cs[0, j] = np.cos(acc)
        cs[1, j] = np.sin(acc)
    sx = 0.0
    sy = 0.0
    for j in range(n - 1, -1, -1):  # column j sums links k >= j
        sx += L[j] * cs[1, j]
        sy += L[j] * cs[0, j]
        jx[j] = -sx
        jy[j] = sy
    a = 0.0
    b = 0.0
    c = 0.0
    d = 0.0
    for j in range(n):
        a += jx[j] * S[j, 0]
        b += jx[j] * S[j, 1]
        c += jy[j] * S[j, 0]
        d += jy[j] * S[j, 1]
    # singular values in closed form: with F = |J|_F^2 = s1^2 + s2^2 and det = s1 s2,
    # s1^2 = (F + sqrt(F^2 - 4 det^2)) / 2 and s2 / s1 = |det| / s1^2
    det = a * d - b * c
    frob = a * a + b * b + c * c + d * d
    gap = frob * frob - 4.0 * det * det
    if gap < 0.0:
        gap = 0.0
    s1_sq = 0.5 * (frob + np.sqrt(gap))
    ratio = np.abs(det) / s1_sq if s1_sq > 0.0 else 0.0
    return a, b, c, d, det, ratio


def jacobian_dot_times_rate(L, cs, dq, i, jx, jy):  # pragma: no cover - compiled
    r""":math:`\dot J \dot q` at row `i` (eq. 15), the sums of `smarthand.kinematics.forward.jacobian_dot`.

    Parameters
    ----------
    L : ndarray, shape (n,)
        Link lengths [m].
    cs : ndarray, shape (2, n)
        Cosines and sines of the absolute link angles at ``q[i]`` (from `coupled_inverse`).
    dq : ndarray, shape (m, n)
        Joint rates [rad/s].
    i : int
        The row of `dq`.
    jx, jy : ndarray, shape (n,)
        Scratch.

    Returns
    -------
    x, y : float
        [m/s^2].
    """
    n = L.shape[0]
    dphi = 0.0
    for j in range(n):
        dphi += dq[i, j]
        jx[j] = L[j] * cs[0, j] * dphi
        jy[j] = L[j] * cs[1, j] * dphi
    sx = 0.0
    sy = 0.0
    for j in range(n - 1, -1, -1):
        sx += jx[j]
        sy += jy[j]
        jx[j] = -sx
        jy[j] = -sy
    ox = 0.0
    oy = 0.0
    for j in range(n):
        ox += jx[j] * dq[i, j]
        oy += jy[j] * dq[i, j]
    return ox, oy


def cramer_into(S, a, b, c, d, det, r0, r1, out, i):  # pragma: no cover - compiled
    r"""``out[i] = S J_theta^{-1} r`` by Cramer's rule.

    Parameters
    ----------
    S : ndarray, shape (n, 2)
        Coupling matrix.
    a, b, c, d : float
        :math:`J_\theta = [[a, b], [c, d]]` [m/rad].
    det : float
        Its determinant, nonzero.
    r0, r1 : float
        The right-hand side [m/s or m/s^2].
    out : ndarray, shape (m, n)
        Row `i` is filled [rad/s or rad/s^2].
    i : int
        The row of `out`.
    """
    x0 = (d * r0 - b * r1) / det
    x1 = (a * r1 - c * r0) / det
    for j in range(S.shape[0]):
        out[i, j] = x0 * S[j, 0] + x1 * S[j, 1]


def planar_rates(L, S, q, v, a, dq_in, dq, ddq, ratio, min_ratio, mode):  # pragma: no cover - compiled
    r"""Joint rates and/or accelerations of a planar finger with two independent coordinates (eqs. 14-15).

    Parameters
    ----------
    L : ndarray, shape (n,)
        Link lengths [m].
    S : ndarray, shape (n, 2)
        Coupling matrix.
    q : ndarray, shape (m, n)
        Joint angles [rad].
    v, a : ndarray, shape (m, 2)
        Fingertip velocity [m/s] and acceleration [m/s^2] (one of them unused in modes 1 and 2).
    dq_in : ndarray, shape (m, n)
        Joint rates [rad/s] for the accelerations of mode 2 (unused otherwise).
    dq, ddq : ndarray, shape (m, n)
        Filled with the rates [rad/s] (modes 0, 1) and accelerations [rad/s^2] (modes 0, 2).
    ratio : ndarray, shape (m,)
        Filled with the singular-value ratio of :math:`J_\theta` at each row.
    min_ratio : float
        Rows with a smaller ratio are singular: counted, their outputs left unset.
    mode : int
        0: rates from `v`, then accelerations from `a` with them; 1: rates only; 2: accelerations from `dq_in`.

    Returns
    -------
    int
        Number of singular rows.
    """
    m = q.shape[0]
    n = L.shape[0]
    cs = np.empty((2, n))
    jx = np.empty(n)
    jy = np.empty(n)
    bad = 0
    for i in range(m):
        j00, j01, j10, j11, det, r = coupled_inverse(L, S, q, i, cs, jx, jy)
        ratio[i] = r
        if r < min_ratio:
            bad += 1
            continue
        if mode != 2:
            cramer_into(S, j00, j01, j10, j11, det, v[i, 0], v[i, 1], dq, i)
        if mode != 1:
            rates = dq if mode == 0 else dq_in
            hx, hy = jacobian_dot_times_rate(L, cs, rates, i, jx, jy)
            cramer_into(S, j00, j01, j10, j11, det, a[i, 0] - hx, a[i, 1] - hy, ddq, i)
    return bad
