r"""The differential Riccati equation of the finite-time LQR (eqs. 35-39).

.. math:: -\dot P = P A + A^T P + Q - P B R^{-1} B^T P, \qquad P(t_f) = F,

integrated backwards from :math:`t_f` to :math:`t_0`; the gain is
:math:`K(t) = R^{-1} B^T P(t)` and the optimal input :math:`u^* = -K x` (eq. 36).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError, as_array, check_square_symmetric

if TYPE_CHECKING:
    from scipy.integrate import OdeSolution

__all__ = ["RiccatiSolution", "check_riccati_problem", "definiteness", "solve_differential_riccati"]


def definiteness(M: NDArray[np.float64], *, rtol: float = 1e-12) -> str:
    """``"positive definite"``, ``"positive semidefinite"`` or ``"indefinite"``.

    Parameters
    ----------
    M : ndarray, shape (s, s)
        A square matrix; the eigenvalues of its symmetric part :math:`(M + M^T)/2` are judged.
    rtol : float
        Eigenvalues within ``rtol * max(1, max|eigenvalue|)`` of zero count as zero.

    Returns
    -------
    str
    """
    lam = np.linalg.eigvalsh(0.5 * (M + M.T))
    tol = rtol * max(1.0, float(np.max(np.abs(lam))))
    if lam[0] > tol:
        return "positive definite"
    if lam[0] >= -tol:
        return "positive semidefinite"
    return "indefinite"


@dataclass(frozen=True)
class RiccatiSolution:
    """Solution :math:`P(t)` of the differential Riccati equation on ``[t0, tf]``.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Times of the integrator's steps, increasing [s].
    P : ndarray, shape (m, 2n, 2n)
        Riccati matrix at `t`.
    success : bool
        Whether the integration reached ``t0``.
    message : str
        The integrator's message.
    max_asymmetry : float
        Largest ``max|P - P'|`` over the steps, before symmetrisation.
    min_eigenvalue : float
        Smallest eigenvalue of ``P`` over the steps.
    R_inv_Bt : ndarray, shape (n, 2n)
        :math:`R^{-1}B^T`, so that ``K = R_inv_Bt @ P``.
    """

    t: NDArray[np.float64]
    P: NDArray[np.float64]
    success: bool
    message: str
    max_asymmetry: float
    min_eigenvalue: float
    R_inv_Bt: NDArray[np.float64]
    _dense: OdeSolution

    @property
    def positive_semidefinite(self) -> bool:
        """Whether :math:`P(t)` stayed positive semidefinite at every step (to round-off)."""
        return self.min_eigenvalue >= -1e-10 * max(1.0, float(np.max(np.abs(self.P))))

    def P_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """:math:`P(t)` from the integrator's dense output, symmetrised.

        Parameters
        ----------
        t : array_like
            Times in ``[t0, tf]`` [s].

        Returns
        -------
        P : ndarray, shape ``t.shape + (2n, 2n)``
        """
        t = np.asarray(t, dtype=float)
        m = self.P.shape[-1]
        if t.ndim == 0:  # one time (a controller's every call): the dense output's scalar path, the same numbers
            P = self._dense(t).reshape(m, m)
        else:
            y = self._dense(t.ravel())  # (m*m, k)
            P = np.moveaxis(y, -1, 0).reshape(t.shape + (m, m))
        return 0.5 * (P + np.swapaxes(P, -1, -2))

    def K_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """Gain :math:`K(t) = R^{-1}B^T P(t)` (eq. 36).

        Parameters
        ----------
        t : array_like
            Times in ``[t0, tf]`` [s].

        Returns
        -------
        K : ndarray, shape ``t.shape + (n, 2n)``
        """
        return self.R_inv_Bt @ self.P_at(t)

    @property
    def K(self) -> NDArray[np.float64]:
        """Gain at the integrator's steps, shape (m, n, 2n)."""
        return self.R_inv_Bt @ self.P


def check_riccati_problem(A, B, Q, R, F, t0, tf) -> tuple[NDArray[np.float64], ...]:
    """Validate the data of a differential Riccati problem (eqs. 37-38); the arrays as float arrays.

    Parameters
    ----------
    A : array_like, shape (s, s)
    B : array_like, shape (s, n)
    Q, F : array_like, shape (s, s)
        Symmetric state and terminal weights.
    R : array_like, shape (n, n)
        Symmetric positive definite control weight.
    t0, tf : float
        Horizon [s], ``tf > t0``.

    Returns
    -------
    tuple of ndarray
        ``(A, B, Q, R, F)``.

    Raises
    ------
    SmarthandError
        Naming the first argument of the wrong shape, not symmetric, or (R) not positive definite.
    """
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
    return A, B, Q, R, F


def solve_differential_riccati(
    A: ArrayLike,
    B: ArrayLike,
    Q: ArrayLike,
    R: ArrayLike,
    F: ArrayLike,
    t0: float,
    tf: float,
    *,
    rtol: float = 1e-12,
    atol: float = 1e-12,
    method: str = "DOP853",
) -> RiccatiSolution:
    """Solve the differential Riccati equation (eq. 37) backwards from ``P(tf) = F`` (eq. 38).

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
    rtol, atol : float
        Tolerances of `scipy.integrate.solve_ivp`.
    method : str
        A `solve_ivp` method with dense output.

    Returns
    -------
    RiccatiSolution

    Examples
    --------
    The scalar integrator :math:`\\dot x = u` with :math:`Q = R = 1`, :math:`F = 0` has
    :math:`P(t) = \\tanh(t_f - t)`:

    >>> import numpy as np
    >>> from smarthand.control import solve_differential_riccati
    >>> sol = solve_differential_riccati([[0.0]], [[1.0]], [[1.0]], [[1.0]], [[0.0]], 0.0, 5.0)
    >>> sol.success
    True
    >>> print(f"{sol.P_at(4.0)[0, 0]:.8f} {np.tanh(1.0):.8f}")
    0.76159416 0.76159416

    On the double integrator of one joint (eq. 33) with :math:`Q = I`, the gain far from
    :math:`t_f` is the infinite-horizon one, :math:`K = [1, \\sqrt 3]`:

    >>> from smarthand.control.linearization import error_dynamics
    >>> A, B = error_dynamics(1)
    >>> sol = solve_differential_riccati(A, B, np.eye(2), [[1.0]], np.zeros((2, 2)), 0.0, 20.0)
    >>> sol.K_at(0.0).round(6)
    array([[1.      , 1.732051]])
    """
    A, B, Q, R, F = check_riccati_problem(A, B, Q, R, F, t0, tf)
    s = A.shape[0]
    R_inv_Bt = np.linalg.solve(R, B.T)
    S = B @ R_inv_Bt

    def rhs(_t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        P = y.reshape(s, s)
        PA = P @ A
        return (-(PA + PA.T) - Q + P @ S @ P).ravel()

    from scipy.integrate import solve_ivp  # here, not at import: the fast solver never loads it (0.5 s)

    sol = solve_ivp(rhs, (tf, t0), F.ravel(), method=method, rtol=rtol, atol=atol, dense_output=True)
    P = np.moveaxis(sol.y, -1, 0).reshape(-1, s, s)[::-1]
    asym = float(np.max(np.abs(P - np.swapaxes(P, -1, -2))))
    Psym = 0.5 * (P + np.swapaxes(P, -1, -2))
    min_eig = float(np.min(np.linalg.eigvalsh(Psym)))
    return RiccatiSolution(
        t=sol.t[::-1].copy(),
        P=Psym,
        success=bool(sol.success),
        message=str(sol.message),
        max_asymmetry=asym,
        min_eigenvalue=min_eig,
        R_inv_Bt=R_inv_Bt,
        _dense=sol.sol,
    )
