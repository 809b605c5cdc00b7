"""The finger model: a planar serial chain of rigid links (constant data)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from smarthand import _limits
from smarthand._validation import SmarthandError

__all__ = ["CoupledJoints", "Finger", "checked_coupling", "independent_box"]


def _vector(values, name: str, n: int | None = None, *, each: str = "") -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise SmarthandError(f"`{name}` must be a sequence of numbers, got {values!r}") from None
    if n is not None and len(out) != n:
        raise SmarthandError(f"`{name}` must have {n} entries{each}, got {len(out)}")
    for i, v in enumerate(out):
        if not np.isfinite(v):
            raise SmarthandError(f"`{name}[{i}]` must be finite, got {v}")
    return out


def _check_links(values) -> None:
    # before anything is converted: a sequence of 100 000 links is refused by its length alone
    n = len(values) if hasattr(values, "__len__") else None
    if n is not None and n > _limits.MAX_LINKS:
        raise SmarthandError(
            f"`lengths` must have at most {_limits.MAX_LINKS} links (the limit MAX_LINKS: deriving the dynamics "
            f"of more takes minutes and gigabytes), got {n}"
        )


def checked_coupling(coupling, n: int) -> tuple[tuple[float, ...], ...]:
    r"""The coupling :math:`S` of :math:`q = S\theta` as rows of floats, checked; None: the identity.

    Parameters
    ----------
    coupling : array_like, shape (n, k), or None
    n : int
        Number of joints.

    Raises
    ------
    SmarthandError
        Unless `coupling` is a finite (n, k) matrix of full column rank with ``1 <= k <= n``.
    """
    if coupling is None:
        S = np.eye(n)
    else:
        try:
            S = np.array(coupling, dtype=float)
        except (TypeError, ValueError):
            raise SmarthandError(f"`coupling` must be an (n, k) matrix of numbers, got {coupling!r}") from None
        if S.ndim != 2 or S.shape[0] != n or not 1 <= S.shape[1] <= n:
            raise SmarthandError(f"`coupling` must have shape ({n}, k) with 1 <= k <= {n}, got {S.shape}")
        if not np.all(np.isfinite(S)) or np.linalg.matrix_rank(S) < S.shape[1]:
            raise SmarthandError("`coupling` must be finite with full column rank")
    return tuple(tuple(float(v) for v in row) for row in S)


def independent_box(S: NDArray[np.float64], limits: NDArray[np.float64]) -> NDArray[np.float64]:
    r"""Box of the independent coordinates :math:`\theta` of :math:`q = S\theta` implied by joint limits.

    Each joint driven by one independent coordinate alone (one nonzero entry in its row of :math:`S`) bounds
    that coordinate by its limits divided by the coefficient; a coordinate no such joint bounds is unbounded.

    Parameters
    ----------
    S : ndarray, shape (n, k)
        The coupling.
    limits : ndarray, shape (n, 2)
        Lower and upper joint limits [rad].

    Returns
    -------
    box : ndarray, shape (k, 2)
        [rad], ``-inf``/``inf`` where unbounded.
    """
    box = np.tile([-np.inf, np.inf], (S.shape[1], 1))
    for i, row in enumerate(S):
        nz = np.flatnonzero(row)
        if len(nz) == 1:
            j, s = nz[0], row[nz[0]]
            lo, hi = sorted((limits[i, 0] / s, limits[i, 1] / s))
            box[j] = (max(box[j, 0], lo), min(box[j, 1], hi))
    return box


class CoupledJoints:
    """What every chain of coupled, limited joints offers (`Finger`, `smarthand.models.SpatialFinger`).

    A subclass has ``coupling`` (rows of :math:`S`, shape (n, k)) and ``limits_array`` (shape (n, 2) [rad]).
    """

    coupling: tuple[tuple[float, ...], ...]
    limits_array: NDArray[np.float64]

    @property
    def n_independent(self) -> int:
        """Number of independent coordinates ``k`` of the coupling."""
        return len(self.coupling[0])

    @property
    def coupling_matrix(self) -> NDArray[np.float64]:
        """The coupling :math:`S`, shape (n, k), with :math:`q = S\\theta`."""
        return np.array(self.coupling)

    @property
    def independent_limits(self) -> NDArray[np.float64]:
        r"""Box of the independent coordinates :math:`\theta`, shape (k, 2) [rad].

        For each independent coordinate, the bounds implied by the joint
        limits of the joints driven by it alone (one nonzero entry per row of
        :math:`S`, as in every coupling the presets use). Joints outside these
        bounds are still checked by `within_limits`.
        """
        return independent_box(self.coupling_matrix, self.limits_array)

    def within_limits(self, q, *, tol: float = 1e-9) -> NDArray[np.bool_]:
        """Whether joint angles `q` are inside the limits (± `tol`).

        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint angles [rad].
        tol : float
            Slack allowed beyond each limit [rad].

        Returns
        -------
        inside : ndarray of bool, shape (...)
        """
        q = np.asarray(q, dtype=float)
        lim = self.limits_array
        return np.all((q >= lim[:, 0] - tol) & (q <= lim[:, 1] + tol), axis=-1)


@dataclass(frozen=True)
class Finger(CoupledJoints):
    r"""A planar finger: ``n`` revolute joints about parallel z axes.

    ::

              link 2         link n
        base o-------o-------o ... o  fingertip
          (x0, y0) q1      q2

    Joint ``k`` rotates link ``k`` relative to link ``k-1``; the absolute angle
    of link ``k`` is :math:`\phi_k = q_1 + \dots + q_k`, measured from the
    finger plane's x axis. Gravity acts along :math:`-y` of that plane.

    Parameters
    ----------
    name : str
        A label, e.g. ``"thumb"``.
    lengths : tuple of float, shape (n,)
        Link lengths :math:`L_k` [m], each > 0; ``1 <= n <= 5`` (`smarthand._limits.MAX_LINKS`).
    masses : tuple of float, shape (n,)
        Link masses :math:`m_k` [kg], each > 0.
    inertias : tuple of float, shape (n,)
        Moments of inertia about each link's centre of mass, axis z
        :math:`I_{zz,k}` [kg m^2], each > 0.
    com : tuple of float, shape (n,), optional
        Distance of each centre of mass from its proximal joint along the
        link [m], in ``[0, L_k]``. Default: mid-length.
    joint_limits : tuple of (float, float), shape (n, 2)
        Lower and upper bound of each joint angle [rad].
    base : tuple of float, shape (2,), optional
        Position of joint 1 in the hand frame [m]. Default ``(0, 0)``.
    coupling : tuple of tuple of float, shape (n, k), optional
        Linear coupling :math:`q = S\,\theta` from the ``k`` independent
        coordinates :math:`\theta` to the ``n`` joint angles. Default: the
        identity (no coupling). The paper's index finger uses
        ``((1, 0), (0, 1), (0, 0.7))``: :math:`q_3 = 0.7\,q_2`.
    """

    name: str
    lengths: tuple[float, ...]
    masses: tuple[float, ...]
    inertias: tuple[float, ...]
    joint_limits: tuple[tuple[float, float], ...]
    com: tuple[float, ...] | None = None
    base: tuple[float, float] = (0.0, 0.0)
    coupling: tuple[tuple[float, ...], ...] | None = field(default=None)

    def __post_init__(self) -> None:
        _check_links(self.lengths)
        lengths = _vector(self.lengths, "lengths")
        n = len(lengths)
        if n < 1:
            raise SmarthandError("`lengths` must have at least one link, got 0")
        set_ = object.__setattr__
        set_(self, "lengths", lengths)
        for attr in ("masses", "inertias"):
            set_(self, attr, _vector(getattr(self, attr), attr, n, each=" (one per link)"))
        for attr, unit in (("lengths", "m"), ("masses", "kg"), ("inertias", "kg m^2")):
            for i, v in enumerate(getattr(self, attr)):
                if v <= 0:
                    raise SmarthandError(f"`{attr}[{i}]` must be > 0 [{unit}], got {v}")
        com = (
            tuple(0.5 * L for L in lengths) if self.com is None else _vector(self.com, "com", n, each=" (one per link)")
        )
        for i, (c, L) in enumerate(zip(com, lengths)):
            if not 0.0 <= c <= L:
                raise SmarthandError(f"`com[{i}]` must lie in [0, lengths[{i}]] = [0, {L}] m, got {c}")
        set_(self, "com", com)
        set_(self, "base", _vector(self.base, "base", 2))
        try:
            pairs = list(self.joint_limits)
        except TypeError:
            raise SmarthandError(
                f"`joint_limits` must be a sequence of (lower, upper) pairs, got {self.joint_limits!r}"
            ) from None
        limits = tuple(tuple(_vector(pair, f"joint_limits[{i}]", 2)) for i, pair in enumerate(pairs))
        if len(limits) != n:
            raise SmarthandError(f"`joint_limits` must have {n} (lower, upper) pairs, got {len(limits)}")
        for i, (lo, hi) in enumerate(limits):
            if not lo < hi:
                raise SmarthandError(f"`joint_limits[{i}]` must have lower < upper, got ({lo}, {hi}) rad")
        set_(self, "joint_limits", limits)
        set_(self, "coupling", checked_coupling(self.coupling, n))

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return len(self.lengths)

    @property
    def limits_array(self) -> NDArray[np.float64]:
        """Joint limits as an array, shape (n, 2) [rad]."""
        return np.array(self.joint_limits)

    @property
    def reach(self) -> float:
        """Sum of link lengths [m]: no fingertip position is farther from the base."""
        return float(sum(self.lengths))
