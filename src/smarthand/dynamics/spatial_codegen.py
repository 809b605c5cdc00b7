r"""Straight-line source of a spatial chain's :math:`M(q)` and :math:`b(q, \dot q)`, for the compiled engine.

The engine's kernels (`smarthand.simulation.compiled`) call ``mass_matrix_and_bias(q, dq, p, M, N)`` with
the parameters of one finger in a flat vector ``p`` and no scratch memory (they are compiled without Numba's
reference counting, so the dynamics may not allocate). The planar fingers' version is generated from the
Lagrangian derivation (`smarthand.dynamics.codegen`); this module gives spatial chains theirs, from the
recursive algorithms of `smarthand.dynamics.spatial` (CRBA for M, RNEA at :math:`\ddot q = 0` for b).

The source is *traced*, not written twice: the very functions of ``spatial_kernels.py`` run once in plain
Python on symbolic scalars, which record every arithmetic operation as one line (products and sums with a
literal zero are folded). The result is the same arithmetic in the same order, unrolled over the ``n`` links,
with scalar temporaries only, so it matches the loop kernels to the last bits and needs no memory of its own.

The parameter vector ``p`` (`spatial_parameters`), shape (28n + 3,), packs a `SpatialModel` row by row:
rotations (9n), translations (3n), axes (3n), masses (n), first moments (3n), inertias about the link
origins (9n), then gravity in the finger's base frame (3) [SI units].
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata, resources
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand import _limits
from smarthand._cache import CACHE_PREFIX, _sha256, cached_module, on_clear
from smarthand._validation import SmarthandError, as_array
from smarthand.dynamics.spatial import spatial_model
from smarthand.models.spatial import SpatialFinger

__all__ = [
    "SPATIAL_CODEGEN_VERSION",
    "CompiledSpatialDynamics",
    "compiled_spatial_dynamics",
    "generate_spatial_dynamics_source",
    "n_spatial_parameters",
    "scaled_spatial_parameters",
    "spatial_parameter_blocks",
    "spatial_parameters",
]

#: Version of the generated text's layout; part of the cache key.
SPATIAL_CODEGEN_VERSION = 1

#: The blocks of ``p``, in order, with their sizes per joint.
_BLOCKS = (("rotations", 9), ("translations", 3), ("axes", 3), ("masses", 1), ("first_moments", 3), ("inertias", 9))


def n_spatial_parameters(n: int) -> int:
    """Length of the parameter vector of an ``n``-joint chain, ``28 n + 3``.

    Parameters
    ----------
    n : int
        Number of joints.
    """
    return sum(size for _, size in _BLOCKS) * n + 3


#: Each block's shape for n joints.
_SHAPES = {
    "rotations": (3, 3), "translations": (3,), "axes": (3,), "masses": (), "first_moments": (3,), "inertias": (3, 3)
}  # fmt: skip


def spatial_parameter_blocks(p: NDArray[np.float64], n: int) -> dict[str, NDArray[np.float64]]:
    """The blocks of a parameter vector (`spatial_parameters`) as views, by name, each of shape (n, ...).

    Parameters
    ----------
    p : ndarray, shape (28n + 3,)
    n : int
        Number of joints.

    Returns
    -------
    dict of str to ndarray
        ``rotations`` (n, 3, 3), ``translations`` (n, 3), ``axes`` (n, 3), ``masses`` (n,), ``first_moments``
        (n, 3), ``inertias`` (n, 3, 3), and ``gravity`` (3,).
    """
    blocks, start = {}, 0
    for name, size in _BLOCKS:
        blocks[name] = p[start : start + size * n].reshape((n, *_SHAPES[name]))
        start += size * n
    blocks["gravity"] = p[start : start + 3]
    return blocks


def spatial_parameters(finger: SpatialFinger, gravity: ArrayLike) -> NDArray[np.float64]:
    """The parameter vector ``p`` of the generated spatial dynamics.

    Parameters
    ----------
    finger : SpatialFinger
    gravity : array_like, shape (3,)
        Gravity in the finger's base frame [m/s^2].

    Returns
    -------
    p : ndarray, shape (28n + 3,)
        The finger's `SpatialModel` arrays, flattened in the order of the module docstring, then `gravity`.
    """
    model = spatial_model(finger)
    g = as_array(gravity, "gravity", (3,))
    return np.concatenate([np.ravel(getattr(model, name)) for name, _ in _BLOCKS] + [g])


def scaled_spatial_parameters(finger: SpatialFinger, gravity: ArrayLike, factors: ArrayLike) -> NDArray[np.float64]:
    """Parameter vectors of plants whose links are scaled: each link's length, mass, inertia, centre of mass.

    Factor ``[i, 0, k]`` scales link k's length: the origin of joint k + 1 in link k's frame (the first joint's
    origin places the chain on its base and is kept, like a planar finger's base); ``[i, 1, k]`` its mass,
    ``[i, 2, k]`` its inertia tensor about the centre of mass, ``[i, 3, k]`` the centre of mass's position in the
    link frame. The inertia about the link origin and the first moment follow (parallel axes).

    Parameters
    ----------
    finger : SpatialFinger
        The nominal chain.
    gravity : array_like, shape (3,)
        Gravity in the finger's base frame [m/s^2].
    factors : array_like, shape (m, 4, n)
        Per plant, parameter (length, mass, inertia, com) and link.

    Returns
    -------
    p : ndarray, shape (m, 28n + 3)
        One row per plant, the layout of `spatial_parameters`.
    """
    n = finger.n_joints
    f = as_array(factors, "factors")
    if f.ndim != 3 or f.shape[1:] != (4, n):
        raise SmarthandError(f"`factors` must have shape (m, 4, {n}), got {f.shape}")
    model = spatial_model(finger)
    m = np.array([lk.mass for lk in finger.links]) * f[:, 1]  # (m, n)
    c = np.array([lk.com for lk in finger.links])[None] * f[:, 3, :, None]  # (m, n, 3)
    Ic = np.array([lk.inertia for lk in finger.links])[None] * f[:, 2, :, None, None]
    shift = np.einsum("pk,pki->pki", m, c)
    inertia = Ic + m[..., None, None] * (
        np.einsum("pki,pki->pk", c, c)[..., None, None] * np.eye(3) - c[..., :, None] * c[..., None, :]
    )
    translations = np.broadcast_to(model.translations, (len(f), n, 3)).copy()
    translations[:, 1:] *= f[:, 0, :-1, None]
    blocks = {
        "rotations": np.broadcast_to(model.rotations, (len(f), n, 3, 3)),
        "translations": translations,
        "axes": np.broadcast_to(model.axes, (len(f), n, 3)),
        "masses": m,
        "first_moments": shift,
        "inertias": inertia,
    }
    g = np.broadcast_to(as_array(gravity, "gravity", (3,)), (len(f), 3))
    return np.concatenate([blocks[name].reshape(len(f), -1) for name, _ in _BLOCKS] + [g], axis=1)


# --- the tracer --------------------------------------------------------------------------------------------


class _Trace:
    """The lines recorded so far; temporaries are named ``t<k>_<tag>``."""

    def __init__(self, tag: str) -> None:
        self.tag = tag
        self.lines: list[str] = []

    def emit(self, expr: str) -> _Var:
        name = f"t{len(self.lines)}_{self.tag}"
        self.lines.append(f"    {name} = {expr}")
        return _Var(self, name)


def _name(x) -> str:
    return x.name if isinstance(x, _Var) else repr(float(x))


class _Var:
    """A symbolic float: arithmetic on it records a line in its trace."""

    __slots__ = ("name", "trace")

    def __init__(self, trace: _Trace, name: str) -> None:
        self.trace, self.name = trace, name

    def _op(self, op: str, a, b):
        return self.trace.emit(f"{_name(a)} {op} {_name(b)}")

    def __add__(self, other):
        return self if _is_zero(other) else self._op("+", self, other)

    def __radd__(self, other):
        return self if _is_zero(other) else self._op("+", other, self)

    def __sub__(self, other):
        return self if _is_zero(other) else self._op("-", self, other)

    def __rsub__(self, other):
        return -self if _is_zero(other) else self._op("-", other, self)

    def __mul__(self, other):
        return 0.0 if _is_zero(other) else self._op("*", self, other)

    __rmul__ = __mul__  # x * y and y * x are the same floating-point product

    def __neg__(self):
        return self.trace.emit(f"-{self.name}")

    def sin(self):
        return self.trace.emit(f"sin({self.name})")

    def cos(self):
        return self.trace.emit(f"cos({self.name})")


def _is_zero(x) -> bool:
    return not isinstance(x, _Var) and float(x) == 0.0


def _objects(shape) -> NDArray[np.object_]:
    out = np.empty(shape, dtype=object)
    out.fill(0.0)
    return out


#: What the traced kernels see as ``np``: object arrays, and sin/cos that record.
_NUMPY = SimpleNamespace(
    empty=_objects, zeros=_objects, sin=lambda x: x.sin(), cos=lambda x: x.cos()
)  # fmt: skip


def _kernel_namespace() -> dict:
    text = resources.files("smarthand.dynamics").joinpath("spatial_kernels.py").read_text(encoding="utf-8")
    namespace: dict = {}
    exec(compile(text, "spatial_kernels.py", "exec"), namespace)  # noqa: S102 - the package's own file
    namespace["np"] = _NUMPY
    return namespace


def _leaves(trace: _Trace, prefix: str, start: int, shape: tuple[int, ...]) -> NDArray[np.object_]:
    size = int(np.prod(shape))
    flat = np.array([_Var(trace, f"{prefix}[{start + i}]") for i in range(size)], dtype=object)
    return flat.reshape(shape)


def _traced_body(n: int, p: str, M: str, N: str) -> list[str]:
    """The lines of M(q), b(q, dq) for parameters named `p` into arrays named `M`, `N`."""
    trace = _Trace(p)
    arrays, start = [], 0
    for name, size in _BLOCKS:
        arrays.append(_leaves(trace, p, start, (n, *_SHAPES[name])))
        start += size * n
    gravity = _leaves(trace, p, start, (3,))
    q, dq = _leaves(trace, "q", 0, (n,)), _leaves(trace, "dq", 0, (n,))
    Mo, bo = _objects((n, n)), _objects(n)
    _kernel_namespace()["mass_matrix_and_bias_kernel"](*arrays, q, dq, gravity, Mo, bo)
    lines = list(trace.lines)
    lines += [f"    {M}[{i}, {j}] = {_name(Mo[i, j])}" for i in range(n) for j in range(n)]
    lines += [f"    {N}[{i}] = {_name(bo[i])}" for i in range(n)]
    return lines


def generate_spatial_dynamics_source(n: int) -> str:
    r"""Scalar Python source of ``mass_matrix_and_bias(q, dq, p, M, N)`` (and ``_pair``) for ``n``-joint chains.

    Fills ``M``, shape (n, n), with :math:`M(q)` [kg m^2] and ``N``, shape (n,), with
    :math:`b(q, \dot q) = C(q, \dot q)\dot q + G(q)` [N m], from ``q``, ``dq``, shape (n,), and ``p``, shape
    (28n + 3,) (`spatial_parameters`). ``mass_matrix_and_bias_pair(q, dq, p, M, N, pp, Mp, Np)`` does the same
    for two parameter vectors (a controller's model and a plant). Only ``math.sin`` and ``math.cos`` are used,
    so the text runs as plain Python and compiles with Numba unchanged.

    Parameters
    ----------
    n : int
        Number of joints, in ``[1, MAX_LINKS]``.

    Returns
    -------
    str
        The module text.
    """
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= _limits.MAX_LINKS:
        raise SmarthandError(f"`n` must be an integer in [1, {_limits.MAX_LINKS}] (the limit MAX_LINKS), got {n!r}")
    doc = f"q, dq : shape ({n},), rad and rad/s; p : shape ({n_spatial_parameters(n)},), see spatial_parameters."
    lines = [
        f'"""Equations of motion of a spatial {n}-joint chain, traced by smarthand.dynamics.spatial_codegen."""',
        "",
        "from math import cos, sin",
        "",
        f"N_JOINTS = {n}",
        f"N_PARAMETERS = {n_spatial_parameters(n)}",
        "",
        "",
        "def mass_matrix_and_bias(q, dq, p, M, N):",
        f'    """Fill M (shape ({n}, {n}), kg m^2) with M(q) and N (shape ({n},), N m) with C(q, dq) dq + G(q).',
        "",
        f"    {doc}",
        '    """',
        *_traced_body(n, "p", "M", "N"),
        "",
        "",
        "def mass_matrix_and_bias_pair(q, dq, p, M, N, pp, Mp, Np):",
        '    """`mass_matrix_and_bias` for parameters p into M, N and for parameters pp into Mp, Np."""',
        *_traced_body(n, "p", "M", "N"),
        *_traced_body(n, "pp", "Mp", "Np"),
    ]
    return "\n".join(lines) + "\n"


# --- the compiled dynamics ------------------------------------------------------------------------------


@dataclass(frozen=True)
class CompiledSpatialDynamics:
    """The traced, Numba-compiled :math:`M`, :math:`b` of ``n``-joint spatial chains (from the cache).

    Attributes
    ----------
    n : int
        Number of joints.
    mass_matrix_and_bias : numba dispatcher
        ``mass_matrix_and_bias(q, dq, p, M, N)``, see `generate_spatial_dynamics_source`.
    py_func : callable
        The same function as plain Python.
    module_name : str
        Name of the generated module (a key of `sys.modules`).
    path : Path
        The generated file.
    key : str
        Cache key.
    """

    n: int
    mass_matrix_and_bias: object
    py_func: object
    module_name: str
    path: Path
    key: str


def _cache_parts(n: int) -> dict[str, object]:
    import numba

    text = resources.files("smarthand.dynamics")
    return {
        "n": n,
        "version": SPATIAL_CODEGEN_VERSION,
        "kernels_sha256": _sha256(text.joinpath("spatial_kernels.py").read_text(encoding="utf-8")),
        "codegen_sha256": _sha256(Path(__file__).read_text(encoding="utf-8")),
        "numba": numba.__version__,
        "numpy": metadata.version("numpy"),
    }


@lru_cache(maxsize=16)
def compiled_spatial_dynamics(n: int) -> CompiledSpatialDynamics:
    """The compiled spatial dynamics of ``n``-joint chains; a fresh cache traces and compiles them once.

    Parameters
    ----------
    n : int
        Number of joints, in ``[1, MAX_LINKS]``.
    """
    import numba

    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= _limits.MAX_LINKS:
        generate_spatial_dynamics_source(n)  # refuses n with the one message
    cm = cached_module(f"{CACHE_PREFIX}spatial_dyn_n{n}", _cache_parts(n), lambda: generate_spatial_dynamics_source(n))
    fn = numba.njit(cache=True, error_model="numpy")(cm.module.mass_matrix_and_bias)
    return CompiledSpatialDynamics(
        n=n,
        mass_matrix_and_bias=fn,
        py_func=cm.module.mass_matrix_and_bias,
        module_name=cm.module.__name__,
        path=cm.path,
        key=cm.key,
    )


on_clear(compiled_spatial_dynamics.cache_clear)
