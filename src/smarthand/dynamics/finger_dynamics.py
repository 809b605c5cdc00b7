r"""The equations of motion of any finger, planar or spatial: one entry point for the later stages.

A planar `Finger` (the paper's) has its Lagrangian dynamics (`smarthand.dynamics.numeric`, generated code);
a `SpatialFinger` its recursive algorithms (`smarthand.dynamics.spatial`, CRBA and RNEA). Both give
:math:`M(q)\ddot q + N(q, \dot q) = \tau` with :math:`N = C\dot q + G`. Gravity is passed as a 3D vector in
the finger's base frame (`smarthand.models.Scenario.gravity_vector`), or as a number, a planar finger's
``(0, -g, 0)`` (`gravity_vector`); a planar finger takes it along the y axis of its plane only.

`engine_parameters` gives the flat parameter vector that the compiled engine's kernels take, with the
matching kernel family (`smarthand.simulation.compiled.kernel_module.kernels`, ``spatial=``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError, as_array
from smarthand.dynamics import numeric
from smarthand.dynamics.codegen import dynamics_parameters
from smarthand.dynamics.spatial import spatial_forward_dynamics, spatial_mass_matrix, spatial_mass_matrix_and_bias
from smarthand.dynamics.spatial_codegen import spatial_parameters
from smarthand.models.finger import Finger
from smarthand.models.spatial import SpatialFinger

__all__ = [
    "engine_parameters",
    "finger_forward_dynamics",
    "finger_mass_matrix",
    "finger_mass_matrix_and_bias",
    "gravity_vector",
]


def gravity_vector(g: float | ArrayLike) -> NDArray[np.float64]:
    """Gravity as a 3D vector in a finger's base frame: a number is a planar finger's, ``(0, -g, 0)`` [m/s^2].

    Parameters
    ----------
    g : float or array_like of shape (3,)
        The magnitude along -y of a planar finger's plane (the paper's convention; negative points it up), or
        the vector itself [m/s^2].
    """
    if np.ndim(g) == 0:
        return np.array([0.0, -float(g), 0.0])
    return as_array(g, "gravity", (3,))


def _planar_g(finger: Finger, gravity: ArrayLike) -> float:
    g = gravity_vector(gravity)
    if g[0] != 0.0 or g[2] != 0.0:
        raise SmarthandError(
            f"`gravity` of planar finger {finger.name!r} must lie along the y axis of its plane, (0, -g, 0) "
            f"m/s^2, got {g.tolist()}"
        )
    return float(-g[1])


def finger_mass_matrix(finger: Finger | SpatialFinger, q: ArrayLike) -> NDArray[np.float64]:
    """The mass matrix :math:`M(q)`, shape (n, n) [kg m^2], of a planar or spatial finger.

    Parameters
    ----------
    finger : Finger or SpatialFinger
    q : array_like, shape (n,)
        Joint angles [rad].
    """
    if isinstance(finger, SpatialFinger):
        return spatial_mass_matrix(finger, q)
    return numeric.mass_matrix(finger, q)


def finger_mass_matrix_and_bias(
    finger: Finger | SpatialFinger, q: ArrayLike, dq: ArrayLike, *, gravity: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r""":math:`M(q)`, shape (n, n) [kg m^2], and :math:`N(q, \dot q) = C\dot q + G`, shape (n,) [N m].

    Parameters
    ----------
    finger : Finger or SpatialFinger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].
    gravity : float or array_like of shape (3,)
        Gravity in the finger's base frame [m/s^2] (`gravity_vector`).
    """
    if isinstance(finger, SpatialFinger):
        return spatial_mass_matrix_and_bias(finger, q, dq, gravity=gravity_vector(gravity))
    return numeric.mass_matrix_and_bias(finger, q, dq, g=_planar_g(finger, gravity))


def finger_forward_dynamics(
    finger: Finger | SpatialFinger, q: ArrayLike, dq: ArrayLike, tau: ArrayLike, *, gravity: ArrayLike
) -> NDArray[np.float64]:
    r"""Joint accelerations :math:`\ddot q = M^{-1}(\tau - N)`, shape (n,) [rad/s^2].

    Parameters
    ----------
    finger : Finger or SpatialFinger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].
    tau : array_like, shape (n,)
        Joint torques [N m].
    gravity : float or array_like of shape (3,)
        Gravity in the finger's base frame [m/s^2] (`gravity_vector`).
    """
    if isinstance(finger, SpatialFinger):
        return spatial_forward_dynamics(finger, q, dq, tau, gravity=gravity_vector(gravity))
    return numeric.forward_dynamics(finger, q, dq, tau, g=_planar_g(finger, gravity))


def engine_parameters(finger: Finger | SpatialFinger, gravity: ArrayLike) -> NDArray[np.float64]:
    """The parameter vector of the compiled engine's dynamics for `finger`.

    Parameters
    ----------
    finger : Finger or SpatialFinger
    gravity : float or array_like of shape (3,)
        Gravity in the finger's base frame [m/s^2] (`gravity_vector`).

    Returns
    -------
    p : ndarray
        Shape (4n + 1,) for a planar finger (`smarthand.dynamics.codegen.dynamics_parameters`), (28n + 3,) for a
        spatial one (`smarthand.dynamics.spatial_codegen.spatial_parameters`).
    """
    if isinstance(finger, SpatialFinger):
        return spatial_parameters(finger, gravity_vector(gravity))
    return dynamics_parameters(finger, g=_planar_g(finger, gravity))
