"""Cubic-polynomial fingertip trajectories (eqs. 1-7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError, as_array

__all__ = ["CubicTrajectory", "cubic_coefficients", "cubic_trajectory"]


def _span(t0: float, tf: float) -> tuple[float, float]:
    try:
        t0, tf = float(t0), float(tf)
    except (TypeError, ValueError):
        raise SmarthandError(f"`t0` and `tf` must be numbers [s], got {t0!r} and {tf!r}") from None
    if not (np.isfinite(t0) and np.isfinite(tf)) or tf <= t0:
        raise SmarthandError(f"`tf` must be a finite time greater than `t0` = {t0}, got {tf}")
    return t0, tf


def cubic_coefficients(
    t0: float, p0: ArrayLike, v0: ArrayLike, tf: float, pf: ArrayLike, vf: ArrayLike
) -> NDArray[np.float64]:
    r"""Coefficients :math:`A = T^{-1} P` of the cubic through the boundary conditions (eqs. 4-7).

    Parameters
    ----------
    t0, tf : float
        Initial and terminal time [s], ``tf > t0``.
    p0, v0, pf, vf : array_like, shape (d,)
        Position [m] and velocity [m/s] at ``t0`` and ``tf``, one entry per
        Cartesian coordinate.

    Returns
    -------
    A : ndarray, shape (4, d)
        ``A[k]`` multiplies :math:`t^k` (eq. 1).
    """
    t0, tf = _span(t0, tf)
    p0 = as_array(np.atleast_1d(as_array(p0, "p0")), "p0", (None,))
    d = p0.shape[0]
    P = np.vstack(
        [p0]
        + [as_array(np.atleast_1d(as_array(v, name)), name, (d,)) for v, name in ((v0, "v0"), (pf, "pf"), (vf, "vf"))]
    )
    try:
        T = np.array(
            [
                [1.0, t0, t0**2, t0**3],
                [0.0, 1.0, 2 * t0, 3 * t0**2],
                [1.0, tf, tf**2, tf**3],
                [0.0, 1.0, 2 * tf, 3 * tf**2],
            ]
        )
        A = np.linalg.solve(T, P)
    except (np.linalg.LinAlgError, OverflowError):
        A = np.full((4, d), np.nan)
    if not np.all(np.isfinite(A)):
        raise SmarthandError(
            f"the time matrix T of eq. 5 is singular in floating point for `t0` = {t0}, `tf` = {tf}: "
            "use times of moderate size (e.g. start at t0 = 0)"
        )
    return A


@dataclass(frozen=True)
class CubicTrajectory:
    r"""A cubic in time for each coordinate: position, velocity and acceleration (eqs. 1-3).

    Attributes
    ----------
    coefficients : ndarray, shape (4, d)
        ``A[k]`` multiplies :math:`(t - t_0)^k`: the cubic of eqs. 1-7 written
        in the time since the start, which keeps full precision however late
        the motion starts. For the paper's :math:`t_0 = 0` these are eq. 1's
        :math:`A_0 \dots A_3`.
    t0, tf : float
        Time span [s]; outside it the trajectory holds its end points at rest.
    boundary : ndarray, shape (4, d), optional
        The boundary conditions :math:`P = [p_0, v_0, p_f, v_f]` (eq. 7) [m, m/s]: at ``t0`` and ``tf``
        themselves `evaluate` returns these exactly (the polynomial meets them only to round-off, e.g. a
        velocity of 1e-19 m/s where the finger is to be at rest).
    """

    coefficients: NDArray[np.float64]
    t0: float
    tf: float
    boundary: NDArray[np.float64] | None = None

    def evaluate(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Position, velocity and acceleration at times `t` (eqs. 1-3).

        Times are clipped to ``[t0, tf]`` and velocity and acceleration are zero outside it.

        Parameters
        ----------
        t : array_like
            Times [s].

        Returns
        -------
        p, v, a : ndarray, shape ``t.shape + (d,)``
            Position [m], velocity [m/s] and acceleration [m/s^2].
        """
        t = np.asarray(t, dtype=float)
        tc = (np.clip(t, self.t0, self.tf) - self.t0)[..., None]
        inside = ((t >= self.t0) & (t <= self.tf))[..., None]
        A0, A1, A2, A3 = self.coefficients
        p = A0 + tc * (A1 + tc * (A2 + tc * A3))
        v = (A1 + tc * (2 * A2 + 3 * A3 * tc)) * inside
        a = (2 * A2 + 6 * A3 * tc) * inside
        if self.boundary is not None:
            for where, (pb, vb) in ((t == self.t0, self.boundary[:2]), (t == self.tf, self.boundary[2:])):
                p = np.where(where[..., None], pb, p)
                v = np.where(where[..., None], vb, v)
        return p, v, a


def cubic_trajectory(
    t0: float, p0: ArrayLike, v0: ArrayLike, tf: float, pf: ArrayLike, vf: ArrayLike
) -> CubicTrajectory:
    """The cubic trajectory through ``(t0, p0, v0)`` and ``(tf, pf, vf)`` (eqs. 1-7), in ``t - t0``.

    Parameters
    ----------
    t0, tf : float
        Initial and terminal time [s], ``tf > t0``.
    p0, v0, pf, vf : array_like, shape (d,)
        Position [m] and velocity [m/s] at ``t0`` and ``tf``, one entry per
        Cartesian coordinate.

    Returns
    -------
    CubicTrajectory
    """
    t0, tf = _span(t0, tf)
    A = cubic_coefficients(0.0, p0, v0, float(tf) - float(t0), pf, vf)
    boundary = np.array([np.broadcast_to(np.asarray(x, dtype=float), A.shape[1:]) for x in (p0, v0, pf, vf)])
    return CubicTrajectory(A, float(t0), float(tf), boundary)
