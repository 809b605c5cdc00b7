"""Closed-loop simulation of the nonlinear finger dynamics under a controller.

The state is ``y = [q, dq, z]`` (joint angles, rates, controller internal
state). The plant is ``M(q) ddq + C(q, dq) + G(q) = tau`` with the
controller's torque; integration is adaptive (`scipy.integrate.solve_ivp`,
DOP853 by default) and the result is sampled on a uniform output grid from
the integrator's dense output.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from smarthand._validation import SmarthandError, as_array
from smarthand.control.controllers import CONTROLLERS, Controller, make_controller
from smarthand.dynamics.numeric import forward_dynamics
from smarthand.kinematics.ik.base import IK_METHODS, IKSolver, make_ik_solver
from smarthand.kinematics.reference import JointReference, PathOutsideWorkspaceError, joint_reference
from smarthand.kinematics.workspace import unreachable_targets
from smarthand.models.conditions import Disturbance, plant_finger
from smarthand.models.finger import Finger
from smarthand.models.scenario import MAX_SAMPLES, FingerSetup, Scenario, ScenarioError, load_scenario
from smarthand.trajectory.cubic import cubic_trajectory

__all__ = [
    "SimulationDivergedError",
    "SimulationResult",
    "check_reachability",
    "reachability_errors",
    "scenario_ik_solver",
    "scenario_reference",
    "simulate",
    "simulate_scenario",
    "validated_scenario",
]


#: Torques above this magnitude [N m] mean the closed loop has run away (a finger's are ~1e-2 N m).
RUNAWAY_TORQUE = 1e3


class SimulationDivergedError(SmarthandError):
    """The closed loop produced a non-finite state or a runaway torque."""


def _check_health(
    t: float, q: NDArray[np.float64], dq: NDArray[np.float64], tau: NDArray[np.float64], limit: float
) -> None:
    for name, arr, unit in (("q", q, "rad"), ("dq", dq, "rad/s"), ("tau", tau, "N m")):
        bad = ~np.isfinite(arr) | ((np.abs(arr) > limit) if name == "tau" else False)
        if np.any(bad):
            j = int(np.flatnonzero(bad)[0])
            what = "non-finite" if not np.isfinite(arr[j]) else f"above {limit:g} {unit} in magnitude"
            raise SimulationDivergedError(
                f"the simulation diverged at t = {t:.6g} s: {name}_{j + 1} = {arr[j]:.6g} {unit} is {what}"
            )


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run, sampled on a uniform grid.

    Attributes
    ----------
    finger : str
        Finger name.
    controller : str
        Controller name.
    t : ndarray, shape (m,)
        Sample times [s].
    q_des, dq_des : ndarray, shape (m, n)
        Desired joint angles [rad] and rates [rad/s].
    q, dq : ndarray, shape (m, n)
        Actual joint angles [rad] and rates [rad/s].
    tau : ndarray, shape (m, n)
        Applied torques [N m].
    success : bool
        Whether the integrator reached the end time.
    message : str
        The integrator's message.
    nfev : int
        Number of right-hand-side evaluations.
    """

    finger: str
    controller: str
    t: NDArray[np.float64]
    q_des: NDArray[np.float64]
    dq_des: NDArray[np.float64]
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    tau: NDArray[np.float64]
    success: bool
    message: str
    nfev: int
    info: dict = field(default_factory=dict)

    @property
    def e(self) -> NDArray[np.float64]:
        """Tracking error ``q_des - q`` [rad], shape (m, n) (eq. 28)."""
        return self.q_des - self.q

    @property
    def de(self) -> NDArray[np.float64]:
        """Error rate ``dq_des - dq`` [rad/s], shape (m, n)."""
        return self.dq_des - self.dq


def simulate(
    finger: Finger,
    controller: Controller,
    reference: JointReference,
    *,
    t0: float,
    tf: float,
    q0,
    dq0,
    g: float,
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
    finger : Finger
        The plant.
    controller : Controller
    reference : JointReference
        Desired joint motion.
    t0, tf : float
        Time span [s].
    q0, dq0 : array_like, shape (n,)
        Initial joint angles [rad] and rates [rad/s].
    g : float
        Gravity acting on the plant [m/s^2].
    dt_out : float
        Output sampling [s]; ``tf - t0`` need not be a multiple (the last sample is ``tf``).
    rtol, atol : float
        Integrator tolerances.
    method : str
        A `solve_ivp` method.
    max_torque : float
        A commanded torque of larger magnitude [N m] is treated as divergence.
    torque_limit : float
        The actuator saturates the commanded torque at this magnitude [N m] (``tau`` records the saturated torque).
    disturbance : Disturbance, optional
        A torque added to every joint's actuator torque.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationDivergedError
        If the state becomes non-finite or the torque exceeds `max_torque`,
        naming the time and the quantity.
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

    def dist(t: float) -> float:
        return d.constant + d.amplitude * math.sin(2 * math.pi * d.frequency * t)

    def rhs(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        q, dq, z = y[:n], y[n : 2 * n], y[2 * n :]
        ref = tuple(r for r in reference(t))
        tau = controller.torque(t, q, dq, ref, z)
        _check_health(t, q, dq, tau, max_torque)
        ddq = forward_dynamics(finger, q, dq, np.clip(tau, -torque_limit, torque_limit) + dist(t), g=g)
        return np.concatenate([dq, ddq, controller.internal_rate(t, q, dq, ref, z)])

    steps = int(np.floor((tf - t0) / dt_out + 1e-9))
    t_out = t0 + dt_out * np.arange(steps + 1)
    if t_out[-1] < tf - 1e-12 * max(1.0, abs(tf)):
        t_out = np.append(t_out, tf)
    t_out[-1] = min(t_out[-1], tf)
    y0 = np.concatenate([q0, dq0, np.zeros(nz)])
    sol = solve_ivp(rhs, (t0, tf), y0, method=method, rtol=rtol, atol=atol, t_eval=t_out, dense_output=False)
    if not sol.success:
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
        success=bool(sol.success),
        message=str(sol.message),
        nfev=int(sol.nfev),
    )


def reachability_errors(
    fingers: dict[str, FingerSetup], t0: float, tf: float, hybrid_ik: str, *, samples: int = 201
) -> list[str]:
    """What no configuration inside the joint limits reaches, and unusable IK method names, with key paths.

    Parameters
    ----------
    fingers : dict of str to FingerSetup
    t0, tf : float
        Time span of the desired paths [s].
    hybrid_ik : str
        The ``ik.hybrid`` method (or ``"none"``).
    samples : int
        Points along each path at which reachability is checked.

    Returns
    -------
    list of str
        One ``"key: message"`` line per problem (empty if none).
    """
    errors = []
    try:
        cubic_trajectory(t0, (0.0, 0.0), (0.0, 0.0), tf, (0.0, 0.0), (0.0, 0.0))
    except SmarthandError as exc:  # a span too short for the cubic (e.g. tf = 2e-299 s): no path can be checked
        return [f"simulation.tf: {exc}"]
    if hybrid_ik != "none" and hybrid_ik not in IK_METHODS:
        errors.append(f"ik.hybrid: must be one of {sorted(IK_METHODS)} or 'none', got {hybrid_ik!r}")
    for name, setup in fingers.items():
        f, spec = setup.finger, setup.path
        if setup.ik not in IK_METHODS:
            errors.append(f"fingers.{name}.ik: must be one of {sorted(IK_METHODS)}, got {setup.ik!r}")
        elif setup.ik == "analytic" and (f.n_joints != 2 or f.n_independent != 2):
            errors.append(f"fingers.{name}.ik: 'analytic' needs a two-link finger without coupling; use 'newton'")
        ends_ok = True
        for key in ("start", "end"):
            p = np.asarray(getattr(spec, key), dtype=float)
            if unreachable_targets(f, p[None])[0]:
                ends_ok = False
                dist = float(np.linalg.norm(p - np.asarray(f.base)))
                errors.append(
                    f"fingers.{name}.trajectory.{key}: target {p.tolist()} m is outside the joint-limited workspace "
                    f"of finger {name!r} (distance {dist:.4g} m from its base, reach {f.reach:.4g} m)"
                )
        if ends_ok:
            path = cubic_trajectory(t0, spec.start, spec.start_velocity, tf, spec.end, spec.end_velocity)
            t = np.linspace(t0, tf, samples)
            p = path.evaluate(t)[0]
            bad = np.flatnonzero(unreachable_targets(f, p))
            if len(bad):
                i = bad[0]
                errors.append(
                    f"fingers.{name}.trajectory: the desired path leaves the joint-limited workspace of finger "
                    f"{name!r} at t = {t[i]:.4g} s, p = {np.round(p[i], 6).tolist()} m"
                )
    return errors


def check_reachability(scenario: Scenario, *, samples: int = 201) -> None:
    """Check every finger's targets, and its straight desired path, against its joint-limited workspace.

    Raises
    ------
    ScenarioError
        Naming the key of every unreachable target (``fingers.<name>.trajectory.start``),
        of every path that leaves the workspace part-way (``fingers.<name>.trajectory``),
        of every unusable IK method name and of every unknown controller in ``controllers.compare``.
    """
    errors = reachability_errors(scenario.fingers, scenario.t0, scenario.tf, scenario.hybrid_ik, samples=samples)
    errors += _controller_errors(scenario.compare)
    if errors:
        raise ScenarioError(errors)


def validated_scenario(path: str | None = None, *, preset: str = "paper") -> Scenario:
    """The preset's scenario (default the paper's), or `path` merged over it, validated as a whole before any work.

    Every problem is reported at once: those of the file's values and, for the
    fingers that did validate, unreachable targets and paths.

    Raises
    ------
    ScenarioError
    """
    try:
        scenario = load_scenario(path, preset=preset)
    except ScenarioError as exc:
        d = exc.draft
        with np.errstate(all="ignore"):  # absurd sizes are reported by key below, not as NumPy warnings
            extra = [] if d is None else reachability_errors(d["fingers"], d["t0"], d["tf"], d["hybrid_ik"])
        extra += [] if d is None else _controller_errors(d["compare"])
        raise ScenarioError(exc.errors + extra) from None
    with np.errstate(all="ignore"):
        check_reachability(scenario)
    return scenario


def _controller_errors(names) -> list[str]:
    return [
        f"controllers.compare[{i}]: must be one of {sorted(CONTROLLERS)}, got {name!r}"
        for i, name in enumerate(names)
        if name not in CONTROLLERS
    ]


def scenario_ik_solver(scenario: Scenario, finger_name: str, method: str | None = None) -> IKSolver:
    """Build one finger's inverse-kinematics solver with the scenario's options for that method.

    Parameters
    ----------
    method : str, optional
        Default: the finger's ``ik`` key. Options come from ``ik.<method>``
        (``seed`` is passed as ``rng``).

    Raises
    ------
    ScenarioError
        Naming the key when the method is unknown or an option is refused.
    """
    where = f"fingers.{finger_name}.ik" if method is None else "`method`"
    method = scenario.fingers[finger_name].ik if method is None else method
    if method not in IK_METHODS:
        raise ScenarioError([f"{where}: must be one of {sorted(IK_METHODS)}, got {method!r}"])
    opts = dict(scenario.ik_options.get(method, {}))
    if "seed" in opts:
        opts["rng"] = opts.pop("seed")
    try:
        return make_ik_solver(method, scenario.fingers[finger_name].finger, **opts)
    except (TypeError, SmarthandError) as exc:
        raise ScenarioError([f"ik.{method} (inverse kinematics of finger {finger_name!r}): {exc}"]) from None


def scenario_reference(scenario: Scenario, finger_name: str, *, ik: str | None = None) -> JointReference:
    """The desired joint motion of one finger of `scenario` (cubic path + inverse kinematics).

    Raises
    ------
    ScenarioError
        If the path leaves the joint-limited workspace (naming ``fingers.<name>.trajectory``).
    """
    setup = scenario.fingers[finger_name]
    p = setup.path
    path = cubic_trajectory(scenario.t0, p.start, p.start_velocity, scenario.tf, p.end, p.end_velocity)
    solver = scenario_ik_solver(scenario, finger_name, ik)
    try:
        return joint_reference(setup.finger, path, solver=solver)
    except PathOutsideWorkspaceError as exc:
        raise ScenarioError([f"fingers.{finger_name}.trajectory: {exc}"]) from None


def simulate_scenario(
    scenario: Scenario,
    finger_name: str,
    controller_name: str,
    *,
    reference: JointReference | None = None,
    ik: str | None = None,
    dt_out: float | None = None,
) -> SimulationResult:
    """Run one finger of `scenario` under a registered controller.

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

    The scenario's conditions apply: the plant carries its model error, the
    actuator its torque limit, and the disturbance adds to the torque.
    Sampled-data control (and the noise, rate limits and delays it carries)
    is the compiled engine's (`smarthand.simulation.compiled.simulate_compiled`).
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
        g=scenario.gravity,
        dt_out=dt_out or scenario.dt_out,
        rtol=scenario.rtol,
        atol=scenario.atol,
        finger_name=finger_name,
        torque_limit=cond.actuator.torque_limit,
        disturbance=cond.disturbance,
    )
