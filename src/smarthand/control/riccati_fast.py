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
``K_at``, ``K``, ``positive_semidefinite``); `gain_schedule` samples
:math:`K(t)` on a whole time grid in compiled code, and `gain_nodes` gives
the interpolant's nodes, from which the compiled simulation engine evaluates
the gain at each of its stage times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from importlib import resources
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._cache import source_module
from smarthand._hermite import compiled_hermite
from smarthand._validation import SmarthandError
from smarthand.control.riccati import check_riccati_problem

__all__ = ["FastRiccatiSolution", "solve_riccati_fast"]

#: Finest step: lambda_max * h0 <= this (keeps the finest interpolation error near 1e-14).
FINEST_STEP_SCALE = 0.02
#: Longest step: lambda_max * h <= this (keeps each one-step map well conditioned).
LONGEST_STEP_SCALE = 8.0


_KERNEL_NAMES = ("_copy2", "_grow3", "_step_map", "_derivatives", "_solve_nodes", "_expm_levels")


@lru_cache(maxsize=8)
def _kernels(s: int) -> ModuleType:
    """The compiled kernels of `riccati_kernels.py` for state size `s` (its ``S_DIM``), from the on-disk cache.

    `_matmul` is inlined where it is called, so that the sizes its callers give are constants in it.
    """
    text = resources.files("smarthand.control").joinpath("riccati_kernels.py").read_text(encoding="utf-8")
    binding = (
        "\n\n# --- bound by smarthand.control.riccati_fast: every kernel compiled, its machine code cached here ---\n"
        "from numba import njit as _njit  # noqa: E402\n\n"
        f"S_DIM = {int(s)}\n"
        '_matmul = _njit(cache=True, error_model="numpy", inline="always")(_matmul)\n'
        f"for _name in {_KERNEL_NAMES!r}:\n"
        '    globals()[_name] = _njit(cache=True, error_model="numpy")(globals()[_name])\n'
    )
    return source_module(f"riccati_s{int(s)}", text + binding)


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
        compiled_hermite()(
            self.t, *flat_nodes, np.clip(flat[order], self.t[0], self.t[-1]), out.reshape(flat.size, 1, w)
        )
        res = np.empty_like(out)
        res[order] = out
        return res.reshape(t.shape + V.shape[1:])

    def P_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """:math:`P(t)` from the quintic dense output.

        Parameters
        ----------
        t : array_like
            Times in ``[t0, tf]``, in any order [s].

        Returns
        -------
        P : ndarray, shape ``t.shape + (s, s)``
        """
        return self._sample(self.P, self.dP, self.ddP, t)

    def K_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """Gain :math:`K(t) = R^{-1}B^T P(t)` (eq. 36).

        Parameters
        ----------
        t : array_like
            Times in ``[t0, tf]``, in any order [s].

        Returns
        -------
        K : ndarray, shape ``t.shape + (n, s)``
        """
        return self._sample(*self.gain_nodes, t)

    @cached_property
    def gain_nodes(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """:math:`K, \\dot K, \\ddot K` at the nodes `t`, each C-contiguous, shape (m, n, s): K(t)'s Hermite nodes."""
        G = self.R_inv_Bt
        return (np.ascontiguousarray(G @ self.P), np.ascontiguousarray(G @ self.dP), np.ascontiguousarray(G @ self.ddP))

    def gain_schedule(self, times: ArrayLike) -> NDArray[np.float64]:
        """:math:`K` at non-decreasing `times` in ``[t0, tf]``, in compiled code.

        This is `K_at` for a sorted grid without the sorting, e.g. the
        stage times of a fixed-step integrator.

        Parameters
        ----------
        times : array_like, shape (k,)
            Non-decreasing times in ``[t0, tf]`` [s].

        Returns
        -------
        K : ndarray, shape (k, n, s)
        """
        times = np.ascontiguousarray(times, dtype=float)
        if times.ndim != 1:
            raise SmarthandError(f"`times` must be one-dimensional, got shape {times.shape}")
        if times.size > 1 and np.any(np.diff(times) < 0):
            raise SmarthandError("`times` must be non-decreasing")
        V, dV, ddV = self.gain_nodes
        out = np.empty((times.size, *V.shape[1:]))
        if times.size:
            if times[0] < self.t[0] - 1e-12 * max(1.0, abs(self.t[0])) or times[-1] > self.t[-1]:
                raise SmarthandError(f"`times` must lie in [t0, tf] = [{self.t[0]:g}, {self.t[-1]:g}] s")
            w = V.shape[1] * V.shape[2]
            flat_nodes = (a.reshape(len(a), w) for a in (V, dV, ddV))
            compiled_hermite()(
                self.t, *flat_nodes, np.clip(times, self.t[0], self.t[-1]), out.reshape(times.size, 1, w)
            )
        return out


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
    A, B, Q, R, F = check_riccati_problem(A, B, Q, R, F, t0, tf)
    Q, F = 0.5 * (Q + Q.T), 0.5 * (F + F.T)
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
    kernels = _kernels(s)
    kernels._expm_levels(np.ascontiguousarray(-H * (0.5 * h0)), jmax + 2, Phis)
    pos, P, dP, ddP, worst, asym = kernels._solve_nodes(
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
