r"""The registry of controllers: each entry carries its Python law and the form the compiled engine runs.

The two controllers of the paper are feedback linearized: they pick the
outer-loop input ``u = de''`` and the torque follows from eq. 32,

* ``pid``: :math:`u = -(K_P e + K_I \int e\,dt + K_D \dot e)`, i.e.
  :math:`\tau = M(q)(\ddot q_d + K_P e + K_I\int e + K_D\dot e) + N(q,\dot q)`;
* ``lqr``: :math:`u = -K(t)\,[e, \dot e]` with :math:`K(t) = R^{-1}B^TP(t)`
  from the differential Riccati equation (eqs. 36-40).

Beyond the paper: ``lqr_inf`` (the algebraic Riccati gain), ``pd`` (computed-torque
PD), ``pid_ga`` (the paper's PID with gains tuned by a genetic algorithm: the
scenario must carry them, see `smarthand.analysis.tuning.tune_scenario`), all
feedback linearized, and ``pid_torque``, a PID on the torque itself with no model.

A new controller is one call: ``register_controller(name, build=..., lower=...)``,
where ``build(scenario, finger_name)`` returns the Python law (a `Controller`)
that the SciPy route integrates, and ``lower(scenario, finger_name)``
returns its `CompiledOuterLoop` for the compiled engine (a gain schedule as
its nodes; None if it has no compiled form).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from smarthand._registry import Registry
from smarthand._validation import SmarthandError
from smarthand.control.gains import lqr_infinite_gain, lqr_riccati, pd_gain, tuned_pid_gains
from smarthand.control.laws import (
    CompiledOuterLoop,
    Controller,
    DirectTorque,
    FeedbackLinearized,
    GainOuterLoop,
    LQROuterLoop,
    PIDOuterLoop,
)
from smarthand.models.scenario import Scenario

__all__ = [
    "CONTROLLERS",
    "ControllerSpec",
    "compiled_controllers",
    "compiled_outer_loop",
    "make_controller",
    "register_controller",
]

Build = Callable[[Scenario, str], Controller]
Lower = Callable[[Scenario, str], CompiledOuterLoop]


@dataclass(frozen=True)
class ControllerSpec:
    """One registered controller.

    Attributes
    ----------
    name : str
    build : callable
        ``build(scenario, finger_name) -> Controller``: the law the SciPy route integrates.
    lower : callable or None
        ``lower(scenario, finger_name) -> CompiledOuterLoop``: the same law as the compiled engine runs it
        (any gain schedule at its nodes, `CompiledOuterLoop.schedule`); None: no compiled form.
    """

    name: str
    build: Build
    lower: Lower | None


#: The registered controllers by name.
CONTROLLERS: Registry[ControllerSpec] = Registry("controller")


def register_controller(name: str, *, build: Build, lower: Lower | None) -> ControllerSpec:
    """Register a controller under `name` (replacing any of that name) and return its entry.

    Parameters
    ----------
    name : str
        What users select it by (``--controller``, ``controllers.compare``).
    build : callable
        ``build(scenario, finger_name) -> Controller``.
    lower : callable or None
        ``lower(scenario, finger_name) -> CompiledOuterLoop``, or None if the compiled engine cannot run it.

    Examples
    --------
    A PD with twice the scenario's gains, on both routes:

    >>> from smarthand.control import CompiledOuterLoop, FeedbackLinearized, GainOuterLoop, pd_gain
    >>> spec = register_controller(
    ...     "pd2",
    ...     build=lambda sc, f: FeedbackLinearized("pd2", sc.fingers[f].finger, GainOuterLoop(2 * pd_gain(sc, f)),
    ...                                            sc.gravity),
    ...     lower=lambda sc, f: CompiledOuterLoop.gain(2 * pd_gain(sc, f)),
    ... )
    >>> del CONTROLLERS["pd2"]
    """
    spec = ControllerSpec(name=name, build=build, lower=lower)
    CONTROLLERS.register(name)(spec)
    return spec


def compiled_controllers() -> list[str]:
    """Names of the registered controllers that the compiled engine can run, sorted."""
    return sorted(name for name, spec in CONTROLLERS.items() if spec.lower is not None)


def _check_finger(scenario: Scenario, finger_name: str) -> None:
    if finger_name not in scenario.fingers:
        raise SmarthandError(f"`finger` must be one of {sorted(scenario.fingers)}, got {finger_name!r}")


def make_controller(name: str, scenario: Scenario, finger_name: str) -> Controller:
    """Build the registered controller `name` for one finger of `scenario` (the Python law).

    Parameters
    ----------
    name : str
        A key of `CONTROLLERS`.
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    """
    spec = CONTROLLERS.lookup(name)
    _check_finger(scenario, finger_name)
    return spec.build(scenario, finger_name)


def compiled_outer_loop(name: str, scenario: Scenario, finger_name: str) -> CompiledOuterLoop:
    """The registered controller `name` as the compiled engine runs it.

    Parameters
    ----------
    name : str
        A key of `CONTROLLERS` with a compiled form.
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    """
    spec = CONTROLLERS.lookup(name)
    if spec.lower is None:
        raise SmarthandError(
            f"`controller` {name!r} has no compiled form: run it with simulate_scenario (engine 'scipy')"
        )
    _check_finger(scenario, finger_name)
    return spec.lower(scenario, finger_name)


def _finger(scenario: Scenario, finger_name: str):
    return scenario.fingers[finger_name].finger


def _gravity(scenario: Scenario, finger_name: str) -> tuple[float, float, float]:
    # the model's gravity in the finger's base frame; (0, -g, 0) for a planar finger
    return tuple(float(v) for v in scenario.gravity_vector(finger_name))


def _riccati(scenario: Scenario, finger_name: str, solver: str):
    ric = lqr_riccati(scenario, finger_name, solver=solver)
    if not ric.success:
        what = "integrated" if solver == "dop853" else "solved"
        raise SmarthandError(f"the Riccati equation of finger {finger_name!r} could not be {what}: {ric.message}")
    return ric


def _pid_law(name: str, gains) -> Build:
    def build(scenario: Scenario, finger_name: str) -> Controller:
        f = _finger(scenario, finger_name)
        g = gains(scenario, finger_name)
        return FeedbackLinearized(name, f, PIDOuterLoop(g.kp, g.ki, g.kd, f.n_joints), _gravity(scenario, finger_name))

    return build


def _pid_lowered(gains, *, feedback_linearized: bool = True) -> Lower:
    def lower(scenario: Scenario, finger_name: str) -> CompiledOuterLoop:
        g = gains(scenario, finger_name)
        n = _finger(scenario, finger_name).n_joints
        return CompiledOuterLoop.pid(g.kp, g.ki, g.kd, n, feedback_linearized=feedback_linearized)

    return lower


def _gain_law(name: str, gain) -> Build:
    def build(scenario: Scenario, finger_name: str) -> Controller:
        return FeedbackLinearized(
            name,
            _finger(scenario, finger_name),
            GainOuterLoop(gain(scenario, finger_name)),
            _gravity(scenario, finger_name),
        )

    return build


def _scenario_pid(scenario: Scenario, finger_name: str):
    return scenario.pid


def _torque_pid(scenario: Scenario, finger_name: str):
    return scenario.pid_torque[finger_name]


def _pid_torque(scenario: Scenario, finger_name: str) -> Controller:
    g = _torque_pid(scenario, finger_name)
    kp, ki, kd = (np.asarray(v, dtype=float) for v in (g.kp, g.ki, g.kd))
    return DirectTorque("pid_torque", PIDOuterLoop(kp, ki, kd, _finger(scenario, finger_name).n_joints))


def _lqr(scenario: Scenario, finger_name: str) -> Controller:
    ric = _riccati(scenario, finger_name, "dop853")
    return FeedbackLinearized("lqr", _finger(scenario, finger_name), LQROuterLoop(ric), _gravity(scenario, finger_name))


def _lqr_lowered(scenario: Scenario, finger_name: str) -> CompiledOuterLoop:
    ric = _riccati(scenario, finger_name, "fast")
    return CompiledOuterLoop.schedule(ric.t, *ric.gain_nodes)


register_controller("pid", build=_pid_law("pid", _scenario_pid), lower=_pid_lowered(_scenario_pid))
register_controller("lqr", build=_lqr, lower=_lqr_lowered)
register_controller(
    "lqr_inf",
    build=_gain_law("lqr_inf", lqr_infinite_gain),
    lower=lambda sc, f: CompiledOuterLoop.gain(lqr_infinite_gain(sc, f)),
)
register_controller("pd", build=_gain_law("pd", pd_gain), lower=lambda sc, f: CompiledOuterLoop.gain(pd_gain(sc, f)))
register_controller("pid_torque", build=_pid_torque, lower=_pid_lowered(_torque_pid, feedback_linearized=False))
register_controller("pid_ga", build=_pid_law("pid_ga", tuned_pid_gains), lower=_pid_lowered(tuned_pid_gains))
