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

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import as_array
from smarthand.kinematics.spatial import link_frames
from smarthand.models.spatial import STANDARD_GRAVITY, SpatialFinger

__all__ = [
    "PAPER_GRAVITY",
    "SpatialModel",
    "coupled_mass_matrix_and_bias",
    "crba_kernel",
    "mass_matrix_and_bias_kernel",
    "rnea_kernel",
    "spatial_bias",
    "spatial_forward_dynamics",
    "spatial_gravity_vector",
    "spatial_inverse_dynamics",
    "spatial_kinetic_energy",
    "spatial_mass_matrix",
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


# --- compiled kernels ----------------------------------------------------------------------------------


@njit(cache=False)
def _link_rotations(rotations, axes, q, Q):  # pragma: no cover - compiled
    # Q[k] = P_k Rot(a_k, q_k): link k's orientation in link k-1's frame (parent <- child)
    for k in range(q.shape[0]):
        x, y, z = axes[k, 0], axes[k, 1], axes[k, 2]
        s, c = np.sin(q[k]), np.cos(q[k])
        t = 1.0 - c
        r00, r01, r02 = c + t * x * x, t * x * y - s * z, t * x * z + s * y
        r10, r11, r12 = t * x * y + s * z, c + t * y * y, t * y * z - s * x
        r20, r21, r22 = t * x * z - s * y, t * y * z + s * x, c + t * z * z
        for i in range(3):
            p0, p1, p2 = rotations[k, i, 0], rotations[k, i, 1], rotations[k, i, 2]
            Q[k, i, 0] = p0 * r00 + p1 * r10 + p2 * r20
            Q[k, i, 1] = p0 * r01 + p1 * r11 + p2 * r21
            Q[k, i, 2] = p0 * r02 + p1 * r12 + p2 * r22


@njit(cache=False)
def _rnea(Q, translations, axes, masses, first_moments, inertias, dq, ddq, gravity, tau, work):  # pragma: no cover
    # work: (n, 6) spatial forces (f linear, n moment about the link origin), link frames
    n = dq.shape[0]
    wx = wy = wz = 0.0  # angular velocity of the previous link, its frame
    ax = ay = az = 0.0  # its angular acceleration
    lx, ly, lz = -gravity[0], -gravity[1], -gravity[2]  # linear acceleration of its origin (gravity as base lift)
    for k in range(n):
        rx, ry, rz = translations[k, 0], translations[k, 1], translations[k, 2]
        # acceleration of joint k's origin, parent frame: a + dw x r + w x (w x r)
        cx, cy, cz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx
        px = lx + (ay * rz - az * ry) + (wy * cz - wz * cy)
        py = ly + (az * rx - ax * rz) + (wz * cx - wx * cz)
        pz = lz + (ax * ry - ay * rx) + (wx * cy - wy * cx)
        # to link k's frame: E = Q[k]^T
        ewx = Q[k, 0, 0] * wx + Q[k, 1, 0] * wy + Q[k, 2, 0] * wz
        ewy = Q[k, 0, 1] * wx + Q[k, 1, 1] * wy + Q[k, 2, 1] * wz
        ewz = Q[k, 0, 2] * wx + Q[k, 1, 2] * wy + Q[k, 2, 2] * wz
        eax = Q[k, 0, 0] * ax + Q[k, 1, 0] * ay + Q[k, 2, 0] * az
        eay = Q[k, 0, 1] * ax + Q[k, 1, 1] * ay + Q[k, 2, 1] * az
        eaz = Q[k, 0, 2] * ax + Q[k, 1, 2] * ay + Q[k, 2, 2] * az
        lx = Q[k, 0, 0] * px + Q[k, 1, 0] * py + Q[k, 2, 0] * pz
        ly = Q[k, 0, 1] * px + Q[k, 1, 1] * py + Q[k, 2, 1] * pz
        lz = Q[k, 0, 2] * px + Q[k, 1, 2] * py + Q[k, 2, 2] * pz
        sx, sy, sz = axes[k, 0] * dq[k], axes[k, 1] * dq[k], axes[k, 2] * dq[k]
        wx, wy, wz = ewx + sx, ewy + sy, ewz + sz
        # dw = E dw_prev + a ddq + (E w_prev) x (a dq)
        ax = eax + axes[k, 0] * ddq[k] + (ewy * sz - ewz * sy)
        ay = eay + axes[k, 1] * ddq[k] + (ewz * sx - ewx * sz)
        az = eaz + axes[k, 2] * ddq[k] + (ewx * sy - ewy * sx)
        # body force about the origin: f = m a + dw x h + w x (w x h); n = I dw + w x I w + h x a
        m = masses[k]
        hx, hy, hz = first_moments[k, 0], first_moments[k, 1], first_moments[k, 2]
        whx, why, whz = wy * hz - wz * hy, wz * hx - wx * hz, wx * hy - wy * hx
        fx = m * lx + (ay * hz - az * hy) + (wy * whz - wz * why)
        fy = m * ly + (az * hx - ax * hz) + (wz * whx - wx * whz)
        fz = m * lz + (ax * hy - ay * hx) + (wx * why - wy * whx)
        Ik = inertias[k]
        iwx = Ik[0, 0] * wx + Ik[0, 1] * wy + Ik[0, 2] * wz
        iwy = Ik[1, 0] * wx + Ik[1, 1] * wy + Ik[1, 2] * wz
        iwz = Ik[2, 0] * wx + Ik[2, 1] * wy + Ik[2, 2] * wz
        nx = Ik[0, 0] * ax + Ik[0, 1] * ay + Ik[0, 2] * az + (wy * iwz - wz * iwy) + (hy * lz - hz * ly)
        ny = Ik[1, 0] * ax + Ik[1, 1] * ay + Ik[1, 2] * az + (wz * iwx - wx * iwz) + (hz * lx - hx * lz)
        nz = Ik[2, 0] * ax + Ik[2, 1] * ay + Ik[2, 2] * az + (wx * iwy - wy * iwx) + (hx * ly - hy * lx)
        work[k, 0], work[k, 1], work[k, 2], work[k, 3], work[k, 4], work[k, 5] = fx, fy, fz, nx, ny, nz
    fx = fy = fz = nx = ny = nz = 0.0  # the child's force, in the current link's frame
    for k in range(n - 1, -1, -1):
        fx += work[k, 0]
        fy += work[k, 1]
        fz += work[k, 2]
        nx += work[k, 3]
        ny += work[k, 4]
        nz += work[k, 5]
        tau[k] = axes[k, 0] * nx + axes[k, 1] * ny + axes[k, 2] * nz
        # to the parent's frame: f' = Q f, n' = Q n + r x f'
        gx = Q[k, 0, 0] * fx + Q[k, 0, 1] * fy + Q[k, 0, 2] * fz
        gy = Q[k, 1, 0] * fx + Q[k, 1, 1] * fy + Q[k, 1, 2] * fz
        gz = Q[k, 2, 0] * fx + Q[k, 2, 1] * fy + Q[k, 2, 2] * fz
        rx, ry, rz = translations[k, 0], translations[k, 1], translations[k, 2]
        mx = Q[k, 0, 0] * nx + Q[k, 0, 1] * ny + Q[k, 0, 2] * nz + (ry * gz - rz * gy)
        my = Q[k, 1, 0] * nx + Q[k, 1, 1] * ny + Q[k, 1, 2] * nz + (rz * gx - rx * gz)
        mz = Q[k, 2, 0] * nx + Q[k, 2, 1] * ny + Q[k, 2, 2] * nz + (rx * gy - ry * gx)
        fx, fy, fz, nx, ny, nz = gx, gy, gz, mx, my, mz


@njit(cache=False)
def _crba(Q, translations, axes, masses, first_moments, inertias, M, work):  # pragma: no cover - compiled
    # work: (n, 13) composite inertia of links k..n-1 about link k's origin, its frame: m, h (3), I (9)
    n = masses.shape[0]
    h = np.empty(3)
    QI = np.empty((3, 3))
    for k in range(n):
        work[k, 0] = masses[k]
        for i in range(3):
            work[k, 1 + i] = first_moments[k, i]
            for j in range(3):
                work[k, 4 + 3 * i + j] = inertias[k, i, j]
    for k in range(n - 1, 0, -1):
        # add the composite of k into its parent k-1: rotate (Q h, Q I Q^T), then shift by r
        m = work[k, 0]
        r0, r1, r2 = translations[k, 0], translations[k, 1], translations[k, 2]
        for i in range(3):
            h[i] = Q[k, i, 0] * work[k, 1] + Q[k, i, 1] * work[k, 2] + Q[k, i, 2] * work[k, 3]
        for i in range(3):
            for j in range(3):
                QI[i, j] = Q[k, i, 0] * work[k, 4 + j] + Q[k, i, 1] * work[k, 7 + j] + Q[k, i, 2] * work[k, 10 + j]
        r = (r0, r1, r2)
        rr = r0 * r0 + r1 * r1 + r2 * r2
        rh = r0 * h[0] + r1 * h[1] + r2 * h[2]
        work[k - 1, 0] += m
        for i in range(3):
            work[k - 1, 1 + i] += m * r[i] + h[i]
            for j in range(3):
                # I_parent-origin = Q I Q^T + m(|r|^2 1 - r r^T) + 2 (r.h) 1 - (r h^T + h r^T)
                v = QI[i, 0] * Q[k, j, 0] + QI[i, 1] * Q[k, j, 1] + QI[i, 2] * Q[k, j, 2]
                v -= m * r[i] * r[j] + r[i] * h[j] + h[i] * r[j]
                if i == j:
                    v += m * rr + 2.0 * rh
                work[k - 1, 4 + 3 * i + j] += v
    for k in range(n):
        a0, a1, a2 = axes[k, 0], axes[k, 1], axes[k, 2]
        h0, h1, h2 = work[k, 1], work[k, 2], work[k, 3]
        # the composite's spatial force for motion (a, 0) about link k's origin: n = I a, f = a x h
        nx = work[k, 4] * a0 + work[k, 5] * a1 + work[k, 6] * a2
        ny = work[k, 7] * a0 + work[k, 8] * a1 + work[k, 9] * a2
        nz = work[k, 10] * a0 + work[k, 11] * a1 + work[k, 12] * a2
        fx, fy, fz = a1 * h2 - a2 * h1, a2 * h0 - a0 * h2, a0 * h1 - a1 * h0
        M[k, k] = a0 * nx + a1 * ny + a2 * nz
        for j in range(k, 0, -1):
            gx = Q[j, 0, 0] * fx + Q[j, 0, 1] * fy + Q[j, 0, 2] * fz
            gy = Q[j, 1, 0] * fx + Q[j, 1, 1] * fy + Q[j, 1, 2] * fz
            gz = Q[j, 2, 0] * fx + Q[j, 2, 1] * fy + Q[j, 2, 2] * fz
            rx, ry, rz = translations[j, 0], translations[j, 1], translations[j, 2]
            mx = Q[j, 0, 0] * nx + Q[j, 0, 1] * ny + Q[j, 0, 2] * nz + (ry * gz - rz * gy)
            my = Q[j, 1, 0] * nx + Q[j, 1, 1] * ny + Q[j, 1, 2] * nz + (rz * gx - rx * gz)
            mz = Q[j, 2, 0] * nx + Q[j, 2, 1] * ny + Q[j, 2, 2] * nz + (rx * gy - ry * gx)
            fx, fy, fz, nx, ny, nz = gx, gy, gz, mx, my, mz
            M[k, j - 1] = axes[j - 1, 0] * nx + axes[j - 1, 1] * ny + axes[j - 1, 2] * nz
            M[j - 1, k] = M[k, j - 1]


@njit(cache=False)
def rnea_kernel(
    rotations, translations, axes, masses, first_moments, inertias, q, dq, ddq, gravity, tau
):  # pragma: no cover - compiled
    r"""Inverse dynamics :math:`\tau = M\ddot q + C\dot q + G` by the RNEA, written into `tau`.

    Parameters
    ----------
    rotations, translations, axes, masses, first_moments, inertias : ndarray
        A `SpatialModel`'s arrays (`SpatialModel.arrays`).
    q, dq, ddq : ndarray, shape (n,)
        Joint angles [rad], rates [rad/s] and accelerations [rad/s^2].
    gravity : ndarray, shape (3,)
        Gravity in the base frame [m/s^2].
    tau : ndarray, shape (n,)
        Output: joint torques [N m].
    """
    n = q.shape[0]
    Q = np.empty((n, 3, 3))
    _link_rotations(rotations, axes, q, Q)
    _rnea(Q, translations, axes, masses, first_moments, inertias, dq, ddq, gravity, tau, np.empty((n, 6)))


@njit(cache=False)
def crba_kernel(rotations, translations, axes, masses, first_moments, inertias, q, M):  # pragma: no cover
    """The mass matrix :math:`M(q)` by the CRBA, written (both triangles) into `M`.

    Parameters
    ----------
    rotations, translations, axes, masses, first_moments, inertias : ndarray
        A `SpatialModel`'s arrays (`SpatialModel.arrays`).
    q : ndarray, shape (n,)
        Joint angles [rad].
    M : ndarray, shape (n, n)
        Output [kg m^2].
    """
    n = q.shape[0]
    Q = np.empty((n, 3, 3))
    _link_rotations(rotations, axes, q, Q)
    _crba(Q, translations, axes, masses, first_moments, inertias, M, np.empty((n, 13)))


@njit(cache=False)
def mass_matrix_and_bias_kernel(
    rotations, translations, axes, masses, first_moments, inertias, q, dq, gravity, M, b
):  # pragma: no cover - compiled
    r""":math:`M(q)` (CRBA) and :math:`b = C\dot q + G` (RNEA at :math:`\ddot q = 0`) in one pass, into `M`, `b`.

    Parameters
    ----------
    rotations, translations, axes, masses, first_moments, inertias : ndarray
        A `SpatialModel`'s arrays (`SpatialModel.arrays`).
    q, dq : ndarray, shape (n,)
        Joint angles [rad] and rates [rad/s].
    gravity : ndarray, shape (3,)
        Gravity in the base frame [m/s^2].
    M : ndarray, shape (n, n)
        Output [kg m^2].
    b : ndarray, shape (n,)
        Output [N m].
    """
    n = q.shape[0]
    Q = np.empty((n, 3, 3))
    _link_rotations(rotations, axes, q, Q)
    _crba(Q, translations, axes, masses, first_moments, inertias, M, np.empty((n, 13)))
    _rnea(Q, translations, axes, masses, first_moments, inertias, dq, np.zeros(n), gravity, b, np.empty((n, 6)))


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
    crba_kernel(*spatial_model(finger).arrays, q, M)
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
    mass_matrix_and_bias_kernel(*spatial_model(finger).arrays, q, dq, _gravity(gravity), M, b)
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
    rnea_kernel(*spatial_model(finger).arrays, q, dq, ddq, _gravity(gravity), tau)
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
