r"""Compiled equations of motion: scalar source generated from the Lagrangian, cached on disk.

`generate_dynamics_source` turns `derive_dynamics(n)` into plain scalar Python
(no NumPy, no SymPy at run time): common subexpressions eliminated with
`sympy.cse`, sines and cosines of joint-angle sums expanded into products of
:math:`\cos q_k, \sin q_k` so that a call costs ``2n`` trigonometric functions,
and printed by SymPy's Python code printer. `compiled_dynamics` writes that
source as a module into the on-disk cache, imports it and compiles it with
``numba.njit(cache=True)``, so that a second process pays neither the
derivation nor the compilation: it imports the module and loads Numba's
machine code from the same directory.

The cache (`smarthand._cache`)
------------------------------
A module is named ``smarthand_dyn_n<n>_<key>.py`` where
``key`` hashes everything that determines its text (`cache_key_parts`): ``n``,
the source of the derivation (`smarthand.dynamics.symbolic`) and of this
generator, `CODEGEN_VERSION`, and the SymPy and Numba versions. A change to
any of them names a new module, so stale machine code is never loaded. Each
module also records the SHA-256 of its generated body, checked on load: a
damaged file is regenerated. `clear_cache` removes everything.

Compiled callers (the simulation engine's kernels, the fast Riccati solver)
are cached the same way through `cached_module`: Numba can only cache a
function that reaches the dynamics as a module global, not as an argument or
a closure, and only a module in the cache directory keeps its machine code there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from smarthand import _limits
from smarthand._cache import (
    CACHE_PREFIX,
    CacheWarning,
    _sha256,
    cache_dir,
    cache_key,
    cached_module,
    clear_cache,
    on_clear,
)
from smarthand._validation import SmarthandError
from smarthand.models.finger import Finger

if TYPE_CHECKING:
    import sympy as sp

# SymPy (about 0.3 s to import) is imported only where code is generated: a run whose compiled code is cached
# never loads it.

__all__ = [
    "CODEGEN_VERSION",
    "CacheWarning",
    "CompiledDynamics",
    "cache_dir",
    "cache_key",
    "cache_key_parts",
    "cached_module",
    "clear_cache",
    "compiled_dynamics",
    "dynamics_parameters",
    "generate_dynamics_source",
]

#: Bump when the meaning of generated code changes without its text changing (e.g. how callers use it).
CODEGEN_VERSION = 1


def _numba():
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a core dependency
        raise ImportError("the compiled simulation engine needs Numba: pip install 'numba>=0.59'") from None
    return numba


# --- source generation ---------------------------------------------------------


def _expand_angle_sums(expr: sp.Expr, q: tuple, c: tuple, s: tuple) -> sp.Expr:
    """Rewrite cos/sin of sums of joint angles as polynomials in c_k = cos q_k, s_k = sin q_k."""
    import sympy as sp

    trig = {}
    for f in expr.atoms(sp.cos, sp.sin):
        trig[f] = sp.expand_trig(f)
    expr = expr.xreplace(trig)
    return expr.xreplace({**{sp.cos(qk): ck for qk, ck in zip(q, c)}, **{sp.sin(qk): sk for qk, sk in zip(q, s)}})


def _body(d, models: list[tuple[str, str, str, dict]]) -> list[str]:
    """Statements computing M and N of `d` for each model ``(p, M, N, symbol substitution)``, sharing what they can."""
    import sympy as sp
    from sympy.printing.pycode import PythonCodePrinter

    n = d.n
    c = sp.symbols(f"c1:{n + 1}", real=True)
    s = sp.symbols(f"s1:{n + 1}", real=True)
    upper = [(i, j) for i in range(n) for j in range(i, n)]
    base = [d.M[i, j] for i, j in upper] + [d.C[i] + d.G[i] for i in range(n)]
    base = [_expand_angle_sums(e, d.q, c, s) for e in base]
    exprs = [e.xreplace(sub) for *_, sub in models for e in base]
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"), optimizations="basic")
    printer = PythonCodePrinter({"fully_qualified_modules": False, "standard": "python3"})
    used = set().union(*(e.free_symbols for e in exprs))
    lines = []
    for k in range(n):
        if d.q[k] in used:
            lines.append(f"    {d.q[k]} = q[{k}]")
        if d.dq[k] in used:
            lines.append(f"    {d.dq[k]} = dq[{k}]")
        lines.append(f"    {c[k]} = cos(q[{k}])")
        lines.append(f"    {s[k]} = sin(q[{k}])")
    for p_name, _, _, sub in models:
        for k, sym in enumerate(d.parameters):
            if sub.get(sym, sym) in used:
                lines.append(f"    {sub.get(sym, sym)} = {p_name}[{k}]")
    lines += [f"    {sym} = {printer.doprint(expr)}" for sym, expr in replacements]
    per = len(base)
    for m, (_, M, N, _) in enumerate(models):
        out = reduced[m * per : (m + 1) * per]
        for (i, j), expr in zip(upper, out[: len(upper)]):
            lines.append(f"    {M}[{i}, {j}] = {printer.doprint(expr)}")
            if i != j:
                lines.append(f"    {M}[{j}, {i}] = {M}[{i}, {j}]")
        lines += [f"    {N}[{i}] = {printer.doprint(expr)}" for i, expr in enumerate(out[len(upper) :])]
    return lines


def generate_dynamics_source(n: int) -> str:
    r"""Scalar Python source of ``mass_matrix_and_bias(q, dq, p, M, N)`` for an ``n``-link finger.

    The generated function fills the preallocated ``M``, shape (n, n), with
    :math:`M(q)` [kg m^2] and ``N``, shape (n,), with
    :math:`N(q, \dot q) = C(q, \dot q) + G(q)` [N m] (eqs. 22-23), from
    ``q``, ``dq``, shape (n,) [rad, rad/s] and the parameters ``p``, shape
    (4n + 1,), in the order of `SymbolicDynamics.parameters`:
    ``L_1..L_n, m_1..m_n, I_1..I_n, r_1..r_n, g`` (see `dynamics_parameters`).
    The module also defines ``mass_matrix_and_bias_pair(q, dq, p, M, N, pp, Mp, Np)``,
    the same for two parameter vectors at once (a controller's model and an
    uncertain plant), sharing the trigonometric and state-only subexpressions.
    It uses only ``math.cos`` and ``math.sin``, so it runs as plain Python and
    compiles with Numba unchanged.

    Parameters
    ----------
    n : int
        Number of links, >= 1.

    Returns
    -------
    str
        The module text (without the cache header).
    """
    import sympy as sp

    from smarthand.dynamics.symbolic import derive_dynamics

    d = derive_dynamics(n)
    plant = {sym: sp.Symbol(f"{sym.name}_p", **sym.assumptions0) for sym in d.parameters}
    doc = f"q, dq : shape ({n},), rad and rad/s; p : shape ({4 * n + 1},), L_1..L_{n}, m, I, r, g (SI units)."
    lines = [
        f'"""Equations of motion of a planar {n}-link finger, generated by smarthand.dynamics.codegen."""',
        "",
        "from math import cos, sin",
        "",
        f"N_JOINTS = {n}",
        f"N_PARAMETERS = {4 * n + 1}",
        "",
        "",
        "def mass_matrix_and_bias(q, dq, p, M, N):",
        f'    """Fill M (shape ({n}, {n}), kg m^2) with M(q) and N (shape ({n},), N m) with C(q, dq) + G(q).',
        "",
        f"    {doc}",
        '    """',
        *_body(d, [("p", "M", "N", {})]),
        "",
        "",
        "def mass_matrix_and_bias_pair(q, dq, p, M, N, pp, Mp, Np):",
        '    """`mass_matrix_and_bias` for parameters p into M, N and for parameters pp into Mp, Np, at once.',
        "",
        f"    {doc}",
        '    """',
        *_body(d, [("p", "M", "N", {}), ("pp", "Mp", "Np", plant)]),
    ]
    return "\n".join(lines) + "\n"


def dynamics_parameters(finger: Finger, *, g: float) -> NDArray[np.float64]:
    """The parameter vector ``p`` of the generated dynamics.

    Parameters
    ----------
    finger : Finger
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    p : ndarray, shape (4n + 1,)
        Link lengths [m], masses [kg], inertias [kg m^2], centres of mass [m], then `g` [m/s^2].
    """
    return np.array([*finger.lengths, *finger.masses, *finger.inertias, *finger.com, float(g)], dtype=float)


# --- cache location and keys -------------------------------------------------------


def _source_text(name: str) -> str:
    # as `inspect.getsource(module)` gives it: the file's text with universal newlines
    return Path(__file__).with_name(name).read_text(encoding="utf-8")


@lru_cache(maxsize=1)
def _code_fingerprints() -> dict[str, str]:
    return {
        # the sources' text, read without importing them (the derivation imports SymPy)
        "derivation_sha256": _sha256(_source_text("symbolic.py")),
        "codegen_sha256": _sha256(_source_text("codegen.py")),
    }


def cache_key_parts(n: int) -> dict[str, object]:
    """Everything that determines the generated module of an ``n``-link finger, without deriving it.

    Parameters
    ----------
    n : int
        Number of links, in ``[1, 5]`` (`smarthand._limits.MAX_LINKS`).

    Returns
    -------
    dict
        ``n``, ``codegen_version``, ``derivation_sha256`` (source of
        `smarthand.dynamics.symbolic`), ``codegen_sha256`` (source of this
        module, which prints the code), ``sympy`` and ``numba`` versions.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SmarthandError(f"`n` must be a positive integer, got {n!r}")
    if n > _limits.MAX_LINKS:
        raise SmarthandError(f"`n` must be at most {_limits.MAX_LINKS} links (the limit MAX_LINKS), got {n}")
    return {
        "n": n,
        "codegen_version": CODEGEN_VERSION,
        **_code_fingerprints(),
        "sympy": metadata.version("sympy"),
        "numba": _numba().__version__,
    }


# --- the compiled dynamics -----------------------------------------------------------


@dataclass(frozen=True)
class CompiledDynamics:
    """The generated, Numba-compiled equations of motion of ``n``-link fingers.

    Attributes
    ----------
    n : int
        Number of links.
    mass_matrix_and_bias : numba dispatcher
        ``mass_matrix_and_bias(q, dq, p, M, N)``: fills ``M``, shape (n, n)
        [kg m^2] and ``N = C + G``, shape (n,) [N m]; callable from Python
        and from other compiled functions.
    py_func : callable
        The same function as plain Python.
    module_name : str
        Name of the generated module (a key of `sys.modules`).
    path : Path
        The generated file.
    key : str
        Cache key (see `cache_key_parts`).
    from_cache : bool
        Whether the module was found in the cache rather than generated.
    """

    n: int
    mass_matrix_and_bias: Callable
    py_func: Callable
    module_name: str
    path: Path
    key: str
    from_cache: bool

    def __call__(self, finger: Finger, q, dq, *, g: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:math:`M(q)`, shape (n, n) [kg m^2] and :math:`N(q, \\dot q)`, shape (n,) [N m], for `finger`."""
        if finger.n_joints != self.n:
            raise SmarthandError(f"`finger` must have {self.n} joints for these dynamics, got {finger.n_joints}")
        M = np.empty((self.n, self.n))
        N = np.empty(self.n)
        self.mass_matrix_and_bias(
            np.asarray(q, dtype=float), np.asarray(dq, dtype=float), dynamics_parameters(finger, g=g), M, N
        )
        return M, N


@lru_cache(maxsize=16)
def compiled_dynamics(n: int) -> CompiledDynamics:
    """The compiled equations of motion of an ``n``-link finger, from the cache when possible.

    The first call in a fresh cache derives, generates and compiles (about
    a second); later calls, in this or any other process with the same cache
    directory, load both the module and Numba's machine code from disk.

    Parameters
    ----------
    n : int
        Number of links, >= 1.
    """
    parts = cache_key_parts(n)
    cm = cached_module(f"{CACHE_PREFIX}dyn_n{n}", parts, lambda: generate_dynamics_source(n))
    fn = _numba().njit(cache=True, error_model="numpy")(cm.module.mass_matrix_and_bias)
    return CompiledDynamics(
        n=n,
        mass_matrix_and_bias=fn,
        py_func=cm.module.mass_matrix_and_bias,
        module_name=cm.module.__name__,
        path=cm.path,
        key=cm.key,
        from_cache=cm.from_cache,
    )


on_clear(compiled_dynamics.cache_clear)
