r"""Closed-form inverse kinematics of spatial fingers that are an abduction joint and a planar chain.

The decomposition (`decompose`) applies to a chain whose joints, read in the base frame at :math:`q = 0`, are

* optionally a first joint, the **abduction** (axis :math:`b` through the knuckle :math:`O`), whose axis is
  perpendicular to the common axis :math:`a` of all the following joints;
* a **planar chain** of joints with parallel (or anti-parallel) axes :math:`a`: a *base* joint, then one or
  more *shape* joints;

and whose coupling drives the abduction and the base joint each by an independent coordinate of its own and
every shape joint by one further coordinate (:math:`q_{s,i} = c_i\,\theta_s`; the paper's index,
:math:`q_3 = 0.7\,q_2`, is the case of two shape joints).

**Abduction from the azimuth.** In the right-handed triad :math:`(a, c = b \times a, b)` at :math:`q = 0` the
planar chain's fingertip lies in the plane :math:`(x - O)\cdot a = h` (its offset from the abduction axis, zero
when the flexion plane contains that axis). Turning the chain by :math:`q_0` about :math:`b` rotates the
components :math:`(h, \gamma)` along :math:`(a, c)`; a target with components :math:`(A, C, B)` thus needs
:math:`\gamma = \pm\sqrt{A^2 + C^2 - h^2}` and :math:`q_0 = \operatorname{atan2}(C, A) - \operatorname{atan2}
(\gamma, h)`: two branches, the second the finger turned over.

**The planar solution** (generalizing `smarthand.kinematics.ik.analytic.two_link_elbow_up`). In the flexion
plane, relative to the base joint, the fingertip is :math:`\mathrm{Rot}(\psi)\,v(\theta_s)` with
:math:`v = d_0 + \sum_i \mathrm{Rot}(\Phi_i)\,d_i` (:math:`d_i` the segments at :math:`q = 0`, :math:`\Phi_i` the
summed shape angles). Its length fixes :math:`\theta_s`: with one shape joint in closed form,
:math:`\Phi_1 = \mp\arccos\frac{r^2 - |d_0|^2 - |d_1|^2}{2|d_0||d_1|} - (\gamma_1 - \gamma_0)` (the minus
branch first: the planar thumb's elbow up); with several, every root of :math:`|v(\theta_s)|^2 = r^2` in the
coordinate's range (a grid of 256 intervals, then safeguarded Newton to round-off). The direction then gives
the base angle :math:`\psi = \operatorname{atan2}(w) - \operatorname{atan2}(v)`.

Of the candidates (abduction branch x planar branch, in that order), each target keeps the first within the
joint limits and the tolerance, else the candidate within the limits closest to it, else the first: the
errors are measured afterwards (`make_spatial_result`), so an unreachable target is flagged, never clipped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.kinematics.ik.base import PathIndependent
from smarthand.kinematics.spatial import fingertip_position, link_frames
from smarthand.kinematics.spatial_ik.base import (
    LIMIT_SLACK,
    POSITION_TOLERANCE,
    SpatialIKResult,
    bounded_box,
    make_spatial_result,
    register_spatial_ik_method,
)
from smarthand.models.spatial import SpatialFinger

__all__ = ["ChainDecomposition", "SpatialAnalyticIK", "decompose"]

#: Tolerance on unit axes for "parallel" (:math:`|z_i \times z_j|`) and "perpendicular" (:math:`|z_i \cdot z_j|`).
AXIS_TOLERANCE = 1e-12

#: Intervals of the grid on which the roots of the shape equation are bracketed (several shape joints).
ROOT_GRID = 256


def _rot2(angle: NDArray[np.float64], d: NDArray[np.float64]) -> NDArray[np.float64]:
    """2D vectors `d`, shape (..., 2), turned by `angle`, shape (...) [rad]."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * d[..., 0] - s * d[..., 1], s * d[..., 0] + c * d[..., 1]], axis=-1)


@dataclass(frozen=True, eq=False)
class ChainDecomposition:
    r"""A spatial finger read as an optional abduction joint followed by a planar chain (see the module docstring).

    Attributes
    ----------
    abduction : int or None
        Index of the abduction joint (0), or None for a planar chain alone.
    base : int
        Index of the planar chain's base joint.
    shape : tuple of int
        Indices of the shape joints (at least one).
    columns : tuple of int
        Columns of :math:`S` of the abduction (or -1), the base and the shape coordinate.
    knuckle : ndarray, shape (3,)
        Origin :math:`O` of the abduction joint (or of the base joint) in the base frame [m].
    abduction_axis : ndarray, shape (3,)
        :math:`b` (unit; zeros without abduction).
    flexion_axis : ndarray, shape (3,)
        :math:`a`, the base joint's axis at :math:`q = 0` (unit).
    plane_basis : ndarray, shape (2, 3)
        Unit vectors :math:`e_1, e_2 = a \times e_1` spanning the flexion plane.
    base_origin : ndarray, shape (3,)
        The base joint's origin at :math:`q = 0` [m].
    offset : float
        :math:`h`, the fingertip plane's distance from the abduction axis along :math:`a` [m].
    segments : ndarray, shape (s + 1, 2)
        :math:`d_0, \ldots, d_s` in the plane basis [m].
    gains : ndarray, shape (s,)
        :math:`\partial \Phi_i / \partial \theta_s` (the summed signed coupling coefficients) [rad/rad].
    base_gain, abduction_gain : float
        :math:`\partial\psi/\partial\theta_b` and :math:`\partial q_0/\partial\theta_a` (the joint's axis sign times
        its coefficient; 0 without abduction).
    """

    abduction: int | None
    base: int
    shape: tuple[int, ...]
    columns: tuple[int, int, int]
    knuckle: NDArray[np.float64]
    abduction_axis: NDArray[np.float64]
    flexion_axis: NDArray[np.float64]
    plane_basis: NDArray[np.float64]
    base_origin: NDArray[np.float64]
    offset: float
    segments: NDArray[np.float64]
    gains: NDArray[np.float64]
    base_gain: float
    abduction_gain: float

    def shape_vector(self, theta_s: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        r""":math:`v(\theta_s)` and :math:`dv/d\theta_s` in the plane basis.

        Parameters
        ----------
        theta_s : ndarray, shape (...)
            The shape coordinate [rad].

        Returns
        -------
        v, dv : ndarray, shape (..., 2)
            [m] and [m/rad].
        """
        theta_s = np.asarray(theta_s, dtype=float)
        v = np.broadcast_to(self.segments[0], theta_s.shape + (2,)).copy()
        dv = np.zeros_like(v)
        for g, d in zip(np.cumsum(self.gains), self.segments[1:]):
            turned = _rot2(g * theta_s, np.broadcast_to(d, theta_s.shape + (2,)))
            v += turned
            dv += g * np.stack([-turned[..., 1], turned[..., 0]], axis=-1)
        return v, dv


def _refuse(finger: SpatialFinger, why: str) -> SmarthandError:
    return SmarthandError(
        f"analytic inverse kinematics needs an abduction joint (optional) followed by a planar chain; finger "
        f"{finger.name!r} {why}: use 'newton'"
    )


def decompose(finger: SpatialFinger) -> ChainDecomposition:
    """Read `finger` as an abduction joint and a planar chain, or refuse it (see the module docstring).

    Parameters
    ----------
    finger : SpatialFinger

    Returns
    -------
    ChainDecomposition

    Raises
    ------
    SmarthandError
        In one line naming what breaks the structure (an axis, the coupling), if the chain does not have it.
    """
    n = finger.n_joints
    frames = link_frames(finger, np.zeros(n))
    z = np.einsum("kij,kj->ki", frames.rotations, np.array([j.axis for j in finger.joints]))
    P, tip = frames.positions, frames.tip

    def parallel(i: int, j: int) -> bool:
        return bool(np.linalg.norm(np.cross(z[i], z[j])) <= AXIS_TOLERANCE)

    if all(parallel(0, j) for j in range(1, n)):
        abduction, first = None, 0
    else:
        abduction, first = 0, 1
        for j in range(2, n):
            if not parallel(1, j):
                raise _refuse(finger, f"has joint {finger.joints[j].name!r} not parallel to {finger.joints[1].name!r}")
        if abs(float(z[0] @ z[1])) > AXIS_TOLERANCE:
            raise _refuse(
                finger,
                f"has its first joint {finger.joints[0].name!r} neither parallel nor perpendicular to the next "
                f"({float(z[0] @ z[1]):.3g} = cosine of their angle)",
            )
    if n - first < 2:
        raise _refuse(finger, f"has {n - first} planar joint(s) after the abduction, not at least 2")
    S = finger.coupling_matrix
    owner = []
    for i, row in enumerate(S):
        nz = np.flatnonzero(row)
        if len(nz) != 1:
            raise _refuse(finger, f"drives joint {finger.joints[i].name!r} by {len(nz)} independent coordinates, not 1")
        owner.append(int(nz[0]))
    groups = [owner[first + 1 :], [owner[first]]] + ([[owner[0]]] if abduction is not None else [])
    cols = [owner[first]] + ([owner[0]] if abduction is not None else [])
    if len(set(groups[0])) != 1 or groups[0][0] in cols or len(set(cols)) != len(cols):
        raise _refuse(
            finger,
            "does not couple one coordinate to the abduction, one to the base joint and one to all the other joints",
        )
    a = z[first]
    sign = np.sign(z @ a)
    e1 = np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
    e1 /= np.linalg.norm(e1)
    basis = np.stack([e1, np.cross(a, e1)])
    points = np.vstack([P[first:], tip[None]])
    segments = np.diff(points, axis=0) @ basis.T
    shape = tuple(range(first + 1, n))
    c_s = groups[0][0]
    gains = np.array([sign[j] * S[j, c_s] for j in shape])
    origin = P[0]
    return ChainDecomposition(
        abduction=abduction,
        base=first,
        shape=shape,
        columns=(owner[0] if abduction is not None else -1, owner[first], c_s),
        knuckle=origin,
        abduction_axis=z[0] if abduction is not None else np.zeros(3),
        flexion_axis=a,
        plane_basis=basis,
        base_origin=P[first],
        offset=float((tip - origin) @ a),
        segments=segments,
        gains=gains,
        base_gain=float(sign[first] * S[first, owner[first]]),
        abduction_gain=float(S[0, owner[0]]) if abduction is not None else 0.0,
    )


def _shape_roots(dec: ChainDecomposition, r2: NDArray[np.float64], lo: float, hi: float) -> NDArray[np.float64]:
    """Every root in [lo, hi] of :math:`|v(\\theta_s)|^2 = r^2` for each target, NaN-padded, shape (m, c) [rad].

    A target with no sign change on the grid gets the grid point of smallest residual, refined by Gauss-Newton
    (a tangential root, or the closest configuration of an unreachable target).
    """
    grid = np.linspace(lo, hi, ROOT_GRID + 1)
    v, _ = dec.shape_vector(grid)
    g = np.sum(v * v, axis=-1)[None, :] - r2[:, None]  # (m, G)
    change = (g[:, :-1] * g[:, 1:] <= 0) & ~((g[:, :-1] == 0) & (g[:, 1:] == 0))
    change[:, 1:] &= g[:, 1:-1] != 0  # a root on a grid point is counted once, from the interval to its left
    rows, cols = np.nonzero(change)
    a, b = grid[cols], grid[cols + 1]
    ga = g[rows, cols]
    x = 0.5 * (a + b)
    rr = r2[rows]
    for _ in range(100):  # safeguarded Newton (rtsafe): a Newton step inside the bracket, else bisection
        vx, dvx = dec.shape_vector(x)
        fx = np.sum(vx * vx, axis=-1) - rr
        left = np.sign(fx) == np.sign(ga)
        a, b = np.where(left, x, a), np.where(left, b, x)
        ga = np.where(left, fx, ga)
        dfx = 2 * np.sum(vx * dvx, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = x - fx / dfx
        # a step outside the bracket is refused; one onto its end (converged there) is kept
        bad = ~np.isfinite(xn) | (xn < np.minimum(a, b)) | (xn > np.maximum(a, b))
        xn = np.where(bad, 0.5 * (a + b), xn)
        # converged: the step is a few units in the last place, or the residual is at the rounding of r^2 (then
        # Newton only wanders by the rounding's ratio to the slope, and a tighter test would run on to the cap)
        eps = np.finfo(float).eps
        still = (np.abs(xn - x) > 4 * eps * np.maximum(1.0, np.abs(x))) & (np.abs(fx) > 16 * eps * rr)
        if not still.any():
            x = xn
            break
        x = xn
    counts = np.bincount(rows, minlength=len(r2))
    out = np.full((len(r2), max(int(counts.max(initial=0)), 1)), np.nan)
    slot = np.arange(len(rows)) - np.repeat(np.cumsum(counts) - counts, counts)
    out[rows, slot] = x
    none = np.flatnonzero(counts == 0)
    if len(none):
        x = grid[np.argmin(np.abs(g[none]), axis=1)]
        for _ in range(50):
            vx, dvx = dec.shape_vector(x)
            fx = np.sum(vx * vx, axis=-1) - r2[none]
            dfx = 2 * np.sum(vx * dvx, axis=-1)
            x = np.clip(x - fx * dfx / (dfx * dfx + 1e-30), lo, hi)
        out[none, 0] = x
    return out


@register_spatial_ik_method("analytic")
class SpatialAnalyticIK(PathIndependent):
    """Closed-form inverse kinematics of an abduction joint and a planar chain (see the module docstring).

    Parameters
    ----------
    finger : SpatialFinger
        Of the structure of `decompose`, else a one-line `SmarthandError`.
    tolerance : float
        Distance from a target within which it counts as reached [m].
    """

    name = "analytic"

    def __init__(self, finger: SpatialFinger, *, tolerance: float = POSITION_TOLERANCE):
        self.finger = finger
        self.tolerance = float(tolerance)
        #: The chain's decomposition (`ChainDecomposition`).
        self.decomposition = decompose(finger)

    def candidates(self, targets: NDArray[np.float64]) -> NDArray[np.float64]:
        """Every candidate solution of each target, abduction branch x planar branch, NaN-padded.

        Parameters
        ----------
        targets : ndarray, shape (m, 3)
            Fingertip positions in the base frame [m].

        Returns
        -------
        theta : ndarray, shape (m, c, k)
            Independent coordinates [rad]; a NaN row is no candidate.
        """
        dec, f = self.decomposition, self.finger
        targets = np.asarray(targets, dtype=float)
        m = len(targets)
        if dec.abduction is not None:
            a, b = dec.flexion_axis, dec.abduction_axis
            c = np.cross(b, a)
            rel = targets - dec.knuckle
            A, C, B = rel @ a, rel @ c, rel @ b
            h = dec.offset
            gam = np.sqrt(np.maximum(A * A + C * C - h * h, 0.0))
            branches = []
            for sg in (1.0, -1.0):
                q0 = np.arctan2(C, A) - np.arctan2(sg * gam, h)
                planar = dec.knuckle + h * a + sg * gam[:, None] * c + B[:, None] * b
                branches.append((q0, planar))
        else:
            branches = [(np.zeros(m), targets)]
        box = bounded_box(f)
        k = f.n_independent
        col_a, col_b, col_s = dec.columns
        out = []
        for q0, planar in branches:
            w = (planar - dec.base_origin) @ dec.plane_basis.T  # (m, 2), the axial part dropped
            r2 = np.sum(w * w, axis=-1)
            if len(dec.shape) == 1:
                d0, d1 = dec.segments
                L0, L1 = np.linalg.norm(d0), np.linalg.norm(d1)
                cos = np.clip((r2 - L0 * L0 - L1 * L1) / (2 * L0 * L1), -1.0, 1.0)
                delta = np.arctan2(d1[1], d1[0]) - np.arctan2(d0[1], d0[0])
                shapes = np.stack([-np.arccos(cos) - delta, np.arccos(cos) - delta], axis=1) / dec.gains[0]
                shapes = self._wrap(shapes, dec.shape[0], col_s)
            else:
                shapes = _shape_roots(dec, r2, *box[col_s])
            for j in range(shapes.shape[1]):
                ts = shapes[:, j]
                v, _ = dec.shape_vector(np.nan_to_num(ts))
                psi = np.arctan2(w[:, 1], w[:, 0]) - np.arctan2(v[:, 1], v[:, 0])
                theta = np.zeros((m, k))
                theta[:, col_s] = ts
                theta[:, col_b] = self._wrap(psi / dec.base_gain, dec.base, col_b)
                if dec.abduction is not None:
                    theta[:, col_a] = self._wrap(q0 / dec.abduction_gain, dec.abduction, col_a)
                out.append(theta)
        theta = np.stack(out, axis=1)
        # next to a straight finger the arccos loses digits (~1e-8 rad): a coordinate nominally outside its
        # range by less than LIMIT_SLACK is put on it, then judged on its true position error
        box = f.independent_limits
        near = (theta >= box[:, 0] - LIMIT_SLACK) & (theta <= box[:, 1] + LIMIT_SLACK)
        return np.where(near, np.clip(theta, box[:, 0], box[:, 1]), theta)

    def _wrap(self, theta: NDArray[np.float64], joint: int, column: int) -> NDArray[np.float64]:
        """`theta`, the coordinate driving `joint` alone, shifted by whole turns of the joint towards the centre
        of its limits (the fingertip is 2 pi periodic in the joint's angle)."""
        coef = self.finger.coupling_matrix[joint, column]
        lo, hi = self.finger.limits_array[joint]
        centre = 0.5 * (lo + hi) if np.isfinite(lo + hi) else 0.0
        q = coef * theta
        return (centre + (q - centre + np.pi) % (2 * np.pi) - np.pi) / coef

    def solve(self, targets: NDArray[np.float64], *, initial: NDArray[np.float64] | None = None) -> SpatialIKResult:
        """The first candidate of each target within the limits and the tolerance (see the module docstring).

        Parameters
        ----------
        targets : ndarray, shape (m, 3)
            Fingertip positions in the base frame [m].
        initial : ndarray, shape (m, n), optional
            Ignored: the closed form needs no starting point.

        Returns
        -------
        SpatialIKResult
        """
        f = self.finger
        targets = np.asarray(targets, dtype=float)
        theta = self.candidates(targets)
        m, c, _ = theta.shape
        valid = np.all(np.isfinite(theta), axis=-1)
        q = np.nan_to_num(theta) @ f.coupling_matrix.T
        err = np.linalg.norm(fingertip_position(f, q) - targets[:, None, :], axis=-1)
        inside = f.within_limits(q) & valid
        ok = inside & (err <= self.tolerance)
        # the first reached candidate; else the one within the limits closest to the target; else the first
        first_ok = np.argmax(ok, axis=1)
        closest_inside = np.argmin(np.where(inside, err, np.inf), axis=1)
        first_valid = np.argmax(valid, axis=1)
        pick = np.where(ok.any(axis=1), first_ok, np.where(inside.any(axis=1), closest_inside, first_valid))
        chosen = np.nan_to_num(theta[np.arange(m), pick])
        return make_spatial_result(f, targets, chosen, self.name, self.tolerance)
