"""Compiled recursive algorithms of spatial chains (`smarthand.dynamics.spatial`), in plain Python.

This file is not imported as a module: `smarthand.dynamics.spatial` copies its text into a generated module
in the on-disk cache (`smarthand._cache`) and compiles every function there with ``numba.njit(cache=True)``,
so that a second process loads the machine code instead of compiling it. The kernels write into arrays the
caller provides; their arguments are a `SpatialModel`'s arrays (`SpatialModel.arrays`).
"""

import numpy as np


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
