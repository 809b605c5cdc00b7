"""Closed-loop simulation of the nonlinear finger dynamics under a controller: the adaptive SciPy route.

The state is ``y = [q, dq, z]`` (joint angles, rates, controller internal
state). The plant is ``M(q) ddq + C(q, dq) + G(q) = tau`` with the
controller's torque; integration is adaptive (`scipy.integrate.solve_ivp`,
DOP853 by default) and the result is sampled on the output grid
(`smarthand.simulation.grid.output_times`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand import _limits
from smarthand._validation import SmarthandError, as_array
from smarthand.control.controllers import Controller, make_controller
from smarthand.dynamics.finger_dynamics import finger_forward_dynamics, gravity_vector
from smarthand.kinematics.reference import JointReference
from smarthand.models.conditions import Disturbance, plant_finger
from smarthand.models.finger import Finger
from smarthand.models.scenario import Scenario
from smarthand.models.scenario_validation import MAX_SAMPLES
from smarthand.models.spatial import SpatialFinger
from smarthand.simulation.grid import output_times
from smarthand.simulation.preparation import run_bytes, scenario_reference
from smarthand.simulation.result import RUNAWAY_TORQUE, SimulationDivergedError, SimulationResult, divergence_message

__all__ = ["simulate", "simulate_scenario"]


def _check_health(
    t: float, q: NDArray[np.float64], dq: NDArray[np.float64], tau: NDArray[np.float64], limit: float
) -> None:
    for name, arr, unit in (("q", q, "rad"), ("dq", dq, "rad/s"), ("tau", tau, "N m")):
        bad = ~np.isfinite(arr) | ((np.abs(arr) > limit) if name == "tau" else False)
        if np.any(bad):
            j = int(np.flatnonzero(bad)[0])
            raise SimulationDivergedError(divergence_message(t, name, j, float(arr[j]), unit, limit))


def simulate(
    finger: Finger | SpatialFinger,
    controller: Controller,
    reference: JointReference,
    *,
    t0: float,
    tf: float,
    q0,
    dq0,
    g: float | ArrayLike,
    dt_out: float = 0.01,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "DOP853",
    finger_name: str | None = None,
    max_torque: float = RUNAWAY_TORQUE,
    torque_limit: float = math.inf,
    disturbance: Disturbance | None = None,
) -> SimulationResult:
    """Simulate the closed loop from ``(q0, dq0)`` over ``[t0, tf]``.

    Parameters
    ----------
    finger : Finger or SpatialFinger
        The plant.
    controller : Controller
    reference : JointReference
        Desired joint motion.
    t0, tf : float
        Time span [s].
    q0, dq0 : array_like, shape (n,)
        Initial joint angles [rad] and rates [rad/s].
    g : float or array_like of shape (3,)
        Gravity acting on the plant: along -y of a planar finger's plane [m/s^2], or the vector in the finger's
        base frame.
    dt_out : float
        Output sampling [s]; ``tf - t0`` need not be a multiple (the last sample is ``tf``).
    rtol, atol : float
        Integrator tolerances.
    method : str
        A `solve_ivp` method.
    finger_name : str, optional
        Name of the finger in the result; default ``finger.name``.
    max_torque : float
        A commanded torque of larger magnitude [N m] is treated as divergence.
    torque_limit : float
        The actuator saturates the commanded torque at this magnitude [N m] (``tau`` records the saturated torque).
    disturbance : Disturbance, optional
        A torque added to every joint's actuator torque.

    Returns
    -------
    SimulationResult
        With ``success`` False and what was integrated if the integrator failed, or stopped after
        `smarthand._limits.MAX_ADAPTIVE_EVALUATIONS` evaluations of the closed loop.

    Raises
    ------
    SimulationDivergedError
        If the state becomes non-finite or the torque exceeds `max_torque`,
        naming the time and the quantity.
    SmarthandError
        If the output samples would need more memory than `smarthand._limits.MAX_RUN_BYTES`, or the disturbance
        makes more than `smarthand._limits.MAX_ADAPTIVE_DISTURBANCE_PERIODS` periods over the horizon.
    """
    n = finger.n_joints
    q0 = as_array(q0, "q0", (n,))
    dq0 = as_array(dq0, "dq0", (n,))
    if not tf > t0:
        raise SmarthandError(f"`tf` must be greater than `t0` = {t0}, got {tf}")
    if not dt_out > 0 or (tf - t0) / dt_out > MAX_SAMPLES:
        raise SmarthandError(f"`dt_out` must be > 0 and give at most {MAX_SAMPLES:.0e} samples [s], got {dt_out}")
    nz = controller.n_internal
    if isinstance(torque_limit, bool) or not isinstance(torque_limit, (int, float)) or not torque_limit > 0:
        raise SmarthandError(f"`torque_limit` must be a positive number or inf [N m], got {torque_limit!r}")
    if disturbance is not None and not isinstance(disturbance, Disturbance):
        raise SmarthandError(f"`disturbance` must be a Disturbance or None, got {type(disturbance).__name__}")
    d = disturbance or Disturbance()
    samples = int((tf - t0) / dt_out) + 2
    if run_bytes(n, stages=0, samples=samples, adaptive=True) > _limits.MAX_RUN_BYTES:
        per = run_bytes(n, stages=0, samples=1, adaptive=True)
        raise SmarthandError(
            f"`dt_out` = {dt_out:g} s gives {samples} output samples, which would need about "
            f"{samples * per / 2**30:.3g} GiB on the SciPy route, more than the {_limits.MAX_RUN_BYTES / 2**30:g} GiB "
            f"allowed (the limit MAX_RUN_BYTES): at least {(tf - t0) * per / _limits.MAX_RUN_BYTES:.3g} s"
        )
    periods = d.frequency * (tf - t0)
    if d.amplitude > 0 and periods > _limits.MAX_ADAPTIVE_DISTURBANCE_PERIODS:
        raise SmarthandError(
            f"conditions.disturbance.frequency: {d.frequency:g} Hz makes {periods:.4g} periods over the "
            f"{tf - t0:g} s motion; the adaptive SciPy route resolves at most "
            f"{_limits.MAX_ADAPTIVE_DISTURBANCE_PERIODS} (the limit MAX_ADAPTIVE_DISTURBANCE_PERIODS; about 150 "
            f"evaluations each), so at most {_limits.MAX_ADAPTIVE_DISTURBANCE_PERIODS / (tf - t0):.4g} Hz: use the "
            f"compiled engine with a step of at most "
            f"{1.0 / (_limits.MIN_STEPS_PER_DISTURBANCE_PERIOD * d.frequency):.3g} s, or a lower frequency"
        )
    gravity = gravity_vector(g)
    budget = _limits.MAX_ADAPTIVE_EVALUATIONS
    evaluations = [0, math.inf]  # the count, and the end of the step after which it went over the budget

    def dist(t: float) -> float:
        return d.constant + d.amplitude * math.sin(2 * math.pi * d.frequency * t)

    def over_budget(t: float, y: NDArray[np.float64]) -> float:
        # a terminal event: 1 within the budget; first called past it at the end of a step, which it then
        # marks as its root (the root finding that follows sees stop - t >= 0 over that step)
        if evaluations[0] > budget and evaluations[1] == math.inf:
            evaluations[1] = t
        return evaluations[1] - t if evaluations[1] < math.inf else 1.0

    over_budget.terminal = True  # type: ignore[attr-defined]

    def rhs(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        evaluations[0] += 1
        q, dq, z = y[:n], y[n : 2 * n], y[2 * n :]
        ref = tuple(r for r in reference(t))
        tau = controller.torque(t, q, dq, ref, z)
        _check_health(t, q, dq, tau, max_torque)
        ddq = finger_forward_dynamics(
            finger, q, dq, np.clip(tau, -torque_limit, torque_limit) + dist(t), gravity=gravity
        )
        return np.concatenate([dq, ddq, controller.internal_rate(t, q, dq, ref, z)])

    from scipy.integrate import solve_ivp  # here, not at import: the compiled route never loads it (0.5 s)

    t_out = output_times(t0, tf, dt_out)
    y0 = np.concatenate([q0, dq0, np.zeros(nz)])
    sol = solve_ivp(
        rhs, (t0, tf), y0, method=method, rtol=rtol, atol=atol, t_eval=t_out, dense_output=False, events=over_budget
    )
    success, message = bool(sol.success), str(sol.message)
    if sol.status == 1:  # the budget ran out
        success = False
        message = (
            f"stopped at t = {sol.t_events[0][0]:.6g} s after {evaluations[0]} evaluations of the closed loop, "
            f"more than the {budget} allowed (the limit MAX_ADAPTIVE_EVALUATIONS): the adaptive route cannot "
            "resolve this closed loop in reasonable time (a stiff gain or a fast disturbance); use the compiled "
            "engine"
        )
    if not success:
        # keep what was integrated (possibly nothing); the result reports the failure
        t_out = np.asarray(sol.t, dtype=float)
    Y = np.asarray(sol.y, dtype=float).reshape(len(y0), len(t_out)).T
    q, dq, z = Y[:, :n], Y[:, n : 2 * n], Y[:, 2 * n :]
    q_des, dq_des, ddq_des = reference(t_out)
    tau = np.array(
        [controller.torque(t, q[i], dq[i], (q_des[i], dq_des[i], ddq_des[i]), z[i]) for i, t in enumerate(t_out)]
    )
    return SimulationResult(
        finger=finger_name or finger.name,
        controller=controller.name,
        t=t_out,
        q_des=q_des,
        dq_des=dq_des,
        q=q,
        dq=dq,
        tau=np.clip(tau.reshape(len(t_out), n), -torque_limit, torque_limit),
        success=success,
        message=message,
        nfev=int(sol.nfev),
    )


def simulate_scenario(
    scenario: Scenario,
    finger_name: str,
    controller_name: str,
    *,
    reference: JointReference | None = None,
    ik: str | None = None,
    dt_out: float | None = None,
) -> SimulationResult:
    """Run one finger of `scenario` under a registered controller, on the adaptive SciPy route (`simulate`).

    The scenario's conditions apply: the plant carries its model error, the
    actuator its torque limit, and the disturbance adds to the torque.
    Sampled-data control (and the noise, rate limits and delays it carries)
    is the compiled engine's (`smarthand.simulation.compiled.simulate_compiled`).

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    controller_name : str
        A key of `smarthand.control.CONTROLLERS`.
    reference : JointReference, optional
        Reuse an already built reference.
    ik : str, optional
        Inverse-kinematics method of the desired trajectory; default the finger's ``ik``.
    dt_out : float, optional
        Output sampling [s]; default ``scenario.dt_out``.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SmarthandError
        If the scenario's control is sampled (``conditions.control.rate > 0``).
    SimulationDivergedError
        If the state becomes non-finite or the torque runs away.

    Examples
    --------
    The paper's thumb under PID, with its motion shortened to 5 s; the error starts large
    (the finger starts at ``q = 0``) and has nearly vanished at the end:

    >>> import dataclasses, smarthand as sh
    >>> from smarthand.simulation import simulate_scenario
    >>> short = dataclasses.replace(sh.default_scenario(), tf=5.0)
    >>> run = simulate_scenario(short, "thumb", "pid")
    >>> run.success, run.q.shape            # 5 s every 10 ms, two joints
    (True, (501, 2))
    >>> run.e[[0, -1]].round(2)             # first and last error [rad]
    array([[ 1.56, -1.04],
           [ 0.02, -0.02]])
    """
    cond = scenario.conditions
    if cond.control.rate > 0:
        raise SmarthandError(
            "conditions.control.rate: sampled-data control (with its noise, rate limits and delay) is simulated "
            f"by the compiled engine only (engine 'compiled'), got {cond.control.rate:g} Hz"
        )
    controller = make_controller(controller_name, scenario, finger_name)
    setup = scenario.fingers[finger_name]
    ref = reference if reference is not None else scenario_reference(scenario, finger_name, ik=ik)
    return simulate(
        plant_finger(setup.finger, cond.model),
        controller,
        ref,
        t0=scenario.t0,
        tf=scenario.tf,
        q0=setup.initial_q,
        dq0=setup.initial_dq,
        g=scenario.gravity_vector(finger_name),
        dt_out=dt_out or scenario.dt_out,
        rtol=scenario.rtol,
        atol=scenario.atol,
        finger_name=finger_name,
        torque_limit=cond.actuator.torque_limit,
        disturbance=cond.disturbance,
    )
