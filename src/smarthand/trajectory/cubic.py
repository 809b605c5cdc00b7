"""Cubic-polynomial fingertip trajectories (eqs. 1-7)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._cache import source_module
from smarthand._validation import SmarthandError, as_array

__all__ = ["CubicTrajectory", "cubic_coefficients", "cubic_trajectory"]


_NO_BOUNDARY = np.empty((0, 0))  # a trajectory without `boundary`


@lru_cache(maxsize=1)
def _kernels() -> ModuleType:
    """The compiled evaluation (`cubic_kernels.py`), from the on-disk cache."""
    text = resources.files("smarthand.trajectory").joinpath("cubic_kernels.py").read_text(encoding="utf-8")
    body = (
        text
        + "\n\nfrom numba import njit as _njit  # noqa: E402\n\ncubic_evaluate = _njit(cache=True)(cubic_evaluate)\n"
    )
    return source_module("cubic", body)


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
    return _solved(t0, tf, _conditions(p0, v0, pf, vf))


def _conditions(p0: ArrayLike, v0: ArrayLike, pf: ArrayLike, vf: ArrayLike) -> NDArray[np.float64]:
    """The boundary conditions :math:`P = [p_0, v_0, p_f, v_f]` (eq. 7), shape (4, d), each checked."""
    try:  # the usual case in one array: four finite vectors of one length
        P = np.array((p0, v0, pf, vf), dtype=float)
        if P.ndim == 2 and np.isfinite(P).all():
            return P
    except (TypeError, ValueError):
        pass
    p0 = as_array(np.atleast_1d(as_array(p0, "p0")), "p0", (None,))
    d = p0.shape[0]
    return np.vstack(
        [p0]
        + [as_array(np.atleast_1d(as_array(v, name)), name, (d,)) for v, name in ((v0, "v0"), (pf, "pf"), (vf, "vf"))]
    )


def _solved(t0: float, tf: float, P: NDArray[np.float64]) -> NDArray[np.float64]:
    """:math:`A = T^{-1} P` (eq. 5) for checked times and conditions, shape (4, d)."""
    d = P.shape[1]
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
        A = np.ascontiguousarray(self.coefficients, dtype=float).reshape(4, -1)
        shape = t.shape + A.shape[1:]
        boundary = _NO_BOUNDARY if self.boundary is None else np.ascontiguousarray(self.boundary, dtype=float)
        if boundary.shape != (4, A.shape[1]) and self.boundary is not None:
            boundary = np.ascontiguousarray(np.broadcast_to(boundary.reshape(4, -1), (4, A.shape[1])))
        flat = np.ascontiguousarray(t.reshape(-1))
        p, v, a = np.empty((3, flat.size, A.shape[1]))
        _kernels().cubic_evaluate(A, self.t0, self.tf, boundary, flat, p, v, a)
        return p.reshape(shape), v.reshape(shape), a.reshape(shape)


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
    P = _conditions(p0, v0, pf, vf)
    A = _solved(*_span(0.0, tf - t0), P)
    return CubicTrajectory(A, t0, tf, P)
