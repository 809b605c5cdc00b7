r"""A spatial finger's :math:`M(q)` and :math:`b(q, \dot q)` as SymPy expressions, for the C generator.

The spatial fingers (`smarthand.models.spatial.SpatialFinger`, the five-finger and anatomical hands) have no
Lagrangian derivation; their dynamics are the recursive algorithms of `smarthand.dynamics.spatial`. Here the
recursive Newton-Euler algorithm is evaluated once on SymPy scalars — the model's constants as numbers
(`smarthand.dynamics.spatial.spatial_model`), the joint angles as the symbols :math:`\cos q_k, \sin q_k`, the
rates as symbols — which gives expressions that `smarthand.export.c_code` eliminates common subexpressions
from and prints, as it does for the planar fingers.

In link :math:`k`'s frame, with :math:`E_k = R_k\,\mathrm{Rot}(a_k, q_k)` (parent :math:`\leftarrow` link,
Rodrigues: :math:`\mathrm{Rot} = 1 + \sin q\,[a]_\times + (1 - \cos q)[a]_\times^2`) and :math:`r_k` the
joint's position in the parent's frame:

.. math::

    \omega_k = E_k^T\omega_{k-1} + a_k\dot q_k, \qquad
    \alpha_k = E_k^T\alpha_{k-1} + a_k\ddot q_k + \omega_k \times a_k\dot q_k, \\
    \ddot p_k = E_k^T(\ddot p_{k-1} + \alpha_{k-1}\times r_k + \omega_{k-1}\times(\omega_{k-1}\times r_k)),
    \qquad \ddot p_0 = -g, \\
    f_k = m_k\ddot p_k + \alpha_k\times h_k + \omega_k\times(\omega_k\times h_k) + \textstyle\sum E_j f_j, \\
    n_k = I_k\alpha_k + \omega_k\times I_k\omega_k + h_k\times\ddot p_k
          + \textstyle\sum (E_j n_j + r_j \times E_j f_j), \qquad \tau_k = a_k\cdot n_k

(:math:`h_k = m_k c_k` the first moment, :math:`I_k` the inertia about the link's origin, sums over the
child). :math:`b = \tau(q, \dot q, 0)` with gravity; column :math:`j` of :math:`M` is
:math:`\tau(q, 0, e_j)` without gravity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from smarthand.dynamics.spatial import spatial_model
from smarthand.models.spatial import SpatialFinger

__all__ = ["SpatialExpressions", "spatial_dynamics_expressions"]


@dataclass(frozen=True)
class SpatialExpressions:
    """:math:`M(q)` and :math:`b(q, \\dot q)` of a spatial finger as SymPy expressions.

    Attributes
    ----------
    n : int
        Number of joints.
    M_upper : tuple of sympy.Expr
        :math:`M_{ij}` for ``i <= j``, row by row [kg m^2].
    b : tuple of sympy.Expr, shape (n,)
        :math:`C(q, \\dot q)\\dot q + G(q)` [N m].
    c, s : tuple of sympy.Symbol
        The symbols standing for :math:`\\cos q_k` and :math:`\\sin q_k`.
    dq : tuple of sympy.Symbol
        The joint rates [rad/s].
    """

    n: int
    M_upper: tuple
    b: tuple
    c: tuple
    s: tuple
    dq: tuple


def _cross(a, b):
    import sympy as sp

    return sp.Matrix([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _num(x: float):
    import sympy as sp

    return sp.Float(float(x)) if x != 0 else sp.Integer(0)


def _matrix(a) -> object:
    import sympy as sp

    a = np.asarray(a, dtype=float)
    return sp.Matrix(a.shape[0], a.shape[1] if a.ndim == 2 else 1, [_num(v) for v in a.ravel()])


def spatial_dynamics_expressions(finger: SpatialFinger, *, g: ArrayLike) -> SpatialExpressions:
    """The symbolic :math:`M` and :math:`b` of `finger` by the recursive Newton-Euler algorithm.

    Parameters
    ----------
    finger : SpatialFinger
    g : array_like, shape (3,)
        Gravity in the finger's base frame [m/s^2] (for a finger of a hand: ``hand.finger_gravity(name)``).

    Returns
    -------
    SpatialExpressions
    """
    import sympy as sp

    model = spatial_model(finger)
    n = model.n
    c = sp.symbols(f"cq1:{n + 1}", real=True)
    s = sp.symbols(f"sq1:{n + 1}", real=True)
    dq = sp.symbols(f"dq1:{n + 1}", real=True)
    one = sp.eye(3)
    E, r, a, m, h, inertia = [], [], [], [], [], []
    for k in range(n):
        ax = _matrix(model.axes[k])
        K = sp.Matrix([[0, -ax[2], ax[1]], [ax[2], 0, -ax[0]], [-ax[1], ax[0], 0]])
        rot = one + s[k] * K + (1 - c[k]) * (K * K)
        E.append((_matrix(model.rotations[k]) * rot).applyfunc(sp.expand))
        r.append(_matrix(model.translations[k]))
        a.append(ax)
        m.append(_num(model.masses[k]))
        h.append(_matrix(model.first_moments[k]))
        inertia.append(_matrix(model.inertias[k]))
    zero = sp.zeros(3, 1)

    def rnea(rates, accelerations, gravity):
        w_p, al_p, acc_p = zero, zero, -_matrix(gravity)
        frames = []
        for k in range(n):
            Et = E[k].T
            w = Et * w_p + a[k] * rates[k]
            al = Et * al_p + a[k] * accelerations[k] + _cross(w, a[k] * rates[k])
            acc = Et * (acc_p + _cross(al_p, r[k]) + _cross(w_p, _cross(w_p, r[k])))
            f = m[k] * acc + _cross(al, h[k]) + _cross(w, _cross(w, h[k]))
            mom = inertia[k] * al + _cross(w, inertia[k] * w) + _cross(h[k], acc)
            frames.append([f, mom])
            w_p, al_p, acc_p = w, al, acc
        tau = [None] * n
        for k in range(n - 1, -1, -1):
            f, mom = frames[k]
            tau[k] = (a[k].T * mom)[0]
            if k > 0:
                Ef = E[k] * f
                frames[k - 1][0] = frames[k - 1][0] + Ef
                frames[k - 1][1] = frames[k - 1][1] + E[k] * mom + _cross(r[k], Ef)
        return tau

    zeros = [0] * n
    b = rnea(list(dq), zeros, np.asarray(g, dtype=float))
    columns = [rnea(zeros, [1 if i == j else 0 for i in range(n)], np.zeros(3)) for j in range(n)]
    M_upper = tuple(columns[j][i] for i in range(n) for j in range(i, n))
    return SpatialExpressions(n=n, M_upper=M_upper, b=tuple(b), c=c, s=s, dq=dq)
