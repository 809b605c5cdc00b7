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

The cache
---------
Directory: ``$SMARTHAND_CACHE_DIR``, else ``$XDG_CACHE_HOME/smarthand``, else
``~/.cache/smarthand``; if it cannot be written, a per-user temporary
directory is used instead, with a `CacheWarning` (the cache never makes a
computation fail). A module is named ``smarthand_dyn_n<n>_<key>.py`` where
``key`` hashes everything that determines its text (`cache_key_parts`): ``n``,
the source of the derivation (`smarthand.dynamics.symbolic`) and of this
generator, `CODEGEN_VERSION`, and the SymPy and Numba versions. A change to
any of them names a new module, so stale machine code is never loaded. Each
module also records the SHA-256 of its generated body, checked on load: a
damaged file is regenerated. `clear_cache` removes everything.

Compiled callers (the simulation engine's kernels) are cached the same way
through `cached_module`: Numba can only cache a function that reaches the
dynamics as a module global, not as an argument or a closure.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import json
import os
import shutil
import sys
import tempfile
import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from types import ModuleType

import numpy as np
import sympy as sp
from numpy.typing import NDArray
from sympy.printing.pycode import PythonCodePrinter

from smarthand._validation import SmarthandError
from smarthand.dynamics import symbolic
from smarthand.dynamics.symbolic import derive_dynamics
from smarthand.models.finger import Finger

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

#: File-name prefix of everything smarthand writes into the cache directory.
CACHE_PREFIX = "smarthand_"

_BODY_MARKER = "# --- generated body ---\n"
_lock = threading.Lock()
_fallback_dir: Path | None = None


class CacheWarning(UserWarning):
    """The on-disk cache could not be used as configured; a fallback was taken."""


def _numba():
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a core dependency
        raise ImportError("the compiled simulation engine needs Numba: pip install 'numba>=0.59'") from None
    return numba


# --- source generation ---------------------------------------------------------


def _expand_angle_sums(expr: sp.Expr, q: tuple, c: tuple, s: tuple) -> sp.Expr:
    """Rewrite cos/sin of sums of joint angles as polynomials in c_k = cos q_k, s_k = sin q_k."""
    trig = {}
    for f in expr.atoms(sp.cos, sp.sin):
        trig[f] = sp.expand_trig(f)
    expr = expr.xreplace(trig)
    return expr.xreplace({**{sp.cos(qk): ck for qk, ck in zip(q, c)}, **{sp.sin(qk): sk for qk, sk in zip(q, s)}})


def _body(d, models: list[tuple[str, str, str, dict]]) -> list[str]:
    """Statements computing M and N of `d` for each model ``(p, M, N, symbol substitution)``, sharing what they can."""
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
    """The parameter vector ``p``, shape (4n + 1,), of the generated dynamics: L, m, I, r [SI], g [m/s^2]."""
    return np.array([*finger.lengths, *finger.masses, *finger.inertias, *finger.com, float(g)], dtype=float)


# --- cache location and keys -------------------------------------------------------


def _default_cache_dir() -> Path:
    env = os.environ.get("SMARTHAND_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "smarthand"


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=directory, prefix=".probe-"):
            pass
    except OSError:
        return False
    return True


def _temporary_cache_dir() -> Path:
    global _fallback_dir
    if _fallback_dir is None or not _writable(_fallback_dir):
        uid = os.getuid() if hasattr(os, "getuid") else "user"
        candidate = Path(tempfile.gettempdir()) / f"smarthand-cache-{uid}"
        try:
            candidate.mkdir(mode=0o700, exist_ok=True)
            owned = not hasattr(os, "getuid") or candidate.stat().st_uid == os.getuid()
        except OSError:
            owned = False
        _fallback_dir = candidate if owned and _writable(candidate) else Path(tempfile.mkdtemp(prefix="smarthand-"))
    return _fallback_dir


def cache_dir(*, create: bool = True) -> Path:
    """The directory of the on-disk cache (see the module docstring for how it is chosen).

    Parameters
    ----------
    create : bool
        Create it, and fall back to a per-user temporary directory with a
        `CacheWarning` if it cannot be written. With ``False``, return the
        configured path as is.
    """
    directory = _default_cache_dir()
    if not create or _writable(directory):
        return directory
    fallback = _temporary_cache_dir()
    warnings.warn(
        f"smarthand cache directory {str(directory)!r} is not writable; using {str(fallback)!r} instead "
        "(set SMARTHAND_CACHE_DIR to choose another)",
        CacheWarning,
        stacklevel=2,
    )
    return fallback


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@lru_cache(maxsize=1)
def _code_fingerprints() -> dict[str, str]:
    return {
        "derivation_sha256": _sha256(inspect.getsource(symbolic)),
        "codegen_sha256": _sha256(inspect.getsource(sys.modules[__name__])),
    }


def cache_key_parts(n: int) -> dict[str, object]:
    """Everything that determines the generated module of an ``n``-link finger, without deriving it.

    Returns
    -------
    dict
        ``n``, ``codegen_version``, ``derivation_sha256`` (source of
        `smarthand.dynamics.symbolic`), ``codegen_sha256`` (source of this
        module, which prints the code), ``sympy`` and ``numba`` versions.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SmarthandError(f"`n` must be a positive integer, got {n!r}")
    return {
        "n": n,
        "codegen_version": CODEGEN_VERSION,
        **_code_fingerprints(),
        "sympy": sp.__version__,
        "numba": _numba().__version__,
    }


def cache_key(parts: dict[str, object]) -> str:
    """A 20-hex-digit key hashing `parts` (a JSON-serialisable mapping, order-independent)."""
    return _sha256(json.dumps(parts, sort_keys=True, default=str))[:20]


# --- writing and importing cached modules ------------------------------------------


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _wrap(body: str, key: str, parts: dict[str, object]) -> str:
    header = (
        "# Generated by smarthand; do not edit. Delete with smarthand.dynamics.codegen.clear_cache().\n"
        f"# key {key}: {json.dumps(parts, sort_keys=True, default=str)}\n"
        f"# body sha256 {_sha256(body)}\n"
    )
    return header + _BODY_MARKER + body


def _intact(path: Path) -> bool:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return False
    head, sep, body = text.partition(_BODY_MARKER)
    return bool(sep) and f"# body sha256 {_sha256(body)}\n" in head


def _import_file(name: str, path: Path) -> ModuleType:
    if name in sys.modules and getattr(sys.modules[name], "__file__", None) == str(path):
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


@dataclass(frozen=True)
class CachedModule:
    """A generated module imported from the cache.

    Attributes
    ----------
    module : module
    path : Path
        Its file.
    key : str
        The hash in its name.
    from_cache : bool
        Whether the file was already there (nothing was generated).
    """

    module: ModuleType
    path: Path
    key: str
    from_cache: bool


def cached_module(prefix: str, parts: dict[str, object], make_body: Callable[[], str]) -> CachedModule:
    """Import the module ``<prefix>_<cache_key(parts)>`` from the cache, generating it first if absent.

    Parameters
    ----------
    prefix : str
        Module-name prefix, a Python identifier, e.g. ``"smarthand_dyn_n3"``.
    parts : dict
        Everything the body depends on (hashed into the name).
    make_body : callable
        ``make_body() -> str``, the module text; called only on a cache miss.
    """
    if not prefix.isidentifier() or not prefix.startswith(CACHE_PREFIX):
        raise SmarthandError(f"`prefix` must be an identifier starting with {CACHE_PREFIX!r}, got {prefix!r}")
    key = cache_key(parts)
    name = f"{prefix}_{key}"
    with _lock:
        directory = cache_dir()
        path = directory / f"{name}.py"
        hit = path.exists() and _intact(path)
        if not hit:
            try:
                _atomic_write(path, _wrap(make_body(), key, parts))
            except OSError as exc:
                fallback = _temporary_cache_dir()
                warnings.warn(
                    f"cannot write {str(path)!r} ({exc.strerror}); using {str(fallback)!r}", CacheWarning, stacklevel=2
                )
                path = fallback / f"{name}.py"
                _atomic_write(path, _wrap(make_body(), key, parts))
        return CachedModule(module=_import_file(name, path), path=path, key=key, from_cache=hit)


def _machine_code_dirs(directory: Path) -> list[Path]:
    """Where Numba keeps the machine code of modules in `directory`: next to them, or under NUMBA_CACHE_DIR."""
    dirs = [directory / "__pycache__"]
    numba_dir = os.environ.get("NUMBA_CACHE_DIR")
    if numba_dir:
        dirs += [Path(root) for root, _, _ in os.walk(Path(numba_dir).expanduser())]
    return [d for d in dirs if d.is_dir()]


def clear_cache(*, directory: str | Path | None = None) -> int:
    """Delete every smarthand module and its Numba machine code from the cache.

    Parameters
    ----------
    directory : path, optional
        Default: `cache_dir` (without creating it). Machine code is removed
        from its ``__pycache__`` and, when ``NUMBA_CACHE_DIR`` is set, from there.

    Returns
    -------
    int
        Number of files removed.
    """
    directory = cache_dir(create=False) if directory is None else Path(directory)
    removed = 0
    if directory.is_dir():
        for entry in directory.iterdir():
            if entry.name.startswith(CACHE_PREFIX) and entry.is_file():
                entry.unlink(missing_ok=True)
                removed += 1
    for sub in _machine_code_dirs(directory):
        for entry in sub.iterdir():
            if entry.name.startswith(CACHE_PREFIX) and entry.is_file():
                entry.unlink(missing_ok=True)
                removed += 1
    pycache = directory / "__pycache__"
    if pycache.is_dir() and not any(pycache.iterdir()):
        shutil.rmtree(pycache, ignore_errors=True)
    compiled_dynamics.cache_clear()
    return removed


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
