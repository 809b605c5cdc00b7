r"""Equations of motion of spatial fingers by recursive algorithms, compiled with Numba.

For a `SpatialFinger` with joint angles :math:`q`, the dynamics are

.. math:: M(q)\,\ddot q + b(q, \dot q) = \tau, \qquad b = C(q, \dot q)\,\dot q + G(q),

with gravity a 3D vector :math:`g` in the finger's *base frame* (for a finger of a `Hand`, pass
``hand.finger_gravity(name)``, which is :math:`R_\mathrm{mount}^T g_\mathrm{hand}`). The default
:math:`g = (0, -9.81, 0)` is the planar paper's convention, so that ``spatial_from_planar(finger)`` gives the
planar finger's numbers.

The algorithms are Featherstone's (Rigid Body Dynamics Algorithms, 2008, ch. 5-6) on a serial chain, with
spatial quantities carried as pairs of 3-vectors (angular, linear) in each link's frame:

* the recursive Newton-Euler algorithm (RNEA) for :math:`\tau(q, \dot q, \ddot q)`, :math:`b` and
  :math:`G` (gravity as a fictitious upward acceleration of the base);
* the composite-rigid-body algorithm (CRBA) for :math:`M(q)`.

As in Pinocchio, a constant model (`SpatialModel`: flat float arrays packed once per finger by
`spatial_model`, cached on the finger) is separate from the compiled algorithms (``*_kernel``), which write
into arrays the caller provides. The functions taking a finger (``spatial_*``) are the convenient, checked path.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._cache import source_module
from smarthand._validation import as_array
from smarthand.kinematics.spatial import link_frames
from smarthand.models.spatial import STANDARD_GRAVITY, SpatialFinger

__all__ = [
    "KERNEL_NAMES",
    "PAPER_GRAVITY",
    "SpatialModel",
    "coupled_mass_matrix_and_bias",
    "spatial_bias",
    "spatial_forward_dynamics",
    "spatial_gravity_vector",
    "spatial_inverse_dynamics",
    "spatial_kinetic_energy",
    "spatial_mass_matrix",
    "spatial_kernels",
    "spatial_mass_matrix_and_bias",
    "spatial_model",
    "spatial_potential_energy",
]

#: Gravity of the planar paper in a finger's base frame, :math:`(0, -9.81, 0)` [m/s^2].
PAPER_GRAVITY = (0.0, -STANDARD_GRAVITY, 0.0)


@dataclass(frozen=True, eq=False)
class SpatialModel:
    """A spatial finger packed as flat, read-only float arrays for the compiled algorithms.

    Joint ``k``'s placement in link ``k-1``'s frame is ``(rotations[k], translations[k])``; link ``k``
    carries the spatial inertia ``(masses[k], first_moments[k], inertias[k])`` about its frame's origin.

    Attributes
    ----------
    n : int
        Number of joints.
    rotations : ndarray, shape (n, 3, 3)
        Placement rotations, parent link <- joint frame.
    translations : ndarray, shape (n, 3)
        Placement translations, in the parent link's frame [m].
    axes : ndarray, shape (n, 3)
        Unit joint axes, in the joint (= link) frame.
    masses : ndarray, shape (n,)
        Link masses [kg].
    first_moments : ndarray, shape (n, 3)
        :math:`m_k c_k`, in the link frame [kg m].
    inertias : ndarray, shape (n, 3, 3)
        Rotational inertia about the link frame's origin, :math:`I_c + m(|c|^2 1 - c c^T)` [kg m^2].
    coupling : ndarray, shape (n, k)
        The coupling :math:`S`.
    """

    n: int
    rotations: NDArray[np.float64]
    translations: NDArray[np.float64]
    axes: NDArray[np.float64]
    masses: NDArray[np.float64]
    first_moments: NDArray[np.float64]
    inertias: NDArray[np.float64]
    coupling: NDArray[np.float64]

    @property
    def arrays(self) -> tuple[NDArray[np.float64], ...]:
        """``(rotations, translations, axes, masses, first_moments, inertias)``, the kernels' leading arguments."""
        return self.rotations, self.translations, self.axes, self.masses, self.first_moments, self.inertias


def _frozen(arr) -> NDArray[np.float64]:
    arr = np.ascontiguousarray(arr, dtype=float)
    arr.setflags(write=False)
    return arr


@lru_cache(maxsize=64)
def spatial_model(finger: SpatialFinger) -> SpatialModel:
    """The constant model of `finger` (cached on the finger, which compares and hashes by value).

    Parameters
    ----------
    finger : SpatialFinger

    Returns
    -------
    SpatialModel
    """
    masses = np.array([lk.mass for lk in finger.links])
    coms = np.array([lk.com for lk in finger.links])
    Ic = np.array([lk.inertia for lk in finger.links])
    shift = np.einsum("k,kij->kij", masses, np.einsum("ki,ki->k", coms, coms)[:, None, None] * np.eye(3))
    shift -= masses[:, None, None] * np.einsum("ki,kj->kij", coms, coms)
    return SpatialModel(
        n=finger.n_joints,
        rotations=_frozen([j.rotation for j in finger.joints]),
        translations=_frozen([j.xyz for j in finger.joints]),
        axes=_frozen([j.axis for j in finger.joints]),
        masses=_frozen(masses),
        first_moments=_frozen(masses[:, None] * coms),
        inertias=_frozen(Ic + shift),
        coupling=_frozen(finger.coupling_matrix),
    )


# --- compiled kernels (spatial_kernels.py, compiled through the cache) ------------------------------------

#: The compiled kernels, also attributes of this module (``crba_kernel`` etc., PEP 562).
KERNEL_NAMES = ("crba_kernel", "mass_matrix_and_bias_kernel", "rnea_kernel")


@lru_cache(maxsize=1)
def spatial_kernels() -> ModuleType:
    """The compiled kernels (`spatial_kernels.py`) from the on-disk cache; a fresh cache compiles them once.

    Returns
    -------
    module
        With ``crba_kernel(rotations, translations, axes, masses, first_moments, inertias, q, M)``,
        ``rnea_kernel(..., q, dq, ddq, gravity, tau)`` and ``mass_matrix_and_bias_kernel(..., q, dq, gravity,
        M, b)``, Numba dispatchers callable from Python and from other compiled code.
    """
    text = resources.files("smarthand.dynamics").joinpath("spatial_kernels.py").read_text(encoding="utf-8")
    names = ("_link_rotations", "_rnea", "_crba", *KERNEL_NAMES)
    body = (
        text
        + "\n\nfrom numba import njit as _njit  # noqa: E402\n\n"
        + "".join(f"{name} = _njit(cache=True)({name})\n" for name in names)
    )
    return source_module("spatial_dynamics", body)


def __getattr__(name: str):
    if name in KERNEL_NAMES:
        return getattr(spatial_kernels(), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --- the checked path ----------------------------------------------------------------------------------


def _vectors(finger: SpatialFinger, **values) -> list[NDArray[np.float64]]:
    n = finger.n_joints
    return [np.ascontiguousarray(as_array(v, name, (n,))) for name, v in values.items()]


def _gravity(gravity: ArrayLike) -> NDArray[np.float64]:
    return np.ascontiguousarray(as_array(gravity, "gravity", (3,)))


def spatial_mass_matrix(finger: SpatialFinger, q: ArrayLike) -> NDArray[np.float64]:
    """The mass matrix :math:`M(q)` (CRBA).

    Parameters
    ----------
    finger : SpatialFinger
    q : array_like, shape (n,)
        Joint angles [rad].

    Returns
    -------
    M : ndarray, shape (n, n)
        Symmetric positive definite [kg m^2].
    """
    (q,) = _vectors(finger, q=q)
    M = np.empty((finger.n_joints, finger.n_joints))
    spatial_kernels().crba_kernel(*spatial_model(finger).arrays, q, M)
    return M


def spatial_mass_matrix_and_bias(
    finger: SpatialFinger, q: ArrayLike, dq: ArrayLike, *, gravity: ArrayLike = PAPER_GRAVITY
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r""":math:`M(q)` and :math:`b(q, \dot q) = C(q, \dot q)\dot q + G(q)` in one evaluation.

    Parameters
    ----------
    finger : SpatialFinger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].
    gravity : array_like, shape (3,)
        Gravity in the finger's base frame [m/s^2]; default the paper's :math:`(0, -9.81, 0)`.

    Returns
    -------
    M : ndarray, shape (n, n)
        [kg m^2].
    b : ndarray, shape (n,)
        [N m].
    """
    q, dq = _vectors(finger, q=q, dq=dq)
    n = finger.n_joints
    M, b = np.empty((n, n)), np.empty(n)
    spatial_kernels().mass_matrix_and_bias_kernel(*spatial_model(finger).arrays, q, dq, _gravity(gravity), M, b)
    return M, b


def spatial_inverse_dynamics(
    finger: SpatialFinger, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike, *, gravity: ArrayLike = PAPER_GRAVITY
) -> NDArray[np.float64]:
    r"""Joint torques :math:`\tau = M\ddot q + b` (RNEA).

    Parameters
    ----------
    finger : SpatialFinger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].
    ddq : array_like, shape (n,)
        Joint accelerations [rad/s^2].
    gravity : array_like, shape (3,)
        Gravity in the finger's base frame [m/s^2].

    Returns
    -------
    tau : ndarray, shape (n,)
        [N m].
    """
    q, dq, ddq = _vectors(finger, q=q, dq=dq, ddq=ddq)
    tau = np.empty(finger.n_joints)
    spatial_kernels().rnea_kernel(*spatial_model(finger).arrays, q, dq, ddq, _gravity(gravity), tau)
    return tau


def spatial_bias(
    finger: SpatialFinger, q: ArrayLike, dq: ArrayLike, *, gravity: ArrayLike = PAPER_GRAVITY
) -> NDArray[np.float64]:
    r"""The bias :math:`b(q, \dot q) = C(q, \dot q)\dot q + G(q)` (RNEA at :math:`\ddot q = 0`).

    Parameters
    ----------
    finger : SpatialFinger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].
    gravity : array_like, shape (3,)
        Gravity in the finger's base frame [m/s^2].

    Returns
    -------
    b : ndarray, shape (n,)
        [N m].
    """
    return spatial_inverse_dynamics(finger, q, dq, np.zeros(finger.n_joints), gravity=gravity)


def spatial_gravity_vector(
    finger: SpatialFinger, q: ArrayLike, *, gravity: ArrayLike = PAPER_GRAVITY
) -> NDArray[np.float64]:
    """The generalized gravity :math:`G(q)` (RNEA at rest).

    Parameters
    ----------
    finger : SpatialFinger
    q : array_like, shape (n,)
        Joint angles [rad].
    gravity : array_like, shape (3,)
        Gravity in the finger's base frame [m/s^2].

    Returns
    -------
    G : ndarray, shape (n,)
        [N m].
    """
    zeros = np.zeros(finger.n_joints)
    return spatial_inverse_dynamics(finger, q, zeros, zeros, gravity=gravity)


def spatial_forward_dynamics(
    finger: SpatialFinger, q: ArrayLike, dq: ArrayLike, tau: ArrayLike, *, gravity: ArrayLike = PAPER_GRAVITY
) -> NDArray[np.float64]:
    r"""Joint accelerations :math:`\ddot q = M^{-1}(\tau - b)`.

    Parameters
    ----------
    finger : SpatialFinger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].
    tau : array_like, shape (n,)
        Joint torques [N m].
    gravity : array_like, shape (3,)
        Gravity in the finger's base frame [m/s^2].

    Returns
    -------
    ddq : ndarray, shape (n,)
        [rad/s^2].
    """
    (tau,) = _vectors(finger, tau=tau)
    M, b = spatial_mass_matrix_and_bias(finger, q, dq, gravity=gravity)
    return np.linalg.solve(M, tau - b)


def coupled_mass_matrix_and_bias(
    finger: SpatialFinger, theta: ArrayLike, dtheta: ArrayLike, *, gravity: ArrayLike = PAPER_GRAVITY
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""The equations of motion in the coordinates :math:`\theta`: :math:`S^T M S` and :math:`S^T b` at :math:`S\theta`.

    Parameters
    ----------
    finger : SpatialFinger
    theta, dtheta : array_like, shape (k,)
        Independent coordinates [rad] and their rates [rad/s], ``k = finger.n_independent``.
    gravity : array_like, shape (3,)
        Gravity in the finger's base frame [m/s^2].

    Returns
    -------
    M_theta : ndarray, shape (k, k)
        [kg m^2].
    b_theta : ndarray, shape (k,)
        [N m], so that :math:`M_\theta \ddot\theta + b_\theta = S^T \tau` (the generalized forces of :math:`\theta`).
    """
    k = finger.n_independent
    S = finger.coupling_matrix
    theta = as_array(theta, "theta", (k,))
    dtheta = as_array(dtheta, "dtheta", (k,))
    M, b = spatial_mass_matrix_and_bias(finger, S @ theta, S @ dtheta, gravity=gravity)
    return S.T @ M @ S, S.T @ b


def spatial_kinetic_energy(finger: SpatialFinger, q: ArrayLike, dq: ArrayLike) -> float:
    r"""Kinetic energy :math:`T = \tfrac12 \dot q^T M(q) \dot q` [J].

    Parameters
    ----------
    finger : SpatialFinger
    q, dq : array_like, shape (n,)
        Joint angles [rad] and rates [rad/s].

    Returns
    -------
    T : float
        [J].
    """
    (dq,) = _vectors(finger, dq=dq)
    return float(0.5 * dq @ spatial_mass_matrix(finger, q) @ dq)


def spatial_potential_energy(finger: SpatialFinger, q: ArrayLike, *, gravity: ArrayLike = PAPER_GRAVITY) -> float:
    r"""Potential energy :math:`V = -\sum_k m_k\, g \cdot c_k` [J], zero with every centre of mass at the base origin.

    Parameters
    ----------
    finger : SpatialFinger
    q : array_like, shape (n,)
        Joint angles [rad].
    gravity : array_like, shape (3,)
        Gravity in the finger's base frame [m/s^2].

    Returns
    -------
    V : float
        [J].
    """
    (q,) = _vectors(finger, q=q)
    g = _gravity(gravity)
    frames = link_frames(finger, q)
    coms = frames.positions + np.einsum("kij,kj->ki", frames.rotations, np.array([lk.com for lk in finger.links]))
    masses = np.array([lk.mass for lk in finger.links])
    return float(-(masses @ coms) @ g)
