r"""Lagrangian derivation of planar n-link finger dynamics with SymPy (eqs. 20-23).

Link :math:`k` has length :math:`L_k`, mass :math:`m_k`, inertia :math:`I_k`
about its centre of mass at distance :math:`r_k` from joint :math:`k`.
With :math:`\phi_k = q_1 + \dots + q_k`, the centre of mass is at

.. math:: c_k = \sum_{j<k} L_j [\cos\phi_j, \sin\phi_j] + r_k [\cos\phi_k, \sin\phi_k],

so :math:`T = \sum_k \tfrac12 m_k |\dot c_k|^2 + \tfrac12 I_k \dot\phi_k^2` and
:math:`V = \sum_k m_k g\, c_{k,y}` (gravity along :math:`-y`). The
Euler-Lagrange equations :math:`\frac{d}{dt}\partial_{\dot q}\mathcal L - \partial_q\mathcal L = \tau`
with :math:`\mathcal L = T - V` are expanded and split as
:math:`M(q)\ddot q + C(q,\dot q) + G(q) = \tau`:
:math:`M = \partial(\text{EL})/\partial\ddot q`, :math:`G = \text{EL}|_{\dot q = \ddot q = 0}`,
:math:`C = \text{EL} - M\ddot q - G`.

The derivation is symbolic in the parameters, so one derivation per number
of links serves every finger; it is cached in memory.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from smarthand import _limits
from smarthand._validation import SmarthandError

__all__ = ["SymbolicDynamics", "derive_dynamics", "format_equations"]


@dataclass(frozen=True)
class SymbolicDynamics:
    """Symbolic equations of motion ``M(q) ddq + C(q, dq) + G(q) = tau`` of an n-link planar chain.

    Attributes
    ----------
    n : int
        Number of links.
    q, dq, ddq : tuple of sympy.Symbol
        Joint angles, rates and accelerations.
    L, m, I, r : tuple of sympy.Symbol
        Link lengths, masses, inertias about the centre of mass, centre-of-mass distances.
    g : sympy.Symbol
        Gravitational acceleration along -y.
    M : sympy.Matrix, shape (n, n)
    C : sympy.Matrix, shape (n, 1)
    G : sympy.Matrix, shape (n, 1)
    T, V : sympy.Expr
        Kinetic and potential energy.
    """

    n: int
    q: tuple
    dq: tuple
    ddq: tuple
    L: tuple
    m: tuple
    I: tuple  # noqa: E741
    r: tuple
    g: sp.Symbol
    M: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    T: sp.Expr
    V: sp.Expr

    @property
    def parameters(self) -> tuple:
        """Parameter symbols in the order the numeric functions take them: L, m, I, r, g."""
        return (*self.L, *self.m, *self.I, *self.r, self.g)


def _syms(prefix: str, n: int, **kw) -> tuple:
    return tuple(sp.symbols(f"{prefix}1:{n + 1}", **kw))


@lru_cache(maxsize=8)
def derive_dynamics(n: int) -> SymbolicDynamics:
    """Derive ``M``, ``C``, ``G`` of a planar ``n``-link chain by the Lagrangian method.

    Parameters
    ----------
    n : int
        Number of links, in ``[1, 5]`` (`smarthand._limits.MAX_LINKS`: 5 links take about 3 s, 8 links 32 s,
        12 links more than 23 GB).
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SmarthandError(f"`n` must be a positive integer, got {n!r}")
    if n > _limits.MAX_LINKS:
        raise SmarthandError(f"`n` must be at most {_limits.MAX_LINKS} links (the limit MAX_LINKS), got {n}")
    q, dq, ddq = _syms("q", n, real=True), _syms("dq", n, real=True), _syms("ddq", n, real=True)
    L, m, I, r = (_syms(s, n, positive=True) for s in ("L", "m", "I", "r"))  # noqa: E741
    g = sp.Symbol("g", nonnegative=True)
    # |dc_k/dt|^2 written with cos(phi_i - phi_j) directly, so no trigonometric
    # simplification is needed afterwards (phi_i - phi_j = q_{j+1} + ... + q_i).
    dphi = [sum(dq[: k + 1]) for k in range(n)]
    T = sp.Integer(0)
    V = sp.Integer(0)
    for k in range(n):
        arm = [*L[:k], r[k]]
        for i in range(k + 1):
            for j in range(k + 1):
                T += (
                    sp.Rational(1, 2)
                    * m[k]
                    * arm[i]
                    * arm[j]
                    * sp.cos(sum(q[j + 1 : i + 1]) - sum(q[i + 1 : j + 1]))
                    * dphi[i]
                    * dphi[j]
                )
        T += sp.Rational(1, 2) * I[k] * dphi[k] ** 2
        V += m[k] * g * sum(arm[j] * sp.sin(sum(q[: j + 1])) for j in range(k + 1))
    lag = T - V

    def ddt(expr: sp.Expr) -> sp.Expr:
        return sum(sp.diff(expr, q[j]) * dq[j] + sp.diff(expr, dq[j]) * ddq[j] for j in range(n))

    el = [sp.expand(ddt(sp.diff(lag, dq[i])) - sp.diff(lag, q[i])) for i in range(n)]
    M = sp.Matrix(n, n, lambda i, j: sp.collect(el[i].coeff(ddq[j]), [*m, *I]))
    zero = {s: 0 for s in (*dq, *ddq)}
    G = sp.Matrix(n, 1, lambda i, _: sp.factor_terms(el[i].subs(zero)))
    C = sp.Matrix(n, 1, lambda i, _: sp.factor_terms(sp.expand(el[i] - sum(M[i, j] * ddq[j] for j in range(n)) - G[i])))
    return SymbolicDynamics(n=n, q=q, dq=dq, ddq=ddq, L=L, m=m, I=I, r=r, g=g, M=M, C=C, G=G, T=T, V=V)


def format_equations(n: int, *, fmt: str = "text", finger_name: str | None = None) -> str:
    """The equations of motion of an n-link finger as plain text or LaTeX.

    Parameters
    ----------
    n : int
        Number of links.
    fmt : {"text", "latex"}
    finger_name : str, optional
        Used in the heading.
    """
    if fmt not in ("text", "latex"):
        raise SmarthandError(f"`fmt` must be one of ['latex', 'text'], got {fmt!r}")
    d = derive_dynamics(n)
    title = f"{finger_name or f'{n}-link finger'}: M(q) q'' + C(q, q') + G(q) = tau"
    if fmt == "latex":
        names = {dq: rf"\dot{{q}}_{{{k + 1}}}" for k, dq in enumerate(d.dq)}

        def tex(expr: sp.Expr) -> str:
            return sp.latex(expr, symbol_names=names)

        lines = [f"% {title}", r"\begin{align}"]
        rows = [f"M_{{{i + 1}{j + 1}}} &= {tex(d.M[i, j])}" for i in range(n) for j in range(i, n)]
        rows += [f"C_{{{i + 1}}} &= {tex(d.C[i])}" for i in range(n)]
        rows += [f"G_{{{i + 1}}} &= {tex(d.G[i])}" for i in range(n)]
        lines.append(" \\\\\n".join(rows))
        lines.append(r"\end{align}")
        lines.append(r"% M is symmetric: M_{ji} = M_{ij}.")
        return "\n".join(lines)
    lines = [
        title,
        "",
        "Symbols: q_k joint angle [rad], dq_k rate [rad/s], L_k length [m], m_k mass [kg],",
        "I_k inertia about the centre of mass [kg m^2], r_k centre-of-mass distance from joint k [m],",
        "g gravity along -y [m/s^2].",
        "",
    ]
    lines += [f"M{i + 1}{j + 1} = {sp.sstr(d.M[i, j])}" for i in range(n) for j in range(i, n)]
    lines.append("(M is symmetric: Mji = Mij)")
    lines += [f"C{i + 1} = {sp.sstr(d.C[i])}" for i in range(n)]
    lines += [f"G{i + 1} = {sp.sstr(d.G[i])}" for i in range(n)]
    return "\n".join(lines)
