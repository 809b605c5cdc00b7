r"""Hand presets: a `Hand` with each finger's postures and controller settings (constant data, TOML-backed).

Three presets (`HAND_PRESETS`, described with every source in ``docs/hand.md``):

``"paper"``
    The paper's thumb and index (Table 1) as spatial fingers (`SpatialFinger.from_planar`), both mounted with the
    identity on a hand in the ``"paper"`` orientation, so that each finger's gravity is :math:`(0, -g, 0)` in its
    plane and its numbers are the planar ones. Open and closed postures: the joint angles at Table 1's path start
    and end.
``"five-finger"`` (``data/five_finger.toml``)
    The 14 joints of Chen, Naidu, Perez-Gracia and Schoen (IEEE CDC 2009): the paper's thumb and index, and
    middle, ring and little fingers scaled from the index by anthropometric segment-length ratios, each flexing in
    its own plane on the palm.
``"anatomical"`` (``data/anatomical.toml``)
    Twenty joints in 3D: per finger MCP abduction, MCP flexion, PIP and a DIP coupled to the PIP; the thumb's
    CMC abduction and flexion, MCP and IP.

A TOML preset scales each segment from a *reference link* of the paper (Table 1, read from ``paper.toml``) with
the ratio :math:`\rho` of two anthropometric coefficients (``[anthropometry]``, ``segments`` over
``scaled_from``):

.. math:: L = \rho L_\mathrm{ref}, \quad c = \rho c_\mathrm{ref}, \quad m = \rho^e m_\mathrm{ref}, \quad
          I = \rho^{e + 2} I_\mathrm{ref}

(``[scaling] mass_exponent`` :math:`= e`). Postures are given in the TOML as the independent coordinates
:math:`\theta` [deg] and stored as joint angles :math:`q = S\theta` [rad]. Every validation error is a
`ScenarioError` whose line starts with the TOML key (``fingers.middle.open_deg: ...``).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.models.finger import Finger
from smarthand.models.scenario import PIDGains, Scenario, ScenarioError
from smarthand.models.scenario_validation import scenario_from_dict
from smarthand.models.spatial import (
    ORIENTATIONS,
    PLANAR_AXIAL_FRACTION,
    STANDARD_GRAVITY,
    Hand,
    Mount,
    Palm,
    SpatialFinger,
    SpatialJoint,
    SpatialLink,
)

__all__ = [
    "HAND_PRESETS",
    "FingerPreset",
    "HandPreset",
    "hand_preset_from_dict",
    "load_hand_preset",
    "scenario_hand",
]

#: The hand presets `load_hand_preset` knows.
HAND_PRESETS = ("paper", "five-finger", "anatomical")

#: The packaged TOML file (``models/data/<file>.toml``) of each TOML-backed preset.
_FILES = {"five-finger": "five_finger", "anatomical": "anatomical"}

#: Slack of the posture checks [rad] and relative slack of the symmetry, definiteness and coupling checks.
_TOL = 1e-12

Rows = tuple[tuple[float, ...], ...]


def _rows(values) -> Rows:
    return tuple(tuple(float(v) for v in row) for row in np.asarray(values, dtype=float))


def _floats(values) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


@dataclass(frozen=True)
class FingerPreset:
    """One finger's motion and controller settings in a hand preset.

    Attributes
    ----------
    name : str
        The finger's name in the hand.
    initial : tuple of float, shape (n,)
        Joint angles at the start of a run [rad].
    open, closed : tuple of float, shape (n,)
        Joint angles of the open and the closed posture [rad]: the fingertip's cubic path (eqs. 1-7) runs from the
        open posture's fingertip to the closed one's.
    pid : PIDGains
        Diagonal PID gains of the feedback-linearized loop [1/s^2, 1/s^3, 1/s].
    Q : tuple of tuple of float, shape (2n, 2n)
        LQR state weight on ``x = [e, de]`` (eq. 35), symmetric.
    R : tuple of tuple of float, shape (n, n)
        LQR control weight, symmetric positive definite.
    F : tuple of tuple of float, shape (2n, 2n)
        LQR terminal weight, symmetric positive semidefinite.
    allow_indefinite_q : bool
        Whether `Q` may be indefinite (the paper's index Q is; see ``paper.toml``). Otherwise `Q` must be
        positive semidefinite.
    """

    name: str
    initial: tuple[float, ...]
    open: tuple[float, ...]
    closed: tuple[float, ...]
    pid: PIDGains
    Q: Rows
    R: Rows
    F: Rows
    allow_indefinite_q: bool = False

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for attr in ("initial", "open", "closed"):
            set_(self, attr, _floats(getattr(self, attr)))
        for attr in ("Q", "R", "F"):
            set_(self, attr, _rows(getattr(self, attr)))
        set_(self, "allow_indefinite_q", bool(self.allow_indefinite_q))


def _finger_problems(finger: SpatialFinger, preset: FingerPreset) -> list[tuple[str, str]]:
    """What is wrong with `preset` for `finger`: (field, message) pairs, the message without the field's name."""
    n, problems = finger.n_joints, []
    S = finger.coupling_matrix
    lim = finger.limits_array
    for attr in ("initial", "open", "closed"):
        q = np.array(getattr(preset, attr))
        if q.shape != (n,) or not np.all(np.isfinite(q)):
            problems.append((attr, f"must be {n} finite joint angles, got {list(q)}"))
            continue
        for k in range(n):
            if not lim[k, 0] - _TOL <= q[k] <= lim[k, 1] + _TOL:
                problems.append(
                    (
                        attr,
                        f"joint {k + 1} ({finger.joints[k].name}) at {math.degrees(q[k]):.6g} deg is outside its "
                        f"limits [{math.degrees(lim[k, 0]):.6g}, {math.degrees(lim[k, 1]):.6g}] deg",
                    )
                )
        theta = np.linalg.lstsq(S, q, rcond=None)[0]
        if np.abs(S @ theta - q).max() > _TOL * max(1.0, np.abs(q).max()):
            problems.append((attr, "is not of the form q = S theta of the finger's coupling"))
    for attr, size, definite in (("Q", 2 * n, "semidefinite"), ("R", n, "definite"), ("F", 2 * n, "semidefinite")):
        M = np.array(getattr(preset, attr))
        if M.shape != (size, size) or not np.all(np.isfinite(M)):
            problems.append((attr, f"must be a finite ({size}, {size}) matrix for {n} joints, got shape {M.shape}"))
            continue
        scale = max(1.0, float(np.abs(M).max()))
        if np.abs(M - M.T).max() > _TOL * scale:
            problems.append((attr, f"must be symmetric; max |M - M.T| is {np.abs(M - M.T).max():.3g}"))
            continue
        smallest = float(np.linalg.eigvalsh(M)[0])
        if attr == "Q" and preset.allow_indefinite_q:
            continue
        if smallest < -_TOL * scale or (definite == "definite" and not smallest > 0):
            problems.append((attr, f"must be positive {definite}; its smallest eigenvalue is {smallest:.4g}"))
    if not isinstance(preset.pid, PIDGains):
        problems.append(("pid", f"must be a PIDGains, got {type(preset.pid).__name__}"))
    return problems


@dataclass(frozen=True)
class HandPreset:
    """A hand with, for each of its fingers, the postures and controller settings of a run.

    Attributes
    ----------
    name : str
        The preset's name (one of `HAND_PRESETS` for a packaged one).
    hand : Hand
        The fingers, their mounts on the palm and the hand's orientation.
    fingers : tuple of FingerPreset
        One per finger of `hand`, in the hand's order, each valid for its finger: postures inside the joint limits
        and of the form :math:`q = S\\theta`; ``Q``, ``F`` symmetric positive semidefinite (``Q`` indefinite only
        with ``allow_indefinite_q``), ``R`` symmetric positive definite, sized for the finger.
    """

    name: str
    hand: Hand
    fingers: tuple[FingerPreset, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.hand, Hand):
            raise SmarthandError(f"`hand` must be a Hand, got {type(self.hand).__name__}")
        fingers = tuple(self.fingers)
        names = tuple(getattr(f, "name", None) for f in fingers)
        if names != self.hand.finger_names or not all(isinstance(f, FingerPreset) for f in fingers):
            raise SmarthandError(
                "`fingers` must be one FingerPreset per finger of the hand, in its order "
                f"{list(self.hand.finger_names)}, got {list(names)}"
            )
        for spatial, preset in zip(self.hand.fingers, fingers):
            problems = _finger_problems(spatial, preset)
            if problems:
                attr, text = problems[0]
                raise SmarthandError(f"`{attr}` of finger {preset.name!r} {text}")
        object.__setattr__(self, "fingers", fingers)

    @property
    def finger_names(self) -> tuple[str, ...]:
        """The fingers' names, in the hand's order."""
        return self.hand.finger_names

    def finger(self, name: str) -> FingerPreset:
        """The settings of the finger called `name`.

        Parameters
        ----------
        name : str
            A finger of the hand (an unknown one is refused, listing the hand's fingers).

        Returns
        -------
        FingerPreset
        """
        return self.fingers[self.hand.finger_names.index(self.hand.finger(name).name)]


# --- the paper's postures --------------------------------------------------------------------------------------


def _paper_scenario():
    return scenario_from_dict({})  # the paper's scenario (`smarthand.models.default_scenario`)


def _paper_posture(finger: Finger, point: Sequence[float]) -> NDArray[np.float64]:
    r"""The independent coordinates :math:`\theta` that put the planar `finger`'s tip at `point`.

    For a chain whose first coordinate is joint 1 alone (:math:`q_1 = \theta_1`) and whose other joints follow
    :math:`\theta_2` (the paper's thumb and index), the distance from joint 1 to the tip depends on
    :math:`\theta_2` only: bisection on it within the limits (monotone on the paper's ranges, the elbow-up
    branch for the thumb), then :math:`\theta_1` from the bearing. Raises `SmarthandError` if unreachable.
    """
    S = np.array(finger.coupling)
    L = np.array(finger.lengths)
    lim = np.array(finger.joint_limits)
    if S.shape[1] != 2 or S[0, 0] != 1.0 or S[0, 1] != 0.0 or np.any(S[1:, 0] != 0.0):
        raise SmarthandError(f"finger {finger.name!r}: the paper's postures need q1 = theta1 and the rest on theta2")
    lo, hi = -math.inf, math.inf
    for k in range(1, S.shape[0]):
        s = S[k, 1]
        if s != 0.0:
            a, b = sorted((lim[k, 0] / s, lim[k, 1] / s))
            lo, hi = max(lo, a), min(hi, b)
    target = np.asarray(point, dtype=float) - np.asarray(finger.base)
    r = math.hypot(*target)

    def reach(t2: float) -> tuple[float, float]:
        phi = np.cumsum(S[:, 1] * t2)
        return float(L @ np.cos(phi)), float(L @ np.sin(phi))

    def excess(t2: float) -> float:
        return math.hypot(*reach(t2)) - r

    f_lo, f_hi = excess(lo), excess(hi)
    if f_lo * f_hi > 0:
        raise SmarthandError(f"finger {finger.name!r}: point {tuple(point)} m is outside the joint-limited workspace")
    for _ in range(200):  # bisection to the last bit
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        f_mid = excess(mid)
        if (f_mid > 0) == (f_lo > 0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    t2 = lo if abs(f_lo) <= abs(excess(hi)) else hi
    x, y = reach(t2)
    t1 = math.atan2(target[1], target[0]) - math.atan2(y, x)
    if not lim[0, 0] - _TOL <= t1 <= lim[0, 1] + _TOL:
        raise SmarthandError(f"finger {finger.name!r}: point {tuple(point)} m is outside the joint-limited workspace")
    return np.array([t1, t2])


def scenario_hand(scenario: Scenario) -> Hand:
    """The hand of a scenario: ``scenario.hand``, or the paper's planar fingers as a hand in their plane.

    A planar scenario's fingers (`Finger`) become `SpatialFinger.from_planar`, mounted with the identity on a
    palm whose frame is the fingers' plane, oriented ``"paper"`` (gravity :math:`(0, -g, 0)` in the plane).

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    Hand
    """
    if scenario.hand is not None:
        return scenario.hand
    fingers = []
    for setup in scenario.fingers.values():
        f = setup.finger
        fingers.append(SpatialFinger.from_planar(f) if isinstance(f, Finger) else f)
    return Hand("paper", tuple(fingers), tuple(Mount() for _ in fingers), orientation="paper", g=scenario.gravity)


def _paper_preset() -> HandPreset:
    sc = _paper_scenario()
    presets = []
    for name, setup in sc.fingers.items():
        planar = setup.finger
        S = np.array(planar.coupling)
        lqr = sc.lqr[name]
        presets.append(
            FingerPreset(
                name,
                setup.initial_q,
                S @ _paper_posture(planar, setup.path.start),
                S @ _paper_posture(planar, setup.path.end),
                sc.pid,
                lqr.Q,
                lqr.R,
                lqr.F,
                sc.allow_indefinite_q,
            )
        )
    return HandPreset("paper", scenario_hand(sc), tuple(presets))


# --- reading a TOML preset -------------------------------------------------------------------------------------


def _fail(key: str, text: str):
    raise ScenarioError([f"{key}: {text}"])


def _table(data: Any, key: str) -> Mapping[str, Any]:
    if not isinstance(data, Mapping):
        _fail(key, f"must be a table, got {type(data).__name__}")
    return data


def _only(table: Mapping[str, Any], key: str, allowed: Sequence[str]) -> None:
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        _fail(f"{key}.{unknown[0]}" if key else unknown[0], f"unknown key; expected one of {sorted(allowed)}")


def _get(table: Mapping[str, Any], name: str, key: str, default: Any = ...) -> Any:
    if name not in table:
        if default is ...:
            _fail(f"{key}.{name}" if key else name, "missing")
        return default
    return table[name]


def _number(value: Any, key: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        _fail(key, f"must be a finite number, got {value!r}")
    if positive and not value > 0:
        _fail(key, f"must be > 0, got {value!r}")
    if nonnegative and not value >= 0:
        _fail(key, f"must be >= 0, got {value!r}")
    return float(value)


def _numbers(value: Any, key: str, n: int | None = None, what: str = "") -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        _fail(key, f"must be a list of numbers, got {value!r}")
    if n is not None and len(value) != n:
        _fail(key, f"must have {n} entries{what}, got {len(value)}")
    return tuple(_number(v, f"{key}[{i}]") for i, v in enumerate(value))


def _labels(value: Any, key: str, n: int | None = None) -> tuple[str, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or not value:
        _fail(key, f"must be a non-empty list of names, got {value!r}")
    if n is not None and len(value) != n:
        _fail(key, f"must have {n} entries (one per entry of `segments`), got {len(value)}")
    for i, v in enumerate(value):
        if not isinstance(v, str) or not v:
            _fail(f"{key}[{i}]", f"must be a non-empty string, got {v!r}")
    return tuple(value)


def _matrix(value: Any, key: str) -> NDArray[np.float64]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or not value:
        _fail(key, f"must be a list of rows, got {value!r}")
    rows = [_numbers(row, f"{key}[{i}]") for i, row in enumerate(value)]
    if len({len(r) for r in rows}) != 1:
        _fail(key, f"rows must all have the same length, got {[len(r) for r in rows]}")
    return np.array(rows)


def _degrees(values: Sequence[float]) -> tuple[float, ...]:
    return tuple(math.radians(v) for v in values)


@dataclass(frozen=True)
class _Segment:
    """A segment's length, centre of mass, mass and in-plane inertia after scaling."""

    label: str
    length: float
    com: float
    mass: float
    inertia: float


def _segments(spec: Mapping[str, Any], key: str, context: _Context) -> tuple[_Segment, ...]:
    labels = _labels(_get(spec, "segments", key), f"{key}.segments")
    refs = _labels(_get(spec, "scaled_from", key), f"{key}.scaled_from", len(labels))
    out = []
    for i, (label, ref) in enumerate(zip(labels, refs)):
        if label not in context.coefficients:
            _fail(f"{key}.segments[{i}]", f"{label!r} has no coefficient in [anthropometry]")
        if ref not in context.reference:
            _fail(
                f"{key}.scaled_from[{i}]",
                f"{ref!r} is not a link of [reference]; its links are {sorted(context.reference)}",
            )
        if ref not in context.coefficients:
            _fail(f"{key}.scaled_from[{i}]", f"{ref!r} has no coefficient in [anthropometry]")
        rho = context.coefficients[label] / context.coefficients[ref]
        planar, k = context.reference[ref]
        e = context.mass_exponent
        out.append(
            _Segment(
                label,
                planar.lengths[k] * rho,
                planar.com[k] * rho,
                planar.masses[k] * rho**e,
                planar.inertias[k] * rho ** (e + 2.0),
            )
        )
    return tuple(out)


@dataclass(frozen=True)
class _Context:
    """What every finger of a file reads: coefficients, reference links, scaling, the knuckle link, gains."""

    coefficients: Mapping[str, float]
    reference: Mapping[str, tuple[Finger, int]]
    mass_exponent: float
    knuckle: tuple[float, float] | None
    pid: PIDGains
    lqr: Mapping[str, Any]


_TOP_KEYS = (
    "schema_version",
    "name",
    "hand",
    "scaling",
    "anthropometry",
    "reference",
    "controllers",
    "knuckle",
    "lqr",
    "fingers",
)

_FINGER_KEYS = (
    "chain",
    "joints",
    "axes",
    "segments",
    "scaled_from",
    "joint_limits_deg",
    "coupling",
    "mount_xyz",
    "mount_rpy_deg",
    "initial_deg",
    "open_deg",
    "closed_deg",
    "path",
    "lqr",
)


def _limits(spec: Mapping[str, Any], key: str, n: int) -> tuple[tuple[float, float], ...]:
    value = _get(spec, "joint_limits_deg", key)
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != n:
        _fail(f"{key}.joint_limits_deg", f"must be {n} (lower, upper) pairs [deg], got {value!r}")
    pairs = tuple(_numbers(p, f"{key}.joint_limits_deg[{i}]", 2) for i, p in enumerate(value))
    for i, (lo, hi) in enumerate(pairs):
        if not lo < hi:
            _fail(f"{key}.joint_limits_deg[{i}]", f"must have lower < upper, got [{lo}, {hi}]")
    return tuple((math.radians(lo), math.radians(hi)) for lo, hi in pairs)


def _planar_finger(name: str, spec: Mapping[str, Any], key: str, context: _Context) -> tuple[SpatialFinger, Finger]:
    for extra in ("joints", "axes"):
        if extra in spec:
            _fail(f"{key}.{extra}", 'is for chains of kind "knuckle"; a planar chain names its joints itself')
    segs = _segments(spec, key, context)
    n = len(segs)
    coupling = _get(spec, "coupling", key, None)
    S = None if coupling is None else _rows(_matrix(coupling, f"{key}.coupling"))
    limits = _limits(spec, key, n)
    try:
        planar = Finger(
            name=name,
            lengths=tuple(s.length for s in segs),
            masses=tuple(s.mass for s in segs),
            inertias=tuple(s.inertia for s in segs),
            joint_limits=limits,
            com=tuple(s.com for s in segs),
            coupling=S,
        )
    except SmarthandError as exc:
        _fail(key, str(exc))
    return SpatialFinger.from_planar(planar), planar


def _knuckle_finger(name: str, spec: Mapping[str, Any], key: str, context: _Context) -> SpatialFinger:
    if context.knuckle is None:
        _fail(f"{key}.chain", 'a chain of kind "knuckle" needs the [knuckle] table (its virtual link)')
    segs = _segments(spec, key, context)
    n = len(segs) + 1
    joint_names = _labels(_get(spec, "joints", key), f"{key}.joints")
    if len(joint_names) != n:
        _fail(
            f"{key}.joints",
            f"must have {n} entries (two at the knuckle, one per further segment), got {len(joint_names)}",
        )
    axes = _get(spec, "axes", key)
    if isinstance(axes, (str, bytes)) or not isinstance(axes, Sequence) or len(axes) != n:
        _fail(f"{key}.axes", f"must be {n} axes (one per joint), got {axes!r}")
    axes = tuple(_numbers(a, f"{key}.axes[{i}]", 3) for i, a in enumerate(axes))
    limits = _limits(spec, key, n)
    coupling = _get(spec, "coupling", key, None)
    S = None if coupling is None else _rows(_matrix(coupling, f"{key}.coupling"))
    mass, inertia = context.knuckle
    diag = ((inertia, 0.0, 0.0), (0.0, inertia, 0.0), (0.0, 0.0, inertia))
    try:
        joints, links = [], [SpatialLink(f"{name}_knuckle", mass, (0.0, 0.0, 0.0), diag)]
        for k in range(n):
            xyz = (0.0, 0.0, 0.0) if k < 2 else (segs[k - 2].length, 0.0, 0.0)
            joints.append(SpatialJoint(f"{name}_{joint_names[k]}", axes[k], *limits[k], xyz=xyz))
        for s in segs:
            i = s.inertia
            body = ((PLANAR_AXIAL_FRACTION * i, 0.0, 0.0), (0.0, i, 0.0), (0.0, 0.0, i))
            links.append(SpatialLink(s.label.replace(".", "_"), s.mass, (s.com, 0.0, 0.0), body))
        return SpatialFinger(name, tuple(joints), tuple(links), (segs[-1].length, 0.0, 0.0), S)
    except SmarthandError as exc:
        _fail(key, str(exc))


def _lqr(spec: Mapping[str, Any], key: str, context: _Context) -> tuple[Rows, Rows, Rows, bool, str | None]:
    """The finger's LQR weights, whether Q may be indefinite, and the key of their [lqr] table (None: the paper's)."""
    ref = _get(spec, "lqr", key)
    if isinstance(ref, str) and ref.startswith("paper."):
        sc = _paper_scenario()
        finger = ref.removeprefix("paper.")
        if finger not in sc.lqr:
            _fail(f"{key}.lqr", f"the paper has LQR weights for {sorted(sc.lqr)}, got {ref!r}")
        w = sc.lqr[finger]
        return _rows(w.Q), _rows(w.R), _rows(w.F), sc.allow_indefinite_q, None
    if not isinstance(ref, str) or ref not in context.lqr:
        _fail(f"{key}.lqr", f"must name a table of [lqr] {sorted(context.lqr)} or 'paper.<finger>', got {ref!r}")
    where = f"lqr.{ref}"
    table = _table(context.lqr[ref], where)
    _only(table, where, ("Q", "R", "F", "allow_indefinite_q"))
    allow = _get(table, "allow_indefinite_q", where, False)
    if not isinstance(allow, bool):
        _fail(f"{where}.allow_indefinite_q", f"must be true or false, got {allow!r}")
    Q, R, F = (_rows(_matrix(_get(table, m, where), f"{where}.{m}")) for m in ("Q", "R", "F"))
    return Q, R, F, allow, where


def _posture(spec: Mapping[str, Any], key: str, name: str, k: int) -> tuple[float, ...]:
    value = _get(spec, name, key)
    return _degrees(_numbers(value, f"{key}.{name}", k, " (the finger's independent coordinates)"))


def _finger(name: str, spec: Mapping[str, Any], context: _Context) -> tuple[SpatialFinger, Mount, FingerPreset]:
    key = f"fingers.{name}"
    spec = _table(spec, key)
    _only(spec, key, _FINGER_KEYS)
    chain = _get(spec, "chain", key, "planar")
    if chain == "planar":
        finger, planar = _planar_finger(name, spec, key, context)
    elif chain == "knuckle":
        finger, planar = _knuckle_finger(name, spec, key, context), None
    else:
        _fail(f"{key}.chain", f"must be 'planar' or 'knuckle', got {chain!r}")
    mount = Mount(
        _numbers(_get(spec, "mount_xyz", key), f"{key}.mount_xyz", 3),
        _degrees(_numbers(_get(spec, "mount_rpy_deg", key), f"{key}.mount_rpy_deg", 3)),
    )
    S, k = finger.coupling_matrix, finger.n_independent
    initial = _posture(spec, key, "initial_deg", k)
    path = _get(spec, "path", key, None)
    if path is not None:
        for clash in ("open_deg", "closed_deg"):
            if clash in spec:
                _fail(f"{key}.{clash}", '`path = "paper"` gives the open and closed postures; leave this out')
        sc = _paper_scenario()
        if path != "paper" or planar is None or name not in sc.fingers:
            _fail(f"{key}.path", f'must be "paper" on a planar chain named as a paper finger {sorted(sc.fingers)}')
        try:
            postures = [
                tuple(_paper_posture(planar, p)) for p in (sc.fingers[name].path.start, sc.fingers[name].path.end)
            ]
        except SmarthandError as exc:
            _fail(f"{key}.path", str(exc))
    else:
        postures = [_posture(spec, key, "open_deg", k), _posture(spec, key, "closed_deg", k)]
    Q, R, F, allow, lqr_key = _lqr(spec, key, context)
    q0, q_open, q_closed = (_floats(S @ np.array(t)) for t in (initial, *postures))
    preset = FingerPreset(name, q0, q_open, q_closed, context.pid, Q, R, F, allow)
    keys = {
        "initial": f"{key}.initial_deg",
        "open": f"{key}.path" if path is not None else f"{key}.open_deg",
        "closed": f"{key}.path" if path is not None else f"{key}.closed_deg",
    }
    keys.update({m: f"{key}.lqr" if lqr_key is None else f"{lqr_key}.{m}" for m in ("Q", "R", "F")})
    problems = _finger_problems(finger, preset)
    if problems:
        attr, text = problems[0]
        what = f"{attr} " if attr in ("Q", "R", "F") else ""
        _fail(keys.get(attr, key), f"{what}{text} (finger {name!r})")
    return finger, mount, preset


def _context(data: Mapping[str, Any]) -> _Context:
    coefficients = _table(_get(data, "anthropometry", ""), "anthropometry")
    for label, value in coefficients.items():
        _number(value, f'anthropometry."{label}"', positive=True)
    sc = _paper_scenario()
    reference = {}
    table = _table(_get(data, "reference", ""), "reference")
    for finger, labels in table.items():
        if finger not in sc.fingers:
            _fail(f"reference.{finger}", f"must be a finger of the paper {sorted(sc.fingers)}")
        planar = sc.fingers[finger].finger
        labels = _labels(labels, f"reference.{finger}", planar.n_joints)
        reference.update({label: (planar, i) for i, label in enumerate(labels)})
    scaling = _table(_get(data, "scaling", ""), "scaling")
    _only(scaling, "scaling", ("mass_exponent",))
    exponent = _number(_get(scaling, "mass_exponent", "scaling"), "scaling.mass_exponent", nonnegative=True)
    knuckle = None
    if "knuckle" in data:
        kt = _table(data["knuckle"], "knuckle")
        _only(kt, "knuckle", ("mass", "inertia"))
        knuckle = (
            _number(_get(kt, "mass", "knuckle"), "knuckle.mass", positive=True),
            _number(_get(kt, "inertia", "knuckle"), "knuckle.inertia", positive=True),
        )
    controllers = _table(_get(data, "controllers", ""), "controllers")
    _only(controllers, "controllers", ("pid",))
    pid_table = _table(_get(controllers, "pid", "controllers"), "controllers.pid")
    _only(pid_table, "controllers.pid", ("kp", "ki", "kd"))
    pid = PIDGains(
        *(
            _number(_get(pid_table, g, "controllers.pid"), f"controllers.pid.{g}", positive=True)
            for g in ("kp", "ki", "kd")
        )
    )
    lqr = _table(data.get("lqr", {}), "lqr")
    return _Context(dict(coefficients), reference, exponent, knuckle, pid, dict(lqr))


def hand_preset_from_dict(data: Mapping[str, Any]) -> HandPreset:
    """A hand preset from a mapping shaped like ``models/data/five_finger.toml`` (see that file and the module).

    Parameters
    ----------
    data : mapping
        The parsed TOML: ``schema_version = 1``, ``name``, ``[hand]``, ``[scaling]``, ``[anthropometry]``,
        ``[reference]``, ``[controllers.pid]``, optionally ``[knuckle]`` and ``[lqr.<pattern>]``, and one
        ``[fingers.<name>]`` table per finger, in order.

    Returns
    -------
    HandPreset

    Raises
    ------
    ScenarioError
        If a value is missing, unknown or invalid; the message starts with its key (``fingers.middle.open_deg:``).
    """
    data = _table(data, "preset")
    _only(data, "", _TOP_KEYS)
    if _get(data, "schema_version", "") != 1:
        _fail("schema_version", f"must be 1, got {data['schema_version']!r}")
    name = _get(data, "name", "")
    if not isinstance(name, str) or not name:
        _fail("name", f"must be a non-empty string, got {name!r}")
    hand_table = _table(_get(data, "hand", ""), "hand")
    _only(hand_table, "hand", ("palm", "orientation", "g"))
    palm = _get(hand_table, "palm", "hand", "palm")
    if not isinstance(palm, str) or not palm:
        _fail("hand.palm", f"must be a non-empty string, got {palm!r}")
    orientation = _get(hand_table, "orientation", "hand", "paper")
    if orientation not in ORIENTATIONS:
        _fail("hand.orientation", f"must be one of {sorted(ORIENTATIONS)}, got {orientation!r}")
    g = _number(_get(hand_table, "g", "hand", STANDARD_GRAVITY), "hand.g", nonnegative=True)
    context = _context(data)
    fingers_table = _table(_get(data, "fingers", ""), "fingers")
    if not fingers_table:
        _fail("fingers", "must hold at least one [fingers.<name>] table")
    built = [_finger(fname, spec, context) for fname, spec in fingers_table.items()]
    try:
        hand = Hand(name, tuple(b[0] for b in built), tuple(b[1] for b in built), Palm(palm), orientation, g)
    except SmarthandError as exc:
        _fail("fingers", str(exc))
    return HandPreset(name, hand, tuple(b[2] for b in built))


def load_hand_preset(name: str) -> HandPreset:
    """A packaged hand preset: ``"paper"``, ``"five-finger"`` or ``"anatomical"`` (`HAND_PRESETS`).

    Parameters
    ----------
    name : str
        One of `HAND_PRESETS`.

    Returns
    -------
    HandPreset
        The same (immutable) object on every call with the same name.

    Raises
    ------
    ScenarioError
        If `name` is not a preset (one line listing them).

    Examples
    --------
    >>> from smarthand.models.hand_presets import load_hand_preset
    >>> preset = load_hand_preset("five-finger")
    >>> preset.hand.finger_names
    ('thumb', 'index', 'middle', 'ring', 'little')
    >>> sum(f.n_joints for f in preset.hand.fingers)
    14
    """
    if not isinstance(name, str) or name not in HAND_PRESETS:
        raise ScenarioError([f"hand preset: must be one of {list(HAND_PRESETS)}, got {name!r}"])
    return _load(name)


@cache
def _load(name: str) -> HandPreset:
    if name == "paper":
        return _paper_preset()
    text = resources.files("smarthand.models").joinpath(f"data/{_FILES[name]}.toml").read_text(encoding="utf-8")
    return hand_preset_from_dict(tomllib.loads(text))
