"""The quintic Hermite interpolant of node values and their first two derivatives, in plain Python for Numba.

One implementation serves every compiled caller (the reference table of the
simulation engine, the gain schedule of the fast Riccati solver):
`compiled_hermite` copies its source into a generated module in the on-disk
cache (`smarthand._cache`), where it is compiled with
``numba.njit(cache=True)``, so that its machine code is kept in that one
directory. It also runs as plain Python (slowly).

A foundation module: it imports no stage of the package.
"""

import inspect
from functools import lru_cache

import numpy as np

from smarthand._cache import source_module

__all__ = ["compiled_hermite", "quintic_hermite"]


def quintic_hermite(t_nodes, V, dV, ddV, times, out):
    """The quintic Hermite interpolant of `V` and its derivatives at ascending `times`, into `out`.

    On each interval ``[t_k, t_{k+1}]`` of length ``h`` the quintic matching the
    node values ``V``, ``dV`` and ``ddV`` at both ends is converted once to
    monomial coefficients in ``u = (t - t_k) / h``, then evaluated by Horner's
    rule at the times inside it; at a node it is the node's own values, exactly.
    Outside the nodes the interpolant rests at its end values (derivatives zero).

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
    m = t_nodes.shape[0]
    w = V.shape[1]
    derivatives = out.shape[1] > 1
    c = np.empty((6, w))
    k = 0
    built = -1
    for i in range(times.shape[0]):
        t = times[i]
        inside = t_nodes[0] <= t <= t_nodes[m - 1]
        t = min(max(t, t_nodes[0]), t_nodes[m - 1])
        while k < m - 2 and t > t_nodes[k + 1]:
            k += 1
        while k > 0 and t < t_nodes[k]:
            k -= 1
        h = t_nodes[k + 1] - t_nodes[k]
        if built != k:
            for a in range(w):
                qa, va, aa = V[k, a], h * dV[k, a], h * h * ddV[k, a]
                qb, vb, ab = V[k + 1, a], h * dV[k + 1, a], h * h * ddV[k + 1, a]
                c[0, a] = qa
                c[1, a] = va
                c[2, a] = 0.5 * aa
                c[3, a] = 10.0 * (qb - qa) - 6.0 * va - 4.0 * vb - 1.5 * aa + 0.5 * ab
                c[4, a] = 15.0 * (qa - qb) + 8.0 * va + 7.0 * vb + 1.5 * aa - ab
                c[5, a] = 6.0 * (qb - qa) - 3.0 * (va + vb) - 0.5 * (aa - ab)
            built = k
        u = (t - t_nodes[k]) / h
        node = k if u == 0.0 else (k + 1 if u == 1.0 else -1)  # at a node: its own values, exactly
        for a in range(w):
            if node >= 0:
                out[i, 0, a] = V[node, a]
            else:
                out[i, 0, a] = c[0, a] + u * (c[1, a] + u * (c[2, a] + u * (c[3, a] + u * (c[4, a] + u * c[5, a]))))
            if derivatives:
                if inside and node >= 0:
                    out[i, 1, a] = dV[node, a]
                    out[i, 2, a] = ddV[node, a]
                elif inside:
                    d1 = c[1, a] + u * (2.0 * c[2, a] + u * (3.0 * c[3, a] + u * (4.0 * c[4, a] + u * 5.0 * c[5, a])))
                    d2 = 2.0 * c[2, a] + u * (6.0 * c[3, a] + u * (12.0 * c[4, a] + u * 20.0 * c[5, a]))
                    out[i, 1, a] = d1 / h
                    out[i, 2, a] = d2 / (h * h)
                else:
                    out[i, 1, a] = 0.0
                    out[i, 2, a] = 0.0


@lru_cache(maxsize=1)
def compiled_hermite():
    """`quintic_hermite` compiled by Numba, from the on-disk cache (the first call in a fresh cache compiles it)."""
    body = (
        "import numpy as np\nfrom numba import njit\n\n\n"
        + inspect.getsource(quintic_hermite)
        + '\n\nquintic_hermite = njit(cache=True, error_model="numpy")(quintic_hermite)\n'
    )
    return source_module("hermite", body).quintic_hermite
