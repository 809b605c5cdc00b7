r"""One closed loop in the compiled engine: fixed-step RK4 in Numba (`simulate_compiled`).

The adaptive SciPy route (`smarthand.simulation.simulate_scenario`) stays the
accuracy reference; this engine runs the same closed loop — plant
:math:`M(q)\ddot q + N(q, \dot q) = \tau`, feedback-linearized torque
:math:`\tau = M(q)(\ddot q_d - u) + N(q, \dot q)`, outer loop ``u`` — with the
classical four-stage Runge-Kutta method on a fixed grid, entirely in compiled
code:

* **Dynamics**: generated from the symbolic Lagrangian (`smarthand.dynamics.codegen`),
  compiled once and cached on disk together with the loop kernels (`kernel_module`).
* **Step**: ``dt`` (default 1 ms), shortened where needed so that every output
  time is a step time (`smarthand.simulation.grid`).
* **Controller**: the registered controller's compiled form
  (`smarthand.control.compiled_outer_loop`), a linear outer loop
  :math:`u = -K(t)[e; \dot e] - K_I z`, :math:`\dot z = e`, with :math:`K(t)`
  (the LQR's from the fast Riccati solver) and the reference given by the nodes
  of their quintic Hermite interpolants and evaluated inside the loop at every
  stage time ``t_k, (t_k + t_{k+1})/2, t_{k+1}``, so the loop does no inverse
  kinematics and no Riccati work, and no table of the stage times is built.
* **Controller sampling**: with ``sampling="stage"`` (default) the controller
  is evaluated at every RK4 stage, at the stage's time and state: RK4 then
  integrates the continuous-time closed loop to fourth order, which is what
  the SciPy route integrates. With ``sampling="zoh"`` the torque is computed
  once per step from the state at the step's start and held over the step (a
  digital controller sampled every step, without computation delay; the PID
  integral accumulates the sampled error). ZOH is a different closed loop:
  it converges to the continuous one only to first order in ``dt``.
* **Realistic conditions** (`smarthand.models.conditions`, the scenario's by
  default): sampled-data control at ``conditions.control.rate`` with a delay
  (the step is shortened to divide the control period and the output
  sampling), sensor noise, torque and rate limits, a disturbance torque, and
  a plant with model error. A run without any of them runs the ideal kernel,
  compiled without their code.
* **Divergence**: a non-finite ``q`` or ``dq`` or a torque beyond
  ``max_torque`` stops the run; `simulate_compiled` raises
  `SimulationDivergedError` naming the time and the quantity, as the SciPy
  route does, and `simulate_batch` marks the run failed with that message.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError
from smarthand.control.controllers import CONTROLLERS, compiled_outer_loop
from smarthand.control.laws import CompiledOuterLoop
from smarthand.dynamics.finger_dynamics import engine_parameters
from smarthand.dynamics.torque_bound import torque_bound
from smarthand.kinematics.reference import JointReference
from smarthand.models.conditions import Conditions
from smarthand.models.finger import Finger
from smarthand.models.scenario import Scenario
from smarthand.simulation.compiled.kernel_module import kernels
from smarthand.simulation.compiled.layout import condition_vector, kernel_conditions_active, plant_vector
from smarthand.simulation.grid import StepGrid, check_positive, control_step, run_step_grid
from smarthand.simulation.preparation import check_compiled_run, scenario_reference, transient_rate
from smarthand.simulation.result import RUNAWAY_TORQUE, SimulationDivergedError, SimulationResult, divergence_message

__all__ = ["SAMPLING_MODES", "compiled_result", "reference_nodes", "simulate_compiled"]

#: How the controller is sampled within a step (see the module docstring).
SAMPLING_MODES = ("stage", "zoh")

_FAILED = {1: ("q", "rad"), 2: ("dq", "rad/s"), 3: ("tau", "N m")}


def failure_message(fail: NDArray[np.float64], max_torque: float) -> str:
    """The divergence message of a kernel's failure record.

    Parameters
    ----------
    fail : ndarray, shape (4,)
        ``[code, t, joint, value]``: code 1 (``q`` non-finite), 2 (``dq`` non-finite) or 3 (``tau``
        non-finite or beyond `max_torque`), the time [s], the joint index and the offending value.
    max_torque : float
        The run's divergence threshold on the commanded torque [N m], quoted in the message.

    Returns
    -------
    str
    """
    code, t, j, value = int(fail[0]), float(fail[1]), int(fail[2]), float(fail[3])
    name, unit = _FAILED[code]
    return divergence_message(t, name, j, value, unit, max_torque)


def check_sampling(sampling: str) -> bool:
    """Whether `sampling` is zero-order hold; a `SmarthandError` unless it is one of `SAMPLING_MODES`.

    Parameters
    ----------
    sampling : {"stage", "zoh"}
        The controller sampling asked for.

    Returns
    -------
    bool
    """
    if sampling not in SAMPLING_MODES:
        raise SmarthandError(f"`sampling` must be one of {list(SAMPLING_MODES)}, got {sampling!r}")
    return sampling == "zoh"


def check_conditions(conditions: Conditions | None, scenario: Scenario, name: str) -> Conditions:
    """`conditions`, or the scenario's when None; a `SmarthandError` if it is neither a `Conditions` nor None.

    Parameters
    ----------
    conditions : Conditions or None
    scenario : Scenario
        Whose conditions stand in for None.
    name : str
        The argument's name, for errors.

    Returns
    -------
    Conditions
    """
    if conditions is None:
        return scenario.conditions
    if not isinstance(conditions, Conditions):
        raise SmarthandError(f"`{name}` must be a Conditions or None, got {type(conditions).__name__}")
    return conditions


def check_finger(scenario: Scenario, finger_name: str, name: str = "finger") -> None:
    """A one-line error (`SmarthandError`) unless `finger_name` is a finger of `scenario`.

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        The name to check against the keys of ``scenario.fingers``.
    name : str
        The argument's name, for errors.
    """
    if finger_name not in scenario.fingers:
        raise SmarthandError(f"`{name}` must be one of {sorted(scenario.fingers)}, got {finger_name!r}")


def reference_nodes(reference: JointReference | Callable, grid: StepGrid) -> tuple[NDArray[np.float64], ...]:
    """The nodes of the quintic Hermite interpolant from which the kernels evaluate the desired motion.

    A `JointReference`'s own (`JointReference.node_values`); any other callable ``t -> (q_d, dq_d, ddq_d)``
    is called once on the grid's stage times, which become the nodes: the loop then reads its values there
    exactly.

    Parameters
    ----------
    reference : JointReference or callable
    grid : StepGrid

    Returns
    -------
    t, q_d, dq_d, ddq_d : ndarray, shapes (m,), (m, n)
        Node times [s] and the desired motion there [rad, rad/s, rad/s^2], C-contiguous.
    """
    if isinstance(reference, JointReference):
        return reference.node_values
    t = grid.stage_times
    return (t, *(np.ascontiguousarray(np.asarray(a, dtype=float).reshape(len(t), -1)) for a in reference(t)))


def compiled_result(
    finger: str, controller: str, grid: StepGrid, reference: JointReference | Callable, q, dq, tau, sampling: str
) -> SimulationResult:
    """The `SimulationResult` of a compiled run that reached tf.

    Parameters
    ----------
    finger, controller : str
        Names.
    grid : StepGrid
    reference : JointReference or callable
        The run's desired motion.
    q, dq, tau : ndarray, shape (m, n)
        The recorded output samples [rad, rad/s, N m].
    sampling : str
        The controller sampling used.
    """
    N = grid.n_steps
    q_des, dq_des, _ = reference(grid.ts[grid.out_steps])  # the output steps' times, as the loop has them
    return SimulationResult(
        finger=finger,
        controller=controller,
        t=grid.t_out.copy(),
        q_des=q_des,
        dq_des=dq_des,
        q=q,
        dq=dq,
        tau=tau,
        success=True,
        message=f"RK4 reached tf in {N} steps of {grid.step:.6g} s",
        nfev=4 * N + 1,
        info={
            "engine": "compiled",
            "integrator": "rk4",
            "step_s": grid.step,
            "first_step_s": float(grid.ts[1] - grid.ts[0]),  # shorter on a grid graded over the transient
            "steps": N,
            "sampling": sampling,
        },
    )


@dataclass(frozen=True)
class PreparedRun:
    """Everything the kernel needs for one run (also used by the benchmarks to time the loop alone).

    Attributes
    ----------
    n : int
    grid : StepGrid
    reference : JointReference or callable
        The desired motion.
    ref_nodes : tuple of ndarray
        The nodes the kernel evaluates it from (`reference_nodes`).
    outer : CompiledOuterLoop
    y0 : ndarray, shape (3n,)
        Initial ``[q, dq, z]``.
    pp, pm : ndarray, shape (P,)
        (P = 4n + 1 planar, 28n + 3 spatial: `smarthand.dynamics.finger_dynamics.engine_parameters`)
        Parameters of the plant and of the controller's model.
    tb : ndarray, shape (2,)
        The model's torque bound (`smarthand.dynamics.torque_bound`), by which the ideal kernel checks
        ``max_torque`` where it does not evaluate the dynamics.
    same : bool
        Whether they are equal (then the ideal kernel evaluates the dynamics only at the output samples).
    zoh : bool
    max_torque : float
    cond : ndarray, shape (len(Cond),)
    kernels : module
        The kernel module (ideal, or with the conditions compiled in).
    """

    n: int
    grid: StepGrid
    reference: JointReference | Callable
    ref_nodes: tuple
    outer: CompiledOuterLoop
    y0: NDArray[np.float64]
    pp: NDArray[np.float64]
    pm: NDArray[np.float64]
    tb: NDArray[np.float64]
    same: bool
    zoh: bool
    max_torque: float
    cond: NDArray[np.float64]
    kernels: ModuleType

    def run(self) -> tuple:
        """``(code, q, dq, tau, e, fail)`` of the compiled run."""
        m = len(self.grid.t_out)
        q, dq, tau, e = (np.empty((m, self.n)) for _ in range(4))
        fail = np.zeros(4)
        rt, rV, rdV, rddV = self.ref_nodes
        kt, kV, kdV, kddV = self.outer.gain_nodes()
        code = self.kernels.run(
            ts=self.grid.ts,
            out_steps=self.grid.out_steps,
            y0=self.y0,
            pp=self.pp,
            pm=self.pm,
            tb=self.tb,
            same=self.same,
            rt=rt,
            rV=rV,
            rdV=rdV,
            rddV=rddV,
            kt=kt,
            kV=kV,
            kdV=kdV,
            kddV=kddV,
            ki=self.outer.K_I,
            nz=self.outer.n_internal,
            max_torque=self.max_torque,
            zoh=self.zoh,
            cond=self.cond,
            q_out=q,
            dq_out=dq,
            tau_out=tau,
            e_out=e,
            fail=fail,
        )
        return code, q, dq, tau, e, fail


def prepare_run(
    scenario: Scenario,
    finger_name: str,
    controller_name: str,
    *,
    dt: float,
    reference: JointReference | None,
    ik: str | None,
    dt_out: float | None,
    sampling: str,
    plant: Finger | ArrayLike | None,
    plant_gravity: float | None,
    max_torque: float,
    conditions: Conditions | None,
    dt_initial: float | None = None,
) -> PreparedRun:
    """Validate the arguments of `simulate_compiled` and build its `PreparedRun`.

    The parameters are those of `simulate_compiled`, all given (none has a default here).

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    controller_name : str
        A key of `smarthand.control.CONTROLLERS` with a compiled form.
    dt : float
        Largest RK4 step [s].
    reference : JointReference or None
        An already built reference; None: built from the scenario.
    ik : str or None
        Inverse-kinematics method of the desired trajectory; None: the finger's ``ik``.
    dt_out : float or None
        Output sampling [s]; None: ``scenario.dt_out``.
    sampling : {"stage", "zoh"}
        Controller sampling.
    plant : Finger, SpatialFinger, array_like of shape (P,) or None
        The simulated plant; None: the scenario's finger under ``conditions.model`` error.
    plant_gravity : float or None
        Gravity's magnitude on a finger plant [m/s^2], along the finger's ``gravity_direction``; None: the
        scenario's.
    max_torque : float
        A commanded torque of larger magnitude [N m] is treated as divergence.
    conditions : Conditions or None
        Realistic conditions; None: the scenario's.
    dt_initial : float or None
        The step at t0 of a grid graded over the initial transient (see `simulate_compiled`); None: uniform.

    Returns
    -------
    PreparedRun
    """
    CONTROLLERS.lookup(controller_name)
    zoh = check_sampling(sampling)
    check_finger(scenario, finger_name)
    max_torque = check_positive(max_torque, "max_torque", "N m", allow_inf=True)
    cond = check_conditions(conditions, scenario, "conditions")
    setup = scenario.fingers[finger_name]
    n = setup.finger.n_joints
    d_out = dt_out or scenario.dt_out
    step = control_step(dt, cond, d_out, zoh)  # a bad step is refused before the reference is built
    ref = reference if reference is not None else scenario_reference(scenario, finger_name, ik=ik)
    rate = 0.0 if dt_initial is None else transient_rate(scenario, finger_name, controller_name, ref)
    grid = run_step_grid(
        scenario.t0, scenario.tf, step=step, dt_out=d_out, conditions=cond, dt_initial=dt_initial, rate=rate, zoh=zoh
    )
    check_compiled_run(scenario, finger_name, controller_name, conditions=cond, grid=grid, zoh=zoh, reference=ref)
    outer = compiled_outer_loop(controller_name, scenario, finger_name)
    gravity = scenario.gravity_vector(finger_name)
    pm = engine_parameters(setup.finger, gravity)
    g_plant = scenario.gravity if plant_gravity is None else float(plant_gravity)
    pp = plant_vector(plant, setup.finger, g_plant * np.array(setup.gravity_direction), cond, "plant")
    y0 = np.concatenate([setup.initial_q, setup.initial_dq, np.zeros(n)])
    return PreparedRun(
        n=n,
        grid=grid,
        reference=ref,
        ref_nodes=reference_nodes(ref, grid),
        outer=outer,
        y0=y0,
        pp=pp,
        pm=pm,
        tb=torque_bound(setup.finger, gravity).vector,
        same=bool(np.array_equal(pp, pm)),
        zoh=zoh,
        max_torque=max_torque,
        cond=condition_vector(cond, outer),
        kernels=kernels(n, conditions=kernel_conditions_active(cond, zoh=zoh), spatial=setup.spatial),
    )


def simulate_compiled(
    scenario: Scenario,
    finger_name: str,
    controller_name: str,
    *,
    dt: float = 1e-3,
    reference: JointReference | None = None,
    ik: str | None = None,
    dt_out: float | None = None,
    sampling: str = "stage",
    plant: Finger | ArrayLike | None = None,
    plant_gravity: float | None = None,
    max_torque: float = RUNAWAY_TORQUE,
    conditions: Conditions | None = None,
    dt_initial: float | None = None,
) -> SimulationResult:
    """Run one finger of `scenario` under a registered controller with the compiled fixed-step RK4 engine.

    Same inputs and result as `smarthand.simulation.simulate_scenario` (same
    output grid), computed by the compiled loop described in the module docstring.

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    controller_name : str
        A key of `smarthand.control.CONTROLLERS` with a compiled form (all the built-in ones).
    dt : float
        Largest RK4 step [s]; default 1 ms.
    reference : JointReference or callable, optional
        Reuse an already built reference; any callable ``t -> (q_d, dq_d, ddq_d)`` (arrays of shape
        ``t.shape + (n,)``) is sampled at the stage times.
    ik : str, optional
        Inverse-kinematics method of the desired trajectory; default the finger's ``ik``.
    dt_out : float, optional
        Output sampling [s]; default ``scenario.dt_out``.
    sampling : {"stage", "zoh"}
        Controller evaluated at every RK4 stage (continuous-time law), or once per step and held (the
        PID integral then accumulates the sampled error). A control rate (``conditions.control``) sets
        its own sampling and cannot be combined with "zoh".
    plant : Finger, SpatialFinger or array_like of shape (P,), optional
        The simulated plant when it differs from the controller's model (model
        uncertainty): a finger of the scenario finger's kind, or its parameter vector (``L_1..L_n, m, I, r, g``
        for a planar one; `smarthand.dynamics.spatial_codegen.spatial_parameters` for a spatial one).
        Default: the scenario's finger (under ``conditions.model`` error, if any).
    plant_gravity : float, optional
        Gravity's magnitude on a finger plant [m/s^2], along the finger's ``gravity_direction``; default the
        scenario's.
    max_torque : float
        A commanded torque of larger magnitude [N m] is treated as divergence: checked at every RK4 stage.
        When the plant is the controller's model (no conditions, feedback linearization: the loop is then
        integrated as exactly linearized, see `kernels.py`), the torque is computed where it is recorded
        (the output samples) and, at the other stages, wherever the model's torque bound
        (`smarthand.dynamics.torque_bound`) does not clear the limit: the verdict is the same.
    conditions : Conditions, optional
        Realistic conditions (`smarthand.models.conditions`); default the scenario's. With
        sampled-data control the step is shortened to divide the control period; samples and
        delays are rounded up to step times.
    dt_initial : float, optional
        Grade the steps over the initial transient: the step at t0 [s], growing geometrically at the rate
        of the closed loop's fastest decaying mode up to `dt` (`smarthand.simulation.grid.step_grid`). The
        paper's runs make nearly all of their RK4 error in the first 0.1 s, where the initial error
        excites the fast modes (the PID's at -99 1/s): ``dt=0.01, dt_initial=5e-4`` is within 1e-6 rad of
        the tight adaptive solution with ±10 % plant errors, at about a quarter of the steps of the
        uniform 2.5 ms that the same accuracy needs. The step is chosen per output interval, at its
        start (a coarse ``dt_out`` keeps ``dt_initial`` over the whole first interval); a controller without
        a linearized loop (rate 0) keeps ``dt_initial`` throughout. Not with ``sampling="zoh"`` or a control
        rate. Default: a uniform grid.

    Returns
    -------
    SimulationResult
        ``tau`` is the actuator's torque (after limits, before the disturbance). ``nfev`` counts
        evaluations of the closed loop (4 RK4 stages per step, plus one at ``tf``); ``info`` records the engine, step,
        number of steps and sampling.

    Raises
    ------
    SimulationDivergedError
        If ``q`` or ``dq`` becomes non-finite or the torque exceeds `max_torque`,
        naming the time and the quantity.

    Examples
    --------
    >>> import smarthand as sh
    >>> from smarthand.simulation import simulate_compiled
    >>> run = simulate_compiled(sh.default_scenario(), "index", "lqr")
    >>> run.q.shape                     # 20 s every 10 ms, three joints
    (2001, 3)
    """
    prep = prepare_run(
        scenario,
        finger_name,
        controller_name,
        dt=dt,
        reference=reference,
        ik=ik,
        dt_out=dt_out,
        sampling=sampling,
        plant=plant,
        plant_gravity=plant_gravity,
        max_torque=max_torque,
        conditions=conditions,
        dt_initial=dt_initial,
    )
    code, q, dq, tau, _e, fail = prep.run()
    if code != 0:
        raise SimulationDivergedError(failure_message(fail, prep.max_torque))
    return compiled_result(finger_name, controller_name, prep.grid, prep.reference, q, dq, tau, sampling)
