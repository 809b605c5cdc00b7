r"""Controllers behind one protocol, and their registry.

A controller maps the time, the measured state, the reference and its own
internal state ``z`` (e.g. the integral of the error) to joint torques, and
gives the rate of ``z``. The two controllers of the paper are feedback
linearized (`FeedbackLinearized`): they pick the outer-loop input
``u = de''`` and the torque follows from eq. 32,

* ``pid``: :math:`u = -(K_P e + K_I \int e\,dt + K_D \dot e)`, i.e.
  :math:`\tau = M(q)(\ddot q_d + K_P e + K_I\int e + K_D\dot e) + N(q,\dot q)`;
* ``lqr``: :math:`u = -K(t)\,[e, \dot e]` with :math:`K(t) = R^{-1}B^TP(t)`
  from the differential Riccati equation (eqs. 36-40).

Beyond the paper: ``lqr_inf`` (the algebraic Riccati gain), ``pd`` (computed-torque
PD), ``pid_ga`` (the paper's PID with gains tuned by a genetic algorithm,
`smarthand.analysis.tuning`), all feedback linearized, and ``pid_torque``, a
PID on the torque itself with no model (`DirectTorque`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_continuous_are

from smarthand._validation import SmarthandError
from smarthand.control.linearization import computed_torque, error_dynamics
from smarthand.control.riccati import RiccatiSolution, solve_differential_riccati
from smarthand.models.finger import Finger
from smarthand.models.scenario import PIDGains, Scenario

__all__ = [
    "Controller",
    "OuterLoop",
    "FeedbackLinearized",
    "DirectTorque",
    "GainOuterLoop",
    "PIDOuterLoop",
    "LQROuterLoop",
    "CONTROLLERS",
    "register_controller",
    "lqr_infinite_gain",
    "lqr_riccati",
    "pd_gain",
    "pid_ga_gains",
    "make_controller",
]

Reference = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


class Controller(Protocol):
    """What the simulator needs from a controller."""

    name: str
    n_internal: int

    def torque(
        self, t: float, q: NDArray[np.float64], dq: NDArray[np.float64], ref: Reference, z: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Joint torques [N m], shape (n,)."""
        ...

    def internal_rate(
        self, t: float, q: NDArray[np.float64], dq: NDArray[np.float64], ref: Reference, z: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Rate of the internal state, shape (n_internal,)."""
        ...


class OuterLoop(Protocol):
    """An outer-loop law on the linearized error dynamics :math:`\\ddot e = u`."""

    n_internal: int

    def input(
        self, t: float, e: NDArray[np.float64], de: NDArray[np.float64], z: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Commanded error acceleration ``u`` [rad/s^2], shape (n,)."""
        ...

    def internal_rate(
        self, t: float, e: NDArray[np.float64], de: NDArray[np.float64], z: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Rate of the internal state."""
        ...


@dataclass(frozen=True)
class PIDOuterLoop:
    """:math:`u = -(K_P e + K_I z + K_D \\dot e)` with :math:`\\dot z = e` (diagonal: scalars or per joint)."""

    kp: float | NDArray[np.float64]
    ki: float | NDArray[np.float64]
    kd: float | NDArray[np.float64]
    n: int
    n_internal: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_internal", self.n)

    def input(self, t, e, de, z):
        return -(self.kp * e + self.ki * z + self.kd * de)

    def internal_rate(self, t, e, de, z):
        return e


@dataclass(frozen=True)
class LQROuterLoop:
    """:math:`u^* = -K(t)\\,[e, \\dot e]` from a `RiccatiSolution` (eq. 36)."""

    riccati: RiccatiSolution
    n_internal: int = 0

    def input(self, t, e, de, z):
        return -self.riccati.K_at(t) @ np.concatenate([e, de])

    def internal_rate(self, t, e, de, z):
        return np.zeros(0)


@dataclass(frozen=True)
class GainOuterLoop:
    r"""A constant gain, :math:`u = -K\,[e, \dot e]` (PD, infinite-time LQR)."""

    K: NDArray[np.float64]
    n_internal: int = 0

    def input(self, t, e, de, z):
        return -self.K @ np.concatenate([e, de])

    def internal_rate(self, t, e, de, z):
        return np.zeros(0)


@dataclass(frozen=True)
class FeedbackLinearized:
    """Computed torque around an outer loop: :math:`\\tau = M(q)(\\ddot q_d - u) + N(q, \\dot q)` (eq. 32)."""

    name: str
    finger: Finger
    outer: OuterLoop
    g: float

    @property
    def n_internal(self) -> int:
        return self.outer.n_internal

    def torque(self, t, q, dq, ref, z):
        q_d, dq_d, ddq_d = ref
        u = self.outer.input(t, q_d - q, dq_d - dq, z)
        return computed_torque(self.finger, q, dq, ddq_d, u, g=self.g)

    def internal_rate(self, t, q, dq, ref, z):
        q_d, dq_d, _ = ref
        return self.outer.internal_rate(t, q_d - q, dq_d - dq, z)


@dataclass(frozen=True)
class DirectTorque:
    r"""A model-free controller: the outer loop's output is the torque itself, :math:`\tau = -u` [N m]."""

    name: str
    outer: OuterLoop

    @property
    def n_internal(self) -> int:
        return self.outer.n_internal

    def torque(self, t, q, dq, ref, z):
        q_d, dq_d, _ = ref
        return -self.outer.input(t, q_d - q, dq_d - dq, z)

    def internal_rate(self, t, q, dq, ref, z):
        q_d, dq_d, _ = ref
        return self.outer.internal_rate(t, q_d - q, dq_d - dq, z)


ControllerFactory = Callable[[Scenario, str], Controller]
CONTROLLERS: dict[str, ControllerFactory] = {}


def register_controller(name: str) -> Callable[[ControllerFactory], ControllerFactory]:
    """Decorator adding a factory ``factory(scenario, finger_name) -> Controller`` to `CONTROLLERS`."""

    def deco(factory: ControllerFactory) -> ControllerFactory:
        CONTROLLERS[name] = factory
        return factory

    return deco


def make_controller(name: str, scenario: Scenario, finger_name: str) -> Controller:
    """Build the registered controller `name` for one finger of `scenario`."""
    if name not in CONTROLLERS:
        raise SmarthandError(f"`controller` must be one of {sorted(CONTROLLERS)}, got {name!r}")
    if finger_name not in scenario.fingers:
        raise SmarthandError(f"`finger` must be one of {sorted(scenario.fingers)}, got {finger_name!r}")
    return CONTROLLERS[name](scenario, finger_name)


@register_controller("pid")
def _pid(scenario: Scenario, finger_name: str) -> Controller:
    finger = scenario.fingers[finger_name].finger
    g = scenario.pid
    return FeedbackLinearized("pid", finger, PIDOuterLoop(g.kp, g.ki, g.kd, finger.n_joints), scenario.gravity)


_RICCATI_MEMO: dict[tuple, RiccatiSolution] = {}


def lqr_riccati(scenario: Scenario, finger_name: str) -> RiccatiSolution:
    """The Riccati solution of one finger's LQR over the scenario's horizon (memoised on weights and horizon)."""
    finger = scenario.fingers[finger_name].finger
    w = scenario.lqr[finger_name]
    key = (finger.n_joints, w.Q.tobytes(), w.R.tobytes(), w.F.tobytes(), scenario.t0, scenario.tf)
    if key not in _RICCATI_MEMO:
        A, B = error_dynamics(finger.n_joints)
        if len(_RICCATI_MEMO) >= 64:
            _RICCATI_MEMO.pop(next(iter(_RICCATI_MEMO)))
        _RICCATI_MEMO[key] = solve_differential_riccati(A, B, w.Q, w.R, w.F, scenario.t0, scenario.tf)
    return _RICCATI_MEMO[key]


@register_controller("lqr")
def _lqr(scenario: Scenario, finger_name: str) -> Controller:
    finger = scenario.fingers[finger_name].finger
    ric = lqr_riccati(scenario, finger_name)
    if not ric.success:
        raise SmarthandError(f"the Riccati equation of finger {finger_name!r} could not be integrated: {ric.message}")
    return FeedbackLinearized("lqr", finger, LQROuterLoop(ric), scenario.gravity)


def lqr_infinite_gain(scenario: Scenario, finger_name: str) -> NDArray[np.float64]:
    """The infinite-time LQR gain :math:`K = R^{-1}B^TP` with :math:`P` from the algebraic Riccati equation.

    Uses the finger's ``Q`` and ``R`` (``F`` plays no part over an infinite horizon).

    Raises
    ------
    SmarthandError
        If the algebraic Riccati equation has no stabilizing solution.
    """
    finger = scenario.fingers[finger_name].finger
    w = scenario.lqr[finger_name]
    A, B = error_dynamics(finger.n_joints)
    try:
        P = solve_continuous_are(A, B, w.Q, w.R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SmarthandError(
            f"the algebraic Riccati equation of finger {finger_name!r} has no solution: {exc}"
        ) from None
    return np.linalg.solve(w.R, B.T @ P)


@register_controller("lqr_inf")
def _lqr_inf(scenario: Scenario, finger_name: str) -> Controller:
    finger = scenario.fingers[finger_name].finger
    return FeedbackLinearized(
        "lqr_inf", finger, GainOuterLoop(lqr_infinite_gain(scenario, finger_name)), scenario.gravity
    )


def pd_gain(scenario: Scenario, finger_name: str) -> NDArray[np.float64]:
    """The computed-torque PD as a gain on ``[e, de]``: ``[Kp I, Kd I]``, shape (n, 2n)."""
    n = scenario.fingers[finger_name].finger.n_joints
    return np.hstack([scenario.pd.kp * np.eye(n), scenario.pd.kd * np.eye(n)])


@register_controller("pd")
def _pd(scenario: Scenario, finger_name: str) -> Controller:
    finger = scenario.fingers[finger_name].finger
    return FeedbackLinearized("pd", finger, GainOuterLoop(pd_gain(scenario, finger_name)), scenario.gravity)


@register_controller("pid_torque")
def _pid_torque(scenario: Scenario, finger_name: str) -> Controller:
    n = scenario.fingers[finger_name].finger.n_joints
    g = scenario.pid_torque[finger_name]
    return DirectTorque("pid_torque", PIDOuterLoop(*(np.asarray(v, dtype=float) for v in (g.kp, g.ki, g.kd)), n))


def pid_ga_gains(scenario: Scenario, finger_name: str) -> PIDGains:
    """The gains of the GA-tuned PID of one finger (tuned once per scenario, then memoised).

    See `smarthand.analysis.tuning.tune_pid`; the search runs closed loops, so it lives after the simulation.
    """
    from smarthand.analysis.tuning import tune_pid

    return tune_pid(scenario, finger_name).gains


@register_controller("pid_ga")
def _pid_ga(scenario: Scenario, finger_name: str) -> Controller:
    finger = scenario.fingers[finger_name].finger
    g = pid_ga_gains(scenario, finger_name)
    return FeedbackLinearized("pid_ga", finger, PIDOuterLoop(g.kp, g.ki, g.kd, finger.n_joints), scenario.gravity)
