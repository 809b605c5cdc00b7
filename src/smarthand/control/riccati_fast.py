r"""A fast, exact-at-nodes solver of the differential Riccati equation with constant matrices (eq. 37).

.. math:: -\dot P = P A + A^T P + Q - P S P, \qquad S = B R^{-1} B^T, \qquad P(t_f) = F.

With :math:`P = Y X^{-1}` the equation is linear in :math:`(X, Y)`:
:math:`\tfrac{d}{dt}[X; Y] = \mathcal H [X; Y]` with the Hamiltonian
:math:`\mathcal H = [[A, -S], [-Q, -A^T]]`. One step of length :math:`h`
backwards from a node is therefore exact,

.. math:: P(t - h) = (\Phi_{21} + \Phi_{22} P(t))\,(\Phi_{11} + \Phi_{12} P(t))^{-1}, \qquad \Phi = e^{-\mathcal H h},

and well conditioned while :math:`\lambda_{\max} h` is moderate
(:math:`\lambda_{\max}` the largest real part in the spectrum of
:math:`\mathcal H`; the step is capped at :math:`\lambda_{\max} h \le 8`).
The steps are dyadic, :math:`h_j = 2^j h_0` with :math:`h_0 = (t_f - t_0)/2^m`
and :math:`\lambda_{\max} h_0 \le 0.02`, so every :math:`\Phi` comes from one
matrix exponential by repeated squaring, and the nodes land exactly on
:math:`t_0`. Between nodes :math:`P(t)` is the quintic Hermite interpolant of
:math:`P, \dot P, \ddot P` (both derivatives exact, from the equation itself);
the step is chosen so that at each interval's midpoint (where the
interpolation error peaks) the interpolant is within ``tol`` (relative to
:math:`\max|P|`) of the exact one-step map: near :math:`t_f` the fast
transient gets sub-millisecond steps, later the steps grow to the cap. For the
paper's 6-state index finger over 20 s that is a few hundred nodes, well
under a millisecond of compiled work, with :math:`P(t_0)` within 1e-12
(relative) of `scipy.integrate.solve_ivp` (DOP853, rtol 1e-13).

`FastRiccatiSolution` has the interface of `RiccatiSolution` (``P_at``,
``K_at``, ``K``, ``positive_semidefinite``) and `gain_schedule` samples
:math:`K(t)` on a whole time grid in compiled code, which is how the compiled
simulation engine gets its gains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError, as_array, check_square_symmetric

__all__ = ["FastRiccatiSolution", "solve_riccati_fast"]

#: Finest step: lambda_max * h0 <= this (keeps the finest interpolation error near 1e-14).
FINEST_STEP_SCALE = 0.02
#: Longest step: lambda_max * h <= this (keeps each one-step map well conditioned).
LONGEST_STEP_SCALE = 8.0


# --- compiled kernels (plain Python, compiled lazily with numba.njit(cache=True)) ---------


def _matmul(X, Y, out):
    s, r, c = X.shape[0], X.shape[1], Y.shape[1]
    for i in range(s):
        for j in range(c):
            acc = 0.0
            for k in range(r):
                acc += X[i, k] * Y[k, j]
            out[i, j] = acc


def _step_map(Phi, P, out, D, Nn, Dt, piv, b):
    """out = (Phi21 + Phi22 P)(Phi11 + Phi12 P)^-1, unsymmetrised; D, Nn, Dt (s, s), piv, b (s,) are scratch."""
    s = P.shape[0]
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
    s = P.shape[0]
    _matmul(P, A, W1)
    _matmul(P, S, W2)
    _matmul(W2, P, W3)
    for i in range(s):
        for j in range(s):
            dP[i, j] = W1[i, j] + W1[j, i] + Q[i, j] - W3[i, j]
    _matmul(dP, A, W1)
    _matmul(W2, dP, W3)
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
    s = F.shape[0]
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
    m = 1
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
        _matmul(term, Xs, W)
        for i in range(s):
            for j in range(s):
                term[i, j] = W[i, j] / k
                E[i, j] += term[i, j]
    for _ in range(squarings):
        _matmul(E, E, W)
        _copy2(W, E)
    _copy2(E, out[0])
    for lev in range(1, levels):
        _matmul(out[lev - 1], out[lev - 1], out[lev])


def _hermite_sample(t_nodes, V, dV, ddV, times, out):
    """Quintic Hermite of V, shape (m, w) (nodes ascending in t; derivatives in t) at ascending `times` into out.

    Each interval's quintic is converted once to monomial coefficients in u, then evaluated by Horner's rule.
    """
    m = t_nodes.shape[0]
    w = V.shape[1]
    c = np.empty((6, w))
    k = 0
    built = -1
    for i in range(times.shape[0]):
        t = times[i]
        while k < m - 2 and t > t_nodes[k + 1]:
            k += 1
        while k > 0 and t < t_nodes[k]:
            k -= 1
        h = t_nodes[k + 1] - t_nodes[k]
        if built != k:
            for a in range(w):
                qa, va, aa = V[k, a], h * dV[k, a], h * h * ddV[k, a]
                qb, vb, ab = V[k + 1, a], h * dV[k + 1, a], h * h * ddV[k + 1, a]
                c[0, a] = qa
                c[1, a] = va
                c[2, a] = 0.5 * aa
                c[3, a] = 10.0 * (qb - qa) - 6.0 * va - 4.0 * vb - 1.5 * aa + 0.5 * ab
                c[4, a] = 15.0 * (qa - qb) + 8.0 * va + 7.0 * vb + 1.5 * aa - ab
                c[5, a] = 6.0 * (qb - qa) - 3.0 * (va + vb) - 0.5 * (aa - ab)
            built = k
        u = (t - t_nodes[k]) / h
        for a in range(w):
            out[i, a] = c[0, a] + u * (c[1, a] + u * (c[2, a] + u * (c[3, a] + u * (c[4, a] + u * c[5, a]))))


@lru_cache(maxsize=1)
def _kernels():
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a core dependency
        raise ImportError("the fast Riccati solver needs Numba: pip install 'numba>=0.59'") from None
    jit = numba.njit(cache=True, error_model="numpy")
    g = globals()
    kernels = ("_matmul", "_copy2", "_grow3", "_step_map", "_derivatives", "_solve_nodes", "_expm_levels")
    for name in (*kernels, "_hermite_sample"):
        g[name] = jit(g[name])
    return g["_solve_nodes"], g["_hermite_sample"], g["_expm_levels"]


# --- the public solver ---------------------------------------------------------------


@dataclass(frozen=True)
class FastRiccatiSolution:
    r"""Solution :math:`P(t)` of the differential Riccati equation at adaptive nodes, with a quintic dense output.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Node times, increasing, from ``t0`` to ``tf`` [s].
    P : ndarray, shape (m, s, s)
        :math:`P` at the nodes, exact up to round-off (symmetrised).
    dP, ddP : ndarray, shape (m, s, s)
        :math:`\dot P` [1/s] and :math:`\ddot P` [1/s^2] at the nodes, from the equation.
    success : bool
        Whether every interval met ``tol`` and the solution stayed finite.
    message : str
    max_asymmetry : float
        Largest ``max|P - P'|`` of a step before symmetrisation.
    R_inv_Bt : ndarray, shape (n, s)
        :math:`R^{-1}B^T`, so that ``K = R_inv_Bt @ P``.
    tol : float
        Requested relative accuracy of the dense output between nodes.
    max_interpolation_error : float
        Largest relative midpoint error estimate over the accepted intervals.
    """

    t: NDArray[np.float64]
    P: NDArray[np.float64]
    dP: NDArray[np.float64]
    ddP: NDArray[np.float64]
    success: bool
    message: str
    max_asymmetry: float
    R_inv_Bt: NDArray[np.float64]
    tol: float
    max_interpolation_error: float

    @cached_property
    def min_eigenvalue(self) -> float:
        """Smallest eigenvalue of :math:`P` over the nodes."""
        return float(np.min(np.linalg.eigvalsh(self.P)))

    @property
    def positive_semidefinite(self) -> bool:
        """Whether :math:`P(t)` stayed positive semidefinite at every node (to round-off)."""
        return self.min_eigenvalue >= -1e-10 * max(1.0, float(np.max(np.abs(self.P))))

    @property
    def K(self) -> NDArray[np.float64]:
        """Gain at the nodes, shape (m, n, s)."""
        return self.R_inv_Bt @ self.P

    def _sample(self, V, dV, ddV, t: ArrayLike) -> NDArray[np.float64]:
        t = np.asarray(t, dtype=float)
        flat = t.ravel()
        if flat.size and (np.min(flat) < self.t[0] - 1e-12 * max(1.0, abs(self.t[0])) or np.max(flat) > self.t[-1]):
            raise SmarthandError(f"`t` must lie in [t0, tf] = [{self.t[0]:g}, {self.t[-1]:g}] s")
        order = np.argsort(flat, kind="stable")
        out = np.empty((flat.size, *V.shape[1:]))
        w = int(np.prod(V.shape[1:]))
        flat_nodes = (a.reshape(len(a), w) for a in (V, dV, ddV))
        _kernels()[1](self.t, *flat_nodes, np.clip(flat[order], self.t[0], self.t[-1]), out.reshape(flat.size, w))
        res = np.empty_like(out)
        res[order] = out
        return res.reshape(t.shape + V.shape[1:])

    def P_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """:math:`P(t)`, shape ``t.shape + (s, s)``, ``t`` in ``[t0, tf]`` [s]."""
        return self._sample(self.P, self.dP, self.ddP, t)

    def K_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """Gain :math:`K(t) = R^{-1}B^T P(t)`, shape ``t.shape + (n, s)`` (eq. 36)."""
        return self._sample(*self._gain_nodes, t)

    @cached_property
    def _gain_nodes(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        G = self.R_inv_Bt
        return (np.ascontiguousarray(G @ self.P), np.ascontiguousarray(G @ self.dP), np.ascontiguousarray(G @ self.ddP))

    def gain_schedule(self, times: ArrayLike) -> NDArray[np.float64]:
        """:math:`K` at increasing `times` [s] in ``[t0, tf]``, shape ``(len(times), n, s)``, in compiled code.

        This is `K_at` for a sorted grid without the sorting, e.g. the
        stage times of a fixed-step integrator.
        """
        times = np.ascontiguousarray(times, dtype=float)
        if times.ndim != 1:
            raise SmarthandError(f"`times` must be one-dimensional, got shape {times.shape}")
        if times.size > 1 and np.any(np.diff(times) < 0):
            raise SmarthandError("`times` must be non-decreasing")
        V, dV, ddV = self._gain_nodes
        out = np.empty((times.size, *V.shape[1:]))
        if times.size:
            if times[0] < self.t[0] - 1e-12 * max(1.0, abs(self.t[0])) or times[-1] > self.t[-1]:
                raise SmarthandError(f"`times` must lie in [t0, tf] = [{self.t[0]:g}, {self.t[-1]:g}] s")
            w = V.shape[1] * V.shape[2]
            flat_nodes = (a.reshape(len(a), w) for a in (V, dV, ddV))
            _kernels()[1](self.t, *flat_nodes, np.clip(times, self.t[0], self.t[-1]), out.reshape(times.size, w))
        return out


def _check_inputs(A, B, Q, R, F, t0, tf):
    A = as_array(A, "A")
    s = A.shape[0] if A.ndim == 2 else -1
    A = as_array(A, "A", (s, s))
    B = as_array(B, "B", (s, None))
    n = B.shape[1]
    Q, R, F = as_array(Q, "Q"), as_array(R, "R"), as_array(F, "F")
    check_square_symmetric(Q, "Q", s)
    check_square_symmetric(F, "F", s)
    check_square_symmetric(R, "R", n)
    lam = np.linalg.eigvalsh(R)[0]
    if lam <= 0:
        raise SmarthandError(f"`R` must be positive definite; its smallest eigenvalue is {lam:.4g}")
    if not (np.isfinite(t0) and np.isfinite(tf)) or tf <= t0:
        raise SmarthandError(f"`tf` must be greater than `t0` = {t0}, got {tf}")
    return A, B, 0.5 * (Q + Q.T), R, 0.5 * (F + F.T)


def solve_riccati_fast(
    A: ArrayLike,
    B: ArrayLike,
    Q: ArrayLike,
    R: ArrayLike,
    F: ArrayLike,
    t0: float,
    tf: float,
    *,
    tol: float = 1e-11,
) -> FastRiccatiSolution:
    """Solve the differential Riccati equation (eq. 37) backwards from ``P(tf) = F`` (eq. 38), fast.

    Parameters
    ----------
    A : array_like, shape (s, s)
    B : array_like, shape (s, n)
    Q : array_like, shape (s, s)
        Symmetric state weight (semidefiniteness is reported, not required).
    R : array_like, shape (n, n)
        Symmetric positive definite control weight.
    F : array_like, shape (s, s)
        Symmetric terminal weight.
    t0, tf : float
        Horizon [s], ``tf > t0``.
    tol : float
        Relative accuracy (to ``max|P|``) of the dense output between nodes, in ``[1e-14, 1e-3]``.
        The nodes themselves are exact up to round-off whatever `tol`.

    Returns
    -------
    FastRiccatiSolution
    """
    A, B, Q, R, F = _check_inputs(A, B, Q, R, F, t0, tf)
    if not (isinstance(tol, (int, float)) and 1e-14 <= tol <= 1e-3):
        raise SmarthandError(f"`tol` must be a number in [1e-14, 1e-3], got {tol!r}")
    s = A.shape[0]
    R_inv_Bt = np.linalg.solve(R, B.T)
    S = B @ R_inv_Bt
    S = 0.5 * (S + S.T)
    H = np.block([[A, -S], [-Q, -A.T]])
    T = float(tf - t0)
    lam = float(np.max(np.abs(np.linalg.eigvals(H).real)))
    lam = max(lam, 1e-3 / T, float(np.linalg.norm(H, 1)) * 1e-3)
    levels_total = int(min(40, max(4, math.ceil(math.log2(T * lam / FINEST_STEP_SCALE)))))
    total = 1 << levels_total
    h0 = T / total
    jmax = int(max(0, min(levels_total, math.floor(math.log2(LONGEST_STEP_SCALE / (lam * h0))))))
    Phis = np.empty((jmax + 2, 2 * s, 2 * s))
    solve_nodes, _, expm_levels = _kernels()
    expm_levels(np.ascontiguousarray(-H * (0.5 * h0)), jmax + 2, Phis)
    pos, P, dP, ddP, worst, asym = solve_nodes(
        Phis, np.ascontiguousarray(A), np.ascontiguousarray(Q), np.ascontiguousarray(S), F, total, jmax, h0, tol
    )
    finite = bool(np.all(np.isfinite(P[-1])))
    reached = int(pos[-1]) == total
    ok = finite and reached and worst <= tol
    if not finite:
        message = f"P(t) became non-finite at t = {tf - pos[-1] * h0:.6g} s"
    elif not reached:
        message = f"stopped at t = {tf - pos[-1] * h0:.6g} s before t0"
    elif worst > tol:
        message = f"dense output error estimate {worst:.3g} exceeds tol = {tol:.3g} at the finest step h = {h0:.3g} s"
    else:
        message = f"{len(pos)} exact nodes; dense output within {worst:.2g} (relative)"
    t_nodes = tf - pos[::-1] * h0
    t_nodes[0] = t0
    return FastRiccatiSolution(
        t=t_nodes,
        P=P[::-1].copy(),
        dP=-dP[::-1],  # d/dt = -d/dtau
        ddP=ddP[::-1].copy(),
        success=ok,
        message=message,
        max_asymmetry=float(asym),
        R_inv_Bt=R_inv_Bt,
        tol=float(tol),
        max_interpolation_error=float(worst),
    )
