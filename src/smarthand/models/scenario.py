"""Scenario: everything one study needs, as frozen values (the types; ScenarioError).

A `Scenario` is built and validated from a mapping by `smarthand.models.scenario_validation`, and read from
TOML files and presets by `smarthand.models.scenario_files`.

Every type here compares and hashes by value, so that a scenario can key a cache (`functools.lru_cache`):
mappings are stored as read-only `FrozenMap` objects and the LQR weights as read-only arrays compared bit
for bit (see `smarthand.models._frozen`). Only `Scenario.raw`, the record of what was read, takes no part.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.models._frozen import FrozenMap, array_key, freeze, read_only_array
from smarthand.models.conditions import Conditions
from smarthand.models.finger import Finger
from smarthand.models.spatial import Hand, SpatialFinger

if TYPE_CHECKING:  # mjcf builds on the scenario
    from smarthand.models.mjcf import MujocoSettings

__all__ = [
    "ScenarioError",
    "PathSpec",
    "FingerSetup",
    "PIDGains",
    "PIDTuning",
    "JointGains",
    "LQRWeights",
    "Scenario",
]


class ScenarioError(SmarthandError):
    """A scenario is invalid; `errors` lists every problem found, one line each.

    Parameters
    ----------
    errors : list of str
        One line per problem, each starting with its key path (``fingers.index.masses[1]: ...``).
    draft : dict, optional
        What did validate (``t0``, ``tf``, the fingers that were built, ``hybrid_ik``), so that
        later stages can add their own findings (e.g. unreachable targets) to the same report.
    """

    def __init__(self, errors: list[str], *, draft: dict[str, Any] | None = None):
        self.errors = list(errors)
        self.draft = draft
        super().__init__("; ".join(self.errors))


@dataclass(frozen=True)
class PathSpec:
    """Fingertip boundary conditions of the cubic trajectory (eqs. 1-7).

    Attributes
    ----------
    start, end : tuple of float, shape (d,)
        Fingertip positions at ``t0`` and ``tf`` [m]: ``d = 2`` in a planar finger's plane, ``d = 3`` in a
        spatial finger's base frame.
    start_velocity, end_velocity : tuple of float, shape (d,), optional
        Fingertip velocities at ``t0`` and ``tf`` [m/s]; default zero (at rest).
    """

    start: tuple[float, ...]
    end: tuple[float, ...]
    start_velocity: tuple[float, ...] | None = None
    end_velocity: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("start_velocity", "end_velocity"):  # default: at rest, in the points' dimension
            if getattr(self, name) is None:
                object.__setattr__(self, name, (0.0,) * len(self.start))


@dataclass(frozen=True)
class FingerSetup:
    """A finger with its desired motion, initial state and inverse-kinematics method.

    Attributes
    ----------
    finger : Finger or SpatialFinger
        A planar finger (the paper's), or a spatial chain of a hand.
    path : PathSpec
        In the finger's plane (2D) or base frame (3D).
    initial_q, initial_dq : tuple of float, shape (n,)
        Initial joint angles [rad] and rates [rad/s].
    ik : str
        Inverse-kinematics method: a name of `smarthand.kinematics.IK_METHODS` for a planar finger, of
        `smarthand.kinematics.spatial_ik.SPATIAL_IK_METHODS` for a spatial one.
    gravity_direction : tuple of float, shape (3,)
        Unit vector of gravity in the finger's base frame; the scenario's ``gravity`` is its magnitude.
        ``(0, -1, 0)``, the paper's -y of the finger plane, for a planar finger (whose dynamics take the
        magnitude only).
    """

    finger: Finger | SpatialFinger
    path: PathSpec
    initial_q: tuple[float, ...]
    initial_dq: tuple[float, ...]
    ik: str
    gravity_direction: tuple[float, float, float] = (0.0, -1.0, 0.0)

    @property
    def spatial(self) -> bool:
        """Whether the finger is a spatial chain (`SpatialFinger`)."""
        return isinstance(self.finger, SpatialFinger)


@dataclass(frozen=True)
class PIDGains:
    """Diagonal PID gains (same for every joint) [1/s^2, 1/s^3, 1/s]."""

    kp: float
    ki: float
    kd: float


@dataclass(frozen=True)
class JointGains:
    """PID gains per joint of one finger, acting on torque [N m/rad, N m/(rad s), N m s/rad], each shape (n,)."""

    kp: tuple[float, ...]
    ki: tuple[float, ...]
    kd: tuple[float, ...]


@dataclass(frozen=True)
class PIDTuning:
    """Search of the GA-tuned PID (``pid_ga``): log-scale bounds of each gain and the search's budget.

    Attributes
    ----------
    kp, ki, kd : tuple of float, shape (2,)
        Lower and upper bound of each gain [1/s^2, 1/s^3, 1/s], ``0 < low < high``.
    seed : int
    popsize, maxiter : int
        Population size multiplier and number of generations of `scipy.optimize.differential_evolution`.
    """

    kp: tuple[float, float]
    ki: tuple[float, float]
    kd: tuple[float, float]
    seed: int
    popsize: int
    maxiter: int


@dataclass(frozen=True, eq=False)
class LQRWeights:
    """Weights of the LQR cost (eq. 35) for one finger.

    Each is stored as a read-only copy of the array given; two weights are equal when their
    matrices have the same shape, dtype and bytes (and then hash equal).

    Attributes
    ----------
    Q : ndarray, shape (2n, 2n)
        State weight on ``x = [e, de]``.
    R : ndarray, shape (n, n)
        Control weight.
    F : ndarray, shape (2n, 2n)
        Terminal weight, ``P(tf) = F``.
    """

    Q: NDArray[np.float64]
    R: NDArray[np.float64]
    F: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("Q", "R", "F"):
            object.__setattr__(self, name, read_only_array(getattr(self, name)))

    def _key(self) -> tuple:
        return array_key(self.Q), array_key(self.R), array_key(self.F)

    def __eq__(self, other: object) -> bool:
        if other.__class__ is not self.__class__:
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __reduce__(self):
        return (type(self), (self.Q, self.R, self.F))  # through __init__: a copy stays read-only


@dataclass(frozen=True)
class Scenario:
    """A validated study: time span, fingers, controller settings.

    Attributes
    ----------
    t0, tf : float
        Time span [s].
    dt_out : float
        Sampling of written time series [s].
    gravity : float
        Gravitational acceleration [m/s^2]: along -y of a planar finger's plane, along each spatial
        finger's ``gravity_direction`` (see `gravity_vector`).
    rtol, atol : float
        Tolerances of the adaptive reference integrator.
    fingers : mapping of str to FingerSetup
        The fingers, by name (read-only, like every mapping below).
    compare : tuple of str
        Controllers that ``reproduce`` runs side by side (names checked by
        `smarthand.simulation.validated_scenario` against the registry).
    pid : PIDGains
    pd : PIDGains
        Gains of the computed-torque PD (``ki = 0``).
    pid_torque : mapping of str to JointGains
        Per finger, the per-joint gains of the model-free PID acting on torque.
    pid_ga : PIDTuning
        Search of the GA-tuned PID.
    lqr : mapping of str to LQRWeights
        LQR weights, by finger name.
    allow_indefinite_q : bool
        Whether an indefinite LQR ``Q`` is accepted. The default (paper)
        scenario sets it for its own matrices; a mapping that supplies a ``Q``
        must set it itself for that ``Q`` to be accepted when indefinite.
    hybrid_ik : str
        Inverse-kinematics method of the paper's hybrid runs (``"anfis"``), or ``"none"``.
    ik_options : mapping of str to mapping
        Options of each inverse-kinematics method (``seed`` is its random seed).
    object_side : float
        Side of the square object of figure 4 [m].
    object_center : tuple of float, shape (2,)
        Centre of that object [m].
    object_mass : float
        That object's mass when grasped as a cube (`smarthand.simulation.contact`) [kg].
    object_friction : float
        Its sliding friction coefficient.
    conditions : Conditions
        Model error, sensor noise, actuator limits, disturbance and sampled-data control.
    mujoco : MujocoSettings
        The contact plant's options (``[mujoco]``; `smarthand.models.mjcf.MujocoSettings`), read by
        `smarthand.simulation.contact`.
    raw : dict
        The full merged mapping the scenario was built from, as read (recorded in outputs, hence a plain
        dict). It takes no part in ``==`` and `hash`: everything in it that a run reads is in the fields
        above, and two routes to one scenario may record it differently (``tf = 20`` or ``20.0``).
    tuned_pid : mapping of str to PIDGains
        Gains of the GA-tuned PID, by finger name; empty until a tuning fills it
        (``dataclasses.replace(scenario, tuned_pid=...)``). Not read from a file.
    hand : Hand or None
        The hand whose fingers these are (a scenario with a ``[hand]`` table: `fingers` are its spatial
        chains, in its order), for drawing and export; None for the paper's planar fingers.

    Raises
    ------
    ScenarioError
        If `tuned_pid` names a finger the scenario does not have or holds anything but `PIDGains`.

    Notes
    -----
    Scenarios compare and hash by value (all fields but `raw`), so a scenario can key a cache. Mappings
    given as dicts (to the constructor or `dataclasses.replace`) are stored as read-only `FrozenMap`
    objects, which compare like dicts.
    """

    t0: float
    tf: float
    dt_out: float
    gravity: float
    rtol: float
    atol: float
    fingers: Mapping[str, FingerSetup]
    compare: tuple[str, ...]
    pid: PIDGains
    pd: PIDGains
    pid_torque: Mapping[str, JointGains]
    pid_ga: PIDTuning
    lqr: Mapping[str, LQRWeights]
    allow_indefinite_q: bool
    hybrid_ik: str
    ik_options: Mapping[str, Mapping[str, Any]]
    object_side: float
    object_center: tuple[float, float]
    object_mass: float
    object_friction: float
    conditions: Conditions
    mujoco: MujocoSettings
    raw: dict[str, Any] = field(compare=False)
    tuned_pid: Mapping[str, PIDGains] = FrozenMap()
    hand: Hand | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("fingers", "pid_torque", "lqr", "tuned_pid"):
            set_(self, name, FrozenMap(getattr(self, name)))
        set_(self, "ik_options", freeze(self.ik_options))
        set_(self, "compare", tuple(self.compare))
        set_(self, "object_center", tuple(self.object_center))
        for name, gains in self.tuned_pid.items():
            if name not in self.fingers:
                raise ScenarioError(
                    [f"tuned_pid: must map finger names {sorted(self.fingers)} to PIDGains, got {name!r}"]
                )
            if not isinstance(gains, PIDGains):
                raise ScenarioError([f"tuned_pid.{name}: must be a PIDGains, got {gains!r}"])

    def gravity_vector(self, finger_name: str) -> NDArray[np.float64]:
        """Gravity in the base frame of finger `finger_name`, ``gravity * gravity_direction``, shape (3,) [m/s^2].

        Parameters
        ----------
        finger_name : str
            A finger of the scenario.
        """
        return self.gravity * np.array(self.fingers[finger_name].gravity_direction)
