"""Shared by the C-export tests: the generated controllers built once per session, and a sampled-data loop.

`sampled_loop` is the closed loop a microcontroller runs: every control period ``dt`` the controller is
called once with the measured state and the desired motion, and its torque is held over the period while
smarthand's plant, :math:`M(q)\\ddot q + C + G = \\tau` (the generated, compiled dynamics of
`smarthand.dynamics.codegen`), is integrated by one RK4 step. The same loop runs the C controller and the
Python one, so any difference between their closed loops is the controllers'.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from smarthand.control import make_controller
from smarthand.control.laws import FeedbackLinearized, LQROuterLoop
from smarthand.dynamics.codegen import compiled_dynamics, dynamics_parameters
from smarthand.export.c_build import build_shared_library, load_controller
from smarthand.export.c_code import export_c
from smarthand.export.gain_table import gain_schedule_table
from smarthand.simulation import scenario_reference

#: The control period of the closed loops [s] (1 kHz, the realistic preset's rate).
DT = 1e-3


@dataclass(frozen=True)
class LoopRun:
    """A sampled-data closed loop: ``t`` (K + 1,) [s]; ``q``, ``e``, ``tau`` (K + 1, n) [rad, rad, N m]."""

    t: np.ndarray
    q: np.ndarray
    e: np.ndarray
    tau: np.ndarray


def python_law(scenario, finger_name, controller, *, gain_tol=None):
    """The package's Python law for `controller`; for ``lqr`` on the table the C holds (same nodes)."""
    if controller != "lqr":
        return make_controller(controller, scenario, finger_name)
    table = gain_schedule_table(scenario, finger_name, tol=gain_tol)
    return FeedbackLinearized("lqr", scenario.fingers[finger_name].finger, LQROuterLoop(table), scenario.gravity)


def python_step(law, dt):
    """`law` as a sampled controller: torque from the integral so far, then ``z += dt * e`` (as the C)."""
    z = np.zeros(law.n_internal)

    def step(t, q, dq, q_des, dq_des, ddq_des):
        ref = (q_des, dq_des, ddq_des)
        tau = law.torque(t, q, dq, ref, z)
        z[:] = z + dt * law.internal_rate(t, q, dq, ref, z)
        return tau

    return step


def c_step(controller, dt):
    """A `CController` as a sampled controller (its state initialised first)."""
    controller.init()

    def step(t, q, dq, q_des, dq_des, ddq_des):
        return controller.step(t, dt, q, dq, q_des, dq_des, ddq_des)

    return step


def sampled_loop(scenario, finger_name, step, *, dt=DT) -> LoopRun:
    """Run `step` (``step(t, q, dq, q_des, dq_des, ddq_des) -> tau``) every `dt` over ``[t0, tf]`` on the plant."""
    setup = scenario.fingers[finger_name]
    finger = setup.finger
    n = finger.n_joints
    steps = int(round((scenario.tf - scenario.t0) / dt))
    ts = scenario.t0 + dt * np.arange(steps + 1)
    qd, dqd, ddqd = scenario_reference(scenario, finger_name)(ts)
    mass_matrix_and_bias = compiled_dynamics(n).mass_matrix_and_bias
    p = dynamics_parameters(finger, g=scenario.gravity)
    M = np.empty((n, n))
    N = np.empty(n)

    def f(q, dq, tau):
        mass_matrix_and_bias(q, dq, p, M, N)
        return dq, np.linalg.solve(M, tau - N)

    q = np.array(setup.initial_q, dtype=float)
    dq = np.array(setup.initial_dq, dtype=float)
    Q = np.empty((steps + 1, n))
    TAU = np.empty((steps + 1, n))
    for k in range(steps + 1):
        Q[k] = q
        tau = np.asarray(step(ts[k], q.copy(), dq.copy(), qd[k], dqd[k], ddqd[k]), dtype=float)
        TAU[k] = tau
        if k == steps:
            break
        k1q, k1v = f(q, dq, tau)
        k2q, k2v = f(q + 0.5 * dt * k1q, dq + 0.5 * dt * k1v, tau)
        k3q, k3v = f(q + 0.5 * dt * k2q, dq + 0.5 * dt * k2v, tau)
        k4q, k4v = f(q + dt * k3q, dq + dt * k3v, tau)
        q = q + (dt / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
        dq = dq + (dt / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return LoopRun(t=ts, q=Q, e=qd - Q, tau=TAU)


class Built:
    """The generated controllers, each compiled once into `directory` and loaded through ctypes."""

    def __init__(self, scenario, directory) -> None:
        self.scenario = scenario
        self.directory = directory
        self._cache: dict = {}

    def get(self, finger_name, controller, precision="float64", gain_tol=None):
        key = (finger_name, controller, precision, gain_tol)
        if key not in self._cache:
            ex = export_c(self.scenario, finger_name, controller, precision=precision, gain_tol=gain_tol)
            sub = self.directory / "_".join(str(k) for k in key)
            self._cache[key] = load_controller(build_shared_library(ex, sub), ex)
        return self._cache[key]
