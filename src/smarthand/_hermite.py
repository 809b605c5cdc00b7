"""The quintic Hermite interpolant of node values and their first two derivatives, in plain Python for Numba.

One implementation serves every compiled caller (the desired motion and the
gain schedule of the simulation engine, evaluated at every stage inside its
loop; the fast Riccati solver's dense output): `compiled_hermite` copies its
source (`hermite_source`) into a generated module in the on-disk cache
(`smarthand._cache`), where it is compiled with ``numba.njit(cache=True)``, so
that its machine code is kept in that one directory; the engine's kernel
module copies it likewise. It also runs as plain Python (slowly).

A foundation module: it imports no stage of the package.
"""

import inspect
from functools import lru_cache

import numpy as np

from smarthand._cache import source_module

__all__ = ["compiled_hermite", "hermite_at", "hermite_points", "hermite_source", "quintic_hermite"]


def hermite_at(t_nodes, V, dV, ddV, t, k, c, out, i, w):
    """The quintic Hermite interpolant of `V` and its derivatives at one time `t`, into ``out[i]``.

    On each interval ``[t_k, t_{k+1}]`` of length ``h`` the quintic matching the
    node values ``V``, ``dV`` and ``ddV`` at both ends is converted once to
    monomial coefficients in ``u = (t - t_k) / h`` (into `c`, kept for the next
    call in the same interval), then evaluated by Horner's rule; at a node it is
    the node's own values, exactly. Outside the nodes the interpolant rests at
    its end values (derivatives zero).

    Parameters
    ----------
    t_nodes : ndarray, shape (m,)
        Node times, increasing, ``m >= 2``.
    V, dV, ddV : ndarray, shape (m, w)
        Values at the nodes and their first and second time derivatives.
    t : float
        The time.
    k : int
        The interval whose coefficients `c` holds (-1: none yet); the search for `t`'s interval starts there.
    c : ndarray, shape (6, w)
        The monomial coefficients of interval `k`; rebuilt if `t` lies in another one.
    out : ndarray, shape (s, d, w)
        ``out[i]`` is filled with the value (``d = 1``), or the value and its first and second derivatives
        (``d = 3``).
    i : int
        The row of `out` to fill.
    w : int
        Entries per node, ``V.shape[1]``: given, so that where the caller's is a compile-time constant (the
        engine's, from its number of joints) the loops over them have fixed trip counts once inlined.

    Returns
    -------
    int
        The interval of `t`, whose coefficients `c` now holds.
    """
    m = t_nodes.shape[0]
    inside = t_nodes[0] <= t <= t_nodes[m - 1]
    t = min(max(t, t_nodes[0]), t_nodes[m - 1])
    j = max(k, 0)
    while j < m - 2 and t > t_nodes[j + 1]:
        j += 1
    while j > 0 and t < t_nodes[j]:
        j -= 1
    h = t_nodes[j + 1] - t_nodes[j]
    if j != k:
        for a in range(w):
            qa, va, aa = V[j, a], h * dV[j, a], h * h * ddV[j, a]
            qb, vb, ab = V[j + 1, a], h * dV[j + 1, a], h * h * ddV[j + 1, a]
            c[0, a] = qa
            c[1, a] = va
            c[2, a] = 0.5 * aa
            c[3, a] = 10.0 * (qb - qa) - 6.0 * va - 4.0 * vb - 1.5 * aa + 0.5 * ab
            c[4, a] = 15.0 * (qa - qb) + 8.0 * va + 7.0 * vb + 1.5 * aa - ab
            c[5, a] = 6.0 * (qb - qa) - 3.0 * (va + vb) - 0.5 * (aa - ab)
    u = (t - t_nodes[j]) / h
    for a in range(w):
        out[i, 0, a] = c[0, a] + u * (c[1, a] + u * (c[2, a] + u * (c[3, a] + u * (c[4, a] + u * c[5, a]))))
    derivatives = out.shape[1] > 1
    if derivatives and inside:
        for a in range(w):
            d1 = c[1, a] + u * (2.0 * c[2, a] + u * (3.0 * c[3, a] + u * (4.0 * c[4, a] + u * 5.0 * c[5, a])))
            d2 = 2.0 * c[2, a] + u * (6.0 * c[3, a] + u * (12.0 * c[4, a] + u * 20.0 * c[5, a]))
            out[i, 1, a] = d1 / h
            out[i, 2, a] = d2 / (h * h)
    elif derivatives:
        for a in range(w):
            out[i, 1, a] = 0.0
            out[i, 2, a] = 0.0
    if u == 0.0 or u == 1.0:  # at a node: its own values, exactly (a separate, rarely taken branch: a fast loop)
        node = j if u == 0.0 else j + 1
        for a in range(w):
            out[i, 0, a] = V[node, a]
        if derivatives and inside:
            for a in range(w):
                out[i, 1, a] = dV[node, a]
                out[i, 2, a] = ddV[node, a]
    return j


def hermite_points(t_nodes, V, dV, ddV, times, out, c):
    """`quintic_hermite` on the coefficient scratch `c`, shape (6, w): the loop over `times` (`hermite_at`)."""
    k = -1
    for i in range(times.shape[0]):
        k = hermite_at(t_nodes, V, dV, ddV, times[i], k, c, out, i, V.shape[1])


def quintic_hermite(t_nodes, V, dV, ddV, times, out):
    """The quintic Hermite interpolant of `V` and its derivatives at ascending `times`, into `out` (`hermite_at`).

    Parameters
    ----------
    t_nodes : ndarray, shape (m,)
        Node times, increasing, ``m >= 2``.
    V, dV, ddV : ndarray, shape (m, w)
        Values at the nodes and their first and second time derivatives.
    times : ndarray, shape (k,)
        Evaluation times, ascending (descending runs are handled, more slowly).
    out : ndarray, shape (k, d, w)
        Filled with the value (``d = 1``), or the value and its first and second derivatives (``d = 3``).
    """
    hermite_points(t_nodes, V, dV, ddV, times, out, np.empty((6, V.shape[1])))


def hermite_source(jit: str) -> str:
    """The source of `hermite_at` followed by its rebinding as ``jit(hermite_at)``, for a generated module.

    That module compiles it with its own Numba options; it must import ``numpy as np`` and whatever `jit`
    names.

    Parameters
    ----------
    jit : str
        The decorator's expression, e.g. ``'njit(cache=True, inline="always")'``.
    """
    return f"\n\n{inspect.getsource(hermite_at)}\nhermite_at = {jit}(hermite_at)\n"


@lru_cache(maxsize=1)
def compiled_hermite():
    """`quintic_hermite` compiled by Numba, from the on-disk cache (the first call in a fresh cache compiles it).

    `hermite_at` and `hermite_points` are compiled without reference counting (``_nrt=False``): with it, the
    arrays passed at every point cost atomic reference-count updates, several times the interpolation itself.
    """
    jit = 'njit(cache=True, error_model="numpy"'
    return source_module(
        "hermite",
        "import numpy as np\nfrom numba import njit\n"
        + hermite_source(jit + ', _nrt=False, inline="always")')
        + f"\n\n{inspect.getsource(hermite_points)}\nhermite_points = {jit}, _nrt=False)(hermite_points)\n"
        + f"\n\n{inspect.getsource(quintic_hermite)}\nquintic_hermite = {jit})(quintic_hermite)\n",
    ).quintic_hermite
