"""Compiled kernels of the fast Riccati solver (`smarthand.control.riccati_fast`), in plain Python.

This file is not imported as a module: `smarthand.control.riccati_fast` copies
its text into a generated module in the on-disk
cache (`smarthand._cache`) and compiles every function there with
``numba.njit(cache=True)``, so that their machine code is kept in the cache
directory, not beside the installed sources. One module is generated per state
size ``s``, bound below as ``S_DIM``: a compile-time constant there, so that the
loops over the s x s matrices of every node have fixed trip counts (unrolled
and vectorized by the compiler, with the same arithmetic in the same order).
"""

import numpy as np

#: The state size s; rebound in the generated module (a compile-time constant there).
S_DIM = 0


def _matmul(X, Y, out, s, r, c):
    """out (s, c) = X (s, r) @ Y (r, c), with the sizes given (constants where the caller's are)."""
    for i in range(s):
        for j in range(c):
            acc = 0.0
            for k in range(r):
                acc += X[i, k] * Y[k, j]
            out[i, j] = acc


def _step_map(Phi, P, out, D, Nn, Dt, piv, b):
    """out = (Phi21 + Phi22 P)(Phi11 + Phi12 P)^-1, unsymmetrised; D, Nn, Dt (s, s), piv, b (s,) are scratch."""
    s = S_DIM
    for i in range(s):
        for j in range(s):
            d = Phi[i, j]
            nn = Phi[s + i, j]
            for k in range(s):
                d += Phi[i, s + k] * P[k, j]
                nn += Phi[s + i, s + k] * P[k, j]
            D[i, j] = d
            Nn[i, j] = nn
    # out D = Nn  <=>  D^T out^T = Nn^T: LU of D^T with partial pivoting, in place in Dt
    for i in range(s):
        for j in range(s):
            Dt[i, j] = D[j, i]
    for k in range(s):
        p = k
        big = abs(Dt[k, k])
        for i in range(k + 1, s):
            if abs(Dt[i, k]) > big:
                big = abs(Dt[i, k])
                p = i
        piv[k] = p
        if p != k:
            for j in range(s):
                tmp = Dt[k, j]
                Dt[k, j] = Dt[p, j]
                Dt[p, j] = tmp
        inv = 1.0 / Dt[k, k]
        for i in range(k + 1, s):
            Dt[i, k] *= inv
            f = Dt[i, k]
            for j in range(k + 1, s):
                Dt[i, j] -= f * Dt[k, j]
    for r in range(s):
        for i in range(s):
            b[i] = Nn[r, i]
        for k in range(s):
            p = piv[k]
            if p != k:
                tmp = b[k]
                b[k] = b[p]
                b[p] = tmp
        for i in range(1, s):
            acc = b[i]
            for j in range(i):
                acc -= Dt[i, j] * b[j]
            b[i] = acc
        for i in range(s - 1, -1, -1):
            acc = b[i]
            for j in range(i + 1, s):
                acc -= Dt[i, j] * b[j]
            b[i] = acc / Dt[i, i]
        for i in range(s):
            out[r, i] = b[i]


def _derivatives(P, A, Q, S, dP, ddP, W1, W2, W3):
    """dP = dP/dtau = sym(P A) + Q - P S P and ddP = sym(dP A) - sym(P S dP), tau = tf - t."""
    s = S_DIM
    _matmul(P, A, W1, s, s, s)
    _matmul(P, S, W2, s, s, s)
    _matmul(W2, P, W3, s, s, s)
    for i in range(s):
        for j in range(s):
            dP[i, j] = W1[i, j] + W1[j, i] + Q[i, j] - W3[i, j]
    _matmul(dP, A, W1, s, s, s)
    _matmul(W2, dP, W3, s, s, s)
    for i in range(s):
        for j in range(s):
            ddP[i, j] = W1[i, j] + W1[j, i] - W3[i, j] - W3[j, i]


def _copy2(src, dst):
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = src[i, j]


def _grow3(arr, m, cap):
    out = np.empty((cap, arr.shape[1], arr.shape[2]))
    for k in range(m):
        _copy2(arr[k], out[k])
    return out


def _solve_nodes(Phis, A, Q, S, F, total, jmax, h0, tol):
    """Adaptive dyadic exact-map stepping in tau = tf - t from P(tau = 0) = F.

    Phis[j + 1] = expm(-H h0 2^j) for j = -1..jmax. Returns node positions (units of h0), P, dP/dtau,
    d2P/dtau2, the largest midpoint error estimate and the largest asymmetry before symmetrisation.
    """
    s = S_DIM
    cap = 256
    pos = np.empty(cap, dtype=np.int64)
    Ps = np.empty((cap, s, s))
    dPs = np.empty((cap, s, s))
    ddPs = np.empty((cap, s, s))
    W1 = np.empty((s, s))
    W2 = np.empty((s, s))
    W3 = np.empty((s, s))
    D = np.empty((s, s))
    Nn = np.empty((s, s))
    Dt = np.empty((s, s))
    piv = np.empty(s, dtype=np.int64)
    rhs = np.empty(s)
    Pn = np.empty((s, s))
    Pm = np.empty((s, s))
    dPn = np.empty((s, s))
    ddPn = np.empty((s, s))
    pos[0] = 0
    _copy2(F, Ps[0])
    _derivatives(Ps[0], A, Q, S, dPs[0], ddPs[0], W1, W2, W3)
    m = np.int64(1)  # an int64 from the start: one compiled variant of _grow3, not one for a literal 1 too
    j = 0
    at = 0
    worst = 0.0
    asym = 0.0
    while at < total:
        while j > 0 and (at % (1 << j) != 0 or at + (1 << j) > total):
            j -= 1
        k = m - 1
        _step_map(Phis[j + 1], Ps[k], Pn, D, Nn, Dt, piv, rhs)
        _step_map(Phis[j], Ps[k], Pm, D, Nn, Dt, piv, rhs)
        step_asym = 0.0
        for a in range(s):
            for b in range(a + 1, s):
                step_asym = max(step_asym, abs(Pn[a, b] - Pn[b, a]))
                v = 0.5 * (Pn[a, b] + Pn[b, a])
                Pn[a, b] = v
                Pn[b, a] = v
                v = 0.5 * (Pm[a, b] + Pm[b, a])
                Pm[a, b] = v
                Pm[b, a] = v
        _derivatives(Pn, A, Q, S, dPn, ddPn, W1, W2, W3)
        h = h0 * (1 << j)
        err = 0.0
        scale = 0.0
        for a in range(s):
            for b in range(s):
                mid = (
                    0.5 * (Ps[k, a, b] + Pn[a, b])
                    + (5.0 * h / 32.0) * (dPs[k, a, b] - dPn[a, b])
                    + (h * h / 64.0) * (ddPs[k, a, b] + ddPn[a, b])
                )
                err = max(err, abs(mid - Pm[a, b]))
                scale = max(scale, abs(Pn[a, b]), abs(Ps[k, a, b]))
        err /= max(scale, 1e-300)
        if err > tol and j > 0:
            j -= 1
            continue
        if m == cap:
            cap *= 2
            pos2 = np.empty(cap, dtype=np.int64)
            for i in range(m):
                pos2[i] = pos[i]
            pos = pos2
            Ps = _grow3(Ps, m, cap)
            dPs = _grow3(dPs, m, cap)
            ddPs = _grow3(ddPs, m, cap)
        at += 1 << j
        pos[m] = at
        _copy2(Pn, Ps[m])
        _copy2(dPn, dPs[m])
        _copy2(ddPn, ddPs[m])
        m += 1
        worst = max(worst, err)
        asym = max(asym, step_asym)
        if not err < np.inf:
            break
        if err < tol / 64.0 and j < jmax:
            j += 1
    return pos[:m].copy(), Ps[:m].copy(), dPs[:m].copy(), ddPs[:m].copy(), worst, asym


def _expm_levels(X, levels, out):
    """out[j] = expm(X 2^j) for j = 0..levels-1: scaled Taylor series, then repeated squaring.

    Written here rather than calling `scipy.linalg.expm`, whose BLAS calls cost milliseconds on a
    busy machine for a 12 x 12 matrix.
    """
    s = X.shape[0]
    norm = 0.0
    for i in range(s):
        row = 0.0
        for j in range(s):
            row += abs(X[i, j])
        norm = max(norm, row)
    squarings = 0
    while norm > 0.125:
        norm *= 0.5
        squarings += 1
    scale = 0.5**squarings
    term = np.zeros((s, s))
    E = np.zeros((s, s))
    W = np.empty((s, s))
    Xs = np.empty((s, s))
    for i in range(s):
        term[i, i] = 1.0
        E[i, i] = 1.0
        for j in range(s):
            Xs[i, j] = X[i, j] * scale
    for k in range(1, 20):  # ||Xs|| <= 1/8: the remainder after degree 19 is below 1e-30
        _matmul(term, Xs, W, s, s, s)
        for i in range(s):
            for j in range(s):
                term[i, j] = W[i, j] / k
                E[i, j] += term[i, j]
    for _ in range(squarings):
        _matmul(E, E, W, s, s, s)
        _copy2(W, E)
    _copy2(E, out[0])
    for lev in range(1, levels):
        _matmul(out[lev - 1], out[lev - 1], out[lev], s, s, s)
