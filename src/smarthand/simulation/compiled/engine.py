r"""The compiled simulation engine: fixed-step RK4 closed loops in Numba, one at a time or in parallel batches.

The adaptive SciPy route (`smarthand.simulation.simulate_scenario`) stays the
accuracy reference; this engine runs the same closed loop — plant
:math:`M(q)\ddot q + N(q, \dot q) = \tau`, feedback-linearized torque
:math:`\tau = M(q)(\ddot q_d - u) + N(q, \dot q)`, outer loop ``u`` — with the
classical four-stage Runge-Kutta method on a fixed grid, entirely in compiled
code:

* **Dynamics**: generated from the symbolic Lagrangian (`smarthand.dynamics.codegen`),
  compiled once and cached on disk together with the loop kernels.
* **Step**: ``dt`` (default 1 ms), shortened where needed so that every output
  time is a step time (the step is the largest ``<= dt`` dividing each output interval).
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
  a plant with model error.
* **Precomputation**: the reference :math:`q_d, \dot q_d, \ddot q_d` and the
  LQR gain :math:`K(t)` are tabulated at every stage time ``t_k, t_k + h/2, t_{k+1}``
  (the gain from `smarthand.control.riccati_fast`, exact nodes with a quintic
  dense output), so the loop does no inverse kinematics and no Riccati work.
* **Divergence**: a non-finite ``q`` or ``dq`` or a torque beyond
  ``max_torque`` stops the run; `simulate_compiled` raises
  `SimulationDivergedError` naming the time and the quantity, as the SciPy
  route does, and `simulate_batch` marks the run failed with that message.

Controllers run by the engine are registered in `COMPILED_CONTROLLERS`: each
entry lowers a registered controller (`smarthand.control.CONTROLLERS`) to a
linear outer loop :math:`u = -K(t)[e; \dot e] - K_I z`, :math:`\dot z = e`,
the one form the compiled kernel implements (PID: constant
:math:`K = [K_P I, K_D I]`, :math:`K_I` on; LQR: :math:`K(t) = R^{-1}B^TP(t)`).
"""

from __future__ import annotations

import hashlib
import math
import threading
import time
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError, as_array
from smarthand.analysis.metrics import METRIC_NAMES, Metrics
from smarthand.control.controllers import CONTROLLERS, lqr_infinite_gain, pd_gain, pid_ga_gains
from smarthand.control.linearization import error_dynamics
from smarthand.control.riccati_fast import FastRiccatiSolution, solve_riccati_fast
from smarthand.dynamics.codegen import (
    CACHE_PREFIX,
    CODEGEN_VERSION,
    cached_module,
    compiled_dynamics,
    dynamics_parameters,
)
from smarthand.kinematics.reference import JointReference
from smarthand.models.conditions import Conditions, plant_finger
from smarthand.models.finger import Finger
from smarthand.models.scenario import Scenario
from smarthand.simulation.closed_loop import (
    RUNAWAY_TORQUE,
    SimulationDivergedError,
    SimulationResult,
    scenario_reference,
)

__all__ = [
    "COMPILED_CONTROLLERS",
    "SAMPLING_MODES",
    "BatchResult",
    "BatchRun",
    "CompiledOuterLoop",
    "StepGrid",
    "lqr_riccati_fast",
    "perturbed_runs",
    "register_compiled_controller",
    "simulate_batch",
    "simulate_compiled",
    "step_grid",
]

#: How the controller is sampled within a step (see the module docstring).
SAMPLING_MODES = ("stage", "zoh")

#: Most RK4 steps of one run (its stage tables then hold about 2e6 x (3n + 2n^2) numbers).
MAX_STEPS = 2_000_000

_FAILED = {1: ("q", "rad"), 2: ("dq", "rad/s"), 3: ("tau", "N m")}


# --- the time grid -------------------------------------------------------------------


@dataclass(frozen=True)
class StepGrid:
    """The fixed-step grid of one run.

    Attributes
    ----------
    t_out : ndarray, shape (m,)
        Output times [s], as the SciPy route samples them.
    ts : ndarray, shape (N + 1,)
        Step times [s]; every output time is one of them.
    out_steps : ndarray of int, shape (m,)
        Index in `ts` of each output time.
    stage_times : ndarray, shape (2N + 1,)
        RK4 stage times ``t_0, t_0 + h_0/2, t_1, t_1 + h_1/2, ...`` [s]; ``stage_times[2k] = ts[k]``.
    step : float
        The step used [s] (of the output intervals of full length).
    """

    t_out: NDArray[np.float64]
    ts: NDArray[np.float64]
    out_steps: NDArray[np.int64]
    stage_times: NDArray[np.float64]
    step: float

    @property
    def n_steps(self) -> int:
        """Number of RK4 steps ``N``."""
        return len(self.ts) - 1


def _check_positive(value: float, name: str, unit: str, *, allow_inf: bool = False) -> float:
    number = not isinstance(value, bool) and isinstance(value, (int, float, np.floating))
    if not number or not value > 0 or (value == math.inf and not allow_inf):
        what = "a positive number" + (" or inf" if allow_inf else "")
        raise SmarthandError(f"`{name}` must be {what} [{unit}], got {value!r}")
    return float(value)


@lru_cache(maxsize=32)
def step_grid(t0: float, tf: float, *, dt: float, dt_out: float) -> StepGrid:
    """The RK4 step grid from `t0` to `tf` with steps of at most `dt` that land on every output time.

    Output times are those of the SciPy route: ``t0 + k dt_out`` and ``tf``.
    Each output interval of length ``l`` is cut into ``ceil(l / dt)`` equal steps.

    Parameters
    ----------
    t0, tf : float
        Time span [s], ``tf > t0``.
    dt : float
        Largest step [s].
    dt_out : float
        Output sampling [s].
    """
    dt = _check_positive(dt, "dt", "s")
    dt_out = _check_positive(dt_out, "dt_out", "s")
    if not (math.isfinite(t0) and math.isfinite(tf) and tf > t0):
        raise SmarthandError(f"`tf` must be finite and greater than `t0` = {t0}, got {tf}")
    if (tf - t0) / min(dt, dt_out) > MAX_STEPS:
        raise SmarthandError(
            f"`dt` must give at most {MAX_STEPS:.0e} RK4 steps over [t0, tf]: at least "
            f"{(tf - t0) / MAX_STEPS:.3g} s, got {min(dt, dt_out):g}"
        )
    steps = int(np.floor((tf - t0) / dt_out + 1e-9))
    t_out = t0 + dt_out * np.arange(steps + 1)
    if t_out[-1] < tf - 1e-12 * max(1.0, abs(tf)):
        t_out = np.append(t_out, tf)
    t_out[-1] = min(t_out[-1], tf)
    lengths = np.diff(t_out)
    per = np.maximum(1, np.ceil(lengths / dt - 1e-9)).astype(np.int64)
    total = int(per.sum())
    owner = np.repeat(np.arange(len(lengths)), per)
    first = np.concatenate([[0], np.cumsum(per)[:-1]])
    j = np.arange(total) - first[owner]
    ts = np.empty(total + 1)
    ts[:-1] = t_out[owner] + lengths[owner] * (j / per[owner])
    ts[-1] = t_out[-1]
    out_steps = np.concatenate([[0], np.cumsum(per)]).astype(np.int64)
    stage = np.empty(2 * total + 1)
    stage[0::2] = ts
    stage[1::2] = 0.5 * (ts[:-1] + ts[1:])
    for arr in (t_out, ts, out_steps, stage):
        arr.flags.writeable = False
    return StepGrid(t_out=t_out, ts=ts, out_steps=out_steps, stage_times=stage, step=float(np.max(lengths / per)))


# --- controller lowering ---------------------------------------------------------------


@dataclass(frozen=True)
class CompiledOuterLoop:
    r"""A linear outer loop :math:`u = -K(t)[e; \dot e] - K_I z`, :math:`\dot z = e`, as the kernel runs it.

    Attributes
    ----------
    K : ndarray, shape (1, n, 2n) or (2N + 1, n, 2n)
        A constant gain, or the gain at every stage time of the grid [1/s^2, 1/s].
    K_I : ndarray, shape (n,)
        Diagonal integral gain [1/s^3] (zeros when ``n_internal = 0``).
    n_internal : int
        0, or ``n`` for an integral state.
    feedback_linearized : bool
        True: :math:`\tau = M(q)(\ddot q_d - u) + N(q, \dot q)` through the model; False: the outer loop
        drives the torque itself, :math:`\tau = -u` (gains in N m units, no model).
    """

    K: NDArray[np.float64]
    K_I: NDArray[np.float64]
    n_internal: int
    feedback_linearized: bool = True


OuterLoopFactory = Callable[[Scenario, str, StepGrid], CompiledOuterLoop]
COMPILED_CONTROLLERS: dict[str, OuterLoopFactory] = {}


def register_compiled_controller(name: str) -> Callable[[OuterLoopFactory], OuterLoopFactory]:
    """Decorator adding ``factory(scenario, finger_name, grid) -> CompiledOuterLoop`` to `COMPILED_CONTROLLERS`."""

    def deco(factory: OuterLoopFactory) -> OuterLoopFactory:
        COMPILED_CONTROLLERS[name] = factory
        return factory

    return deco


def _check_controller(name: str) -> None:
    if name in COMPILED_CONTROLLERS:
        return
    hint = ""
    if name in CONTROLLERS:
        hint = f"; {name!r} is a registered controller without a compiled kernel: run it with simulate_scenario"
    raise SmarthandError(
        f"`controller` must be one of {sorted(COMPILED_CONTROLLERS)} (controllers with a compiled kernel), "
        f"got {name!r}{hint}"
    )


def _pid_loop(gains, n: int, *, feedback_linearized: bool = True) -> CompiledOuterLoop:
    """The PID with diagonal gains (scalars: the same on every joint) as the kernel's outer loop."""
    kp, ki, kd = (np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in (gains.kp, gains.ki, gains.kd))
    K = np.hstack([np.diag(kp), np.diag(kd)])[None]
    return CompiledOuterLoop(K, ki.copy(), n, feedback_linearized)


@register_compiled_controller("pid")
def _pid_outer(scenario: Scenario, finger_name: str, grid: StepGrid) -> CompiledOuterLoop:
    return _pid_loop(scenario.pid, scenario.fingers[finger_name].finger.n_joints)


@register_compiled_controller("pid_torque")
def _pid_torque_outer(scenario: Scenario, finger_name: str, grid: StepGrid) -> CompiledOuterLoop:
    n = scenario.fingers[finger_name].finger.n_joints
    return _pid_loop(scenario.pid_torque[finger_name], n, feedback_linearized=False)


@register_compiled_controller("pid_ga")
def _pid_ga_outer(scenario: Scenario, finger_name: str, grid: StepGrid) -> CompiledOuterLoop:
    return _pid_loop(pid_ga_gains(scenario, finger_name), scenario.fingers[finger_name].finger.n_joints)


_RICCATI_CACHE: dict[tuple, FastRiccatiSolution] = {}


def lqr_riccati_fast(scenario: Scenario, finger_name: str) -> FastRiccatiSolution:
    """The fast Riccati solution of one finger's LQR over the scenario's horizon (memoised on the weights)."""
    finger = scenario.fingers[finger_name].finger
    w = scenario.lqr[finger_name]
    key = (finger.n_joints, w.Q.tobytes(), w.R.tobytes(), w.F.tobytes(), scenario.t0, scenario.tf)
    sol = _RICCATI_CACHE.get(key)
    if sol is None:
        A, B = error_dynamics(finger.n_joints)
        sol = solve_riccati_fast(A, B, w.Q, w.R, w.F, scenario.t0, scenario.tf)
        if not sol.success:
            raise SmarthandError(f"the Riccati equation of finger {finger_name!r} could not be solved: {sol.message}")
        if len(_RICCATI_CACHE) >= 256:
            _RICCATI_CACHE.pop(next(iter(_RICCATI_CACHE)))
        _RICCATI_CACHE[key] = sol
    return sol


@register_compiled_controller("lqr")
def _lqr_outer(scenario: Scenario, finger_name: str, grid: StepGrid) -> CompiledOuterLoop:
    n = scenario.fingers[finger_name].finger.n_joints
    K = lqr_riccati_fast(scenario, finger_name).gain_schedule(grid.stage_times)
    return CompiledOuterLoop(K=K, K_I=np.zeros(n), n_internal=0)


@register_compiled_controller("lqr_inf")
def _lqr_inf_outer(scenario: Scenario, finger_name: str, grid: StepGrid) -> CompiledOuterLoop:
    n = scenario.fingers[finger_name].finger.n_joints
    return CompiledOuterLoop(K=lqr_infinite_gain(scenario, finger_name)[None], K_I=np.zeros(n), n_internal=0)


@register_compiled_controller("pd")
def _pd_outer(scenario: Scenario, finger_name: str, grid: StepGrid) -> CompiledOuterLoop:
    n = scenario.fingers[finger_name].finger.n_joints
    return CompiledOuterLoop(K=pd_gain(scenario, finger_name)[None], K_I=np.zeros(n), n_internal=0)


# --- kernels and tables -------------------------------------------------------------------


def _kernel_source() -> str:
    return resources.files("smarthand.simulation.compiled").joinpath("kernels.py").read_text(encoding="utf-8")


@lru_cache(maxsize=16)
def kernels(n: int) -> ModuleType:
    """The compiled kernel module of ``n``-joint fingers (generated dynamics bound in), from the cache.

    Its functions are Numba dispatchers: ``run``, ``run_batch``, ``metrics``,
    ``torque``, ``reference_table``, ``torque_loop`` (see ``kernels.py``).
    """
    dyn = compiled_dynamics(n)
    jit = 'njit(cache=True, error_model="numpy", _nrt=False, inline="always")'
    binding = (
        "\n\n# --- bound by smarthand.simulation.compiled.engine: the generated dynamics of this n ---\n"
        f"from {dyn.module_name} import mass_matrix_and_bias as _one, mass_matrix_and_bias_pair as _pair  # noqa\n\n"
        f"mass_matrix_and_bias = {jit}(_one)  # noqa\n"
        f"mass_matrix_and_bias_pair = {jit}(_pair)  # noqa\n"
        f"N_JOINTS = {n}\n"
    )
    body = _kernel_source() + binding
    parts = {
        "kind": "engine-kernels",
        "n": n,
        "dynamics_key": dyn.key,
        "kernels_sha256": hashlib.sha256(body.encode("utf-8")).hexdigest(),
        "codegen_version": CODEGEN_VERSION,
    }
    return cached_module(f"{CACHE_PREFIX}engine_n{n}", parts, lambda: body).module


_REFERENCE_NODES: dict[int, tuple] = {}


def _reference_nodes(reference: JointReference, n: int) -> tuple | None:
    """Node times and q_d, dq_d, ddq_d at the nodes of `reference`, or None if its interpolant is not ours.

    Memoised per reference object (while it lives): building a run then costs no SciPy call.
    """
    key = id(reference)
    hit = _REFERENCE_NODES.get(key)
    if hit is not None and hit[0]() is reference:
        return hit[1]
    tn = np.ascontiguousarray(reference.t_nodes, dtype=float)
    nodes = (tn, *(np.ascontiguousarray(a, dtype=float) for a in reference(tn)))
    probe = np.linspace(tn[0], tn[-1], 13)[1:-1] + 0.37 * (tn[1] - tn[0])  # between nodes
    probe = np.clip(probe, tn[0], tn[-1])
    got = np.empty((len(probe), 3, n))
    kernels(n).reference_table(*nodes, probe, got)
    expect = np.stack(reference(probe), axis=1)
    if np.max(np.abs(got - expect)) > 1e-9 * max(1.0, float(np.max(np.abs(expect)))):
        nodes = None
    _REFERENCE_NODES[key] = (weakref.ref(reference, lambda _ref, key=key: _REFERENCE_NODES.pop(key, None)), nodes)
    return nodes


def reference_table(reference: JointReference | Callable, times: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """:math:`q_d, \\dot q_d, \\ddot q_d` at ascending `times`, shape (len(times), 3, n) [rad, rad/s, rad/s^2].

    A `JointReference` is evaluated in compiled code from its nodes (the same
    quintic Hermite interpolant, checked once against the reference itself
    between nodes); any other callable ``t -> (q_d, dq_d, ddq_d)`` is called once on `times`.
    """
    times = np.ascontiguousarray(times, dtype=float)
    nodes = _reference_nodes(reference, n) if isinstance(reference, JointReference) else None
    if nodes is not None:
        out = np.empty((len(times), 3, n))
        kernels(n).reference_table(*nodes, times, out)
        return out
    q_d, dq_d, ddq_d = (np.asarray(a, dtype=float).reshape(len(times), n) for a in reference(times))
    return np.ascontiguousarray(np.stack([q_d, dq_d, ddq_d], axis=1))


def _plant_vector(plant: Finger | ArrayLike | None, nominal: Finger, g: float, name: str) -> NDArray[np.float64]:
    n = nominal.n_joints
    if plant is None:
        return dynamics_parameters(nominal, g=g)
    if isinstance(plant, Finger):
        if plant.n_joints != n:
            raise SmarthandError(f"`{name}` must have {n} joints like finger {nominal.name!r}, got {plant.n_joints}")
        return dynamics_parameters(plant, g=g)
    p = as_array(plant, name, (4 * n + 1,))
    if np.any(p[: 3 * n] <= 0) or np.any(p[3 * n : 4 * n] < 0) or p[4 * n] < 0:
        raise SmarthandError(
            f"`{name}` must hold L_1..L_{n}, m, I > 0, r >= 0 and g >= 0 (SI units), got {np.round(p, 6).tolist()}"
        )
    return p


def _divergence_message(fail: NDArray[np.float64], max_torque: float) -> str:
    code, t, j, value = int(fail[0]), float(fail[1]), int(fail[2]), float(fail[3])
    name, unit = _FAILED[code]
    what = "non-finite" if not np.isfinite(value) else f"above {max_torque:g} {unit} in magnitude"
    return f"the simulation diverged at t = {t:.6g} s: {name}_{j + 1} = {value:.6g} {unit} is {what}"


_N_CONDITIONS = 11


def _condition_vector(conditions: Conditions, outer: CompiledOuterLoop) -> NDArray[np.float64]:
    """The kernel's per-run conditions vector, shape (11,) (layout ``kernels.COND_FIELDS``)."""
    c = conditions
    return np.array(
        [
            float(outer.feedback_linearized),
            c.control.period,
            c.control.delay,
            c.actuator.torque_limit,
            c.actuator.rate_limit,
            c.sensor.q_noise,
            c.sensor.dq_noise,
            c.disturbance.constant,
            c.disturbance.amplitude,
            c.disturbance.frequency,
            float(c.sensor.seed),
        ]
    )


def _run_step(dt: float, conditions: Conditions, dt_out: float, zoh: bool) -> float:
    """The largest step <= `dt` that divides both the control period and `dt_out` (so that samples fall on steps).

    Raises
    ------
    SmarthandError
        If none of the 1000 largest steps ``period / m <= dt`` divides `dt_out`, or `sampling` "zoh" is
        asked with a control rate.
    """
    dt = _check_positive(dt, "dt", "s")
    period = conditions.control.period
    if period <= 0:
        return dt
    if zoh:
        raise SmarthandError(
            f"`sampling` 'zoh' samples every step; it cannot be combined with conditions.control.rate = "
            f"{conditions.control.rate:g} Hz: use sampling='stage' (the default) with the control rate"
        )
    first = math.ceil(period / dt - 1e-9)
    for m in range(first, first + 1000):
        ratio = dt_out * m / period  # output interval in steps of period / m
        if abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio) and round(ratio) >= 1:
            return period / m
    raise SmarthandError(
        f"conditions.control.rate: no RK4 step <= {dt:g} s divides both the control period {period:g} s and the "
        f"output sampling {dt_out:g} s; choose a rate whose period and dt_out share a divisor, got "
        f"{conditions.control.rate:g} Hz"
    )


def _check_conditions(conditions: Conditions | None, scenario: Scenario, name: str) -> Conditions:
    if conditions is None:
        return scenario.conditions
    if not isinstance(conditions, Conditions):
        raise SmarthandError(f"`{name}` must be a Conditions or None, got {type(conditions).__name__}")
    return conditions


def _check_sampling(sampling: str) -> bool:
    if sampling not in SAMPLING_MODES:
        raise SmarthandError(f"`sampling` must be one of {list(SAMPLING_MODES)}, got {sampling!r}")
    return sampling == "zoh"


# --- one run ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Prepared:
    """Everything `kernels(n).run` needs for one run (also used by the benchmarks to time the loop alone)."""

    n: int
    grid: StepGrid
    ref: NDArray[np.float64]
    outer: CompiledOuterLoop
    y0: NDArray[np.float64]
    pp: NDArray[np.float64]
    pm: NDArray[np.float64]
    same: bool
    zoh: bool
    max_torque: float
    cond: NDArray[np.float64]

    def run(self) -> tuple:
        """``(code, q, dq, tau, e, fail)`` of one compiled run."""
        m = len(self.grid.t_out)
        q, dq, tau, e = (np.empty((m, self.n)) for _ in range(4))
        fail = np.zeros(4)
        code = kernels(self.n).run(
            self.grid.ts,
            self.grid.out_steps,
            self.y0,
            self.pp,
            self.pm,
            self.same,
            self.ref,
            self.outer.K,
            1 if len(self.outer.K) > 1 else 0,
            self.outer.K_I,
            self.outer.n_internal,
            self.max_torque,
            self.zoh,
            self.cond,
            q,
            dq,
            tau,
            e,
            fail,
        )
        return code, q, dq, tau, e, fail


def _prepare(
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
    conditions: Conditions | None = None,
) -> _Prepared:
    _check_controller(controller_name)
    zoh = _check_sampling(sampling)
    if finger_name not in scenario.fingers:
        raise SmarthandError(f"`finger` must be one of {sorted(scenario.fingers)}, got {finger_name!r}")
    max_torque = _check_positive(max_torque, "max_torque", "N m", allow_inf=True)
    cond = _check_conditions(conditions, scenario, "conditions")
    setup = scenario.fingers[finger_name]
    n = setup.finger.n_joints
    d_out = dt_out or scenario.dt_out
    grid = step_grid(scenario.t0, scenario.tf, dt=_run_step(dt, cond, d_out, zoh), dt_out=d_out)
    ref = reference if reference is not None else scenario_reference(scenario, finger_name, ik=ik)
    table = reference_table(ref, grid.stage_times, n)
    outer = COMPILED_CONTROLLERS[controller_name](scenario, finger_name, grid)
    pm = dynamics_parameters(setup.finger, g=scenario.gravity)
    g_plant = scenario.gravity if plant_gravity is None else float(plant_gravity)
    pp = _plant_vector(_default_plant(plant, setup.finger, cond), setup.finger, g_plant, "plant")
    y0 = np.concatenate([setup.initial_q, setup.initial_dq, np.zeros(n)])
    same = bool(np.array_equal(pp, pm))
    return _Prepared(n, grid, table, outer, y0, pp, pm, same, zoh, max_torque, _condition_vector(cond, outer))


def _default_plant(plant, finger: Finger, conditions: Conditions):
    """`plant` if given, else the scenario's finger under the conditions' model error (None: the model itself)."""
    if plant is None and conditions.model.active:
        return plant_finger(finger, conditions.model)
    return plant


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
        A key of `COMPILED_CONTROLLERS` (``"pid"``, ``"lqr"``).
    dt : float
        Largest RK4 step [s]; default 1 ms.
    reference : JointReference, optional
        Reuse an already built reference.
    ik : str, optional
        Inverse-kinematics method of the desired trajectory; default the finger's ``ik``.
    dt_out : float, optional
        Output sampling [s]; default ``scenario.dt_out``.
    sampling : {"stage", "zoh"}
        Controller evaluated at every RK4 stage (continuous-time law), or once per step and held (the
        PID integral then accumulates the sampled error). A control rate (``conditions.control``) sets
        its own sampling and cannot be combined with "zoh".
    plant : Finger or array_like of shape (4n + 1,), optional
        The simulated plant when it differs from the controller's model (model
        uncertainty): a `Finger`, or its parameters ``L_1..L_n, m, I, r, g``.
        Default: the scenario's finger (under ``conditions.model`` error, if any).
    plant_gravity : float, optional
        Gravity of a `Finger` plant [m/s^2]; default the scenario's.
    max_torque : float
        A commanded torque of larger magnitude [N m] is treated as divergence.
    conditions : Conditions, optional
        Realistic conditions (`smarthand.models.conditions`); default the scenario's. With
        sampled-data control the step is shortened to divide the control period; samples and
        delays are rounded up to step times.

    Returns
    -------
    SimulationResult
        ``tau`` is the actuator's torque (after limits, before the disturbance). ``nfev`` counts
        dynamics evaluations (4 per step, plus one at ``tf``); ``info`` records the engine, step,
        number of steps and sampling.

    Raises
    ------
    SimulationDivergedError
        If ``q`` or ``dq`` becomes non-finite or the torque exceeds `max_torque`,
        naming the time and the quantity.
    """
    prep = _prepare(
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
    )
    code, q, dq, tau, _e, fail = prep.run()
    if code != 0:
        raise SimulationDivergedError(_divergence_message(fail, prep.max_torque))
    return _result(finger_name, controller_name, prep.grid, prep.ref, q, dq, tau, sampling)


def _result(finger: str, controller: str, grid: StepGrid, ref, q, dq, tau, sampling: str) -> SimulationResult:
    """The `SimulationResult` of a compiled run that reached tf; `ref` is its stage table (2N + 1, 3, n)."""
    out = 2 * grid.out_steps
    N = grid.n_steps
    return SimulationResult(
        finger=finger,
        controller=controller,
        t=grid.t_out.copy(),
        q_des=ref[out, 0].copy(),
        dq_des=ref[out, 1].copy(),
        q=q,
        dq=dq,
        tau=tau,
        success=True,
        message=f"RK4 reached tf in {N} steps of {grid.step:.6g} s",
        nfev=4 * N + 1,
        info={"engine": "compiled", "integrator": "rk4", "step_s": grid.step, "steps": N, "sampling": sampling},
    )


# --- batches ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BatchRun:
    """One run of a batch.

    Attributes
    ----------
    scenario : Scenario
    finger : str
    controller : str
        A key of `COMPILED_CONTROLLERS`.
    plant : Finger or ndarray of shape (4n + 1,), optional
        The simulated plant if it differs from the controller's model (see `simulate_compiled`).
    ik : str, optional
        Inverse-kinematics method of the desired trajectory; default the finger's.
    conditions : Conditions, optional
        The run's conditions; default the scenario's.
    """

    scenario: Scenario
    finger: str
    controller: str
    plant: Finger | NDArray[np.float64] | None = None
    ik: str | None = None
    conditions: Conditions | None = None

    @property
    def key(self) -> str:
        """``"controller/finger"``."""
        return f"{self.controller}/{self.finger}"


@dataclass(frozen=True)
class BatchResult:
    """Summary metrics of every run of a batch, in input order.

    Attributes
    ----------
    values : ndarray, shape (R, 7, n_max)
        The metrics of `smarthand.analysis.metrics` (order `METRIC_NAMES`) per
        run and joint; NaN for joints a finger does not have and for failed runs.
    n_joints : ndarray of int, shape (R,)
    success : ndarray of bool, shape (R,)
    messages : tuple of str
        ``"ok"`` or the divergence message, per run.
    keys : tuple of str
        ``"controller/finger"`` per run.
    trajectories : tuple of SimulationResult, optional
        Per run (None for failed runs), only with ``keep_trajectories=True``.
    elapsed_s : float
        Wall time of the batch, preparation included [s].
    """

    values: NDArray[np.float64]
    n_joints: NDArray[np.int64]
    success: NDArray[np.bool_]
    messages: tuple[str, ...]
    keys: tuple[str, ...]
    trajectories: tuple[SimulationResult | None, ...] | None
    elapsed_s: float

    def __len__(self) -> int:
        return len(self.keys)

    def metric(self, name: str) -> NDArray[np.float64]:
        """One metric for every run and joint, shape (R, n_max)."""
        if name not in METRIC_NAMES:
            raise SmarthandError(f"`name` must be one of {list(METRIC_NAMES)}, got {name!r}")
        return self.values[:, METRIC_NAMES.index(name), :]

    def metrics(self, i: int) -> Metrics:
        """The `Metrics` of run `i`."""
        n = int(self.n_joints[i])
        return Metrics(**{k: tuple(float(v) for v in self.values[i, j, :n]) for j, k in enumerate(METRIC_NAMES)})


def perturbed_runs(
    scenario: Scenario,
    finger_name: str,
    controller_name: str,
    *,
    count: int,
    rel_std: float = 0.1,
    rng: np.random.Generator | int | None = None,
) -> list[BatchRun]:
    """Monte Carlo over model uncertainty: runs whose plants have perturbed masses and inertias.

    Each plant multiplies every link mass and inertia of the scenario's finger
    by an independent factor :math:`e^{\\sigma \\xi}`, :math:`\\xi \\sim N(0, 1)`;
    the controller keeps the nominal model.

    Parameters
    ----------
    count : int
        Number of runs, >= 1.
    rel_std : float
        :math:`\\sigma`, >= 0 (about the relative standard deviation).
    rng : numpy.random.Generator or int or None
    """
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise SmarthandError(f"`count` must be a positive integer, got {count!r}")
    if not (isinstance(rel_std, (int, float)) and 0 <= rel_std < math.inf):
        raise SmarthandError(f"`rel_std` must be a number >= 0, got {rel_std!r}")
    if finger_name not in scenario.fingers:
        raise SmarthandError(f"`finger` must be one of {sorted(scenario.fingers)}, got {finger_name!r}")
    rng = np.random.default_rng(rng)
    finger = scenario.fingers[finger_name].finger
    n = finger.n_joints
    p = dynamics_parameters(finger, g=scenario.gravity)
    P = np.tile(p, (count, 1))
    P[:, n : 3 * n] *= np.exp(rel_std * rng.standard_normal((count, 2 * n)))
    return [BatchRun(scenario, finger_name, controller_name, plant=row) for row in P]


def _as_run(item, i: int) -> BatchRun:
    if isinstance(item, BatchRun):
        return item
    if isinstance(item, tuple) and 3 <= len(item) <= 4:
        return BatchRun(*item)
    raise SmarthandError(
        f"`runs[{i}]` must be a BatchRun or a tuple (scenario, finger, controller[, plant]), got {type(item).__name__}"
    )


_BATCH_LOCK = threading.RLock()  # reentrant: a `pid_ga` run's factory tunes through batches of its own

#: References of recent batches, by `_ref_key` (the most recent 32).
_REFERENCES: dict[tuple, JointReference] = {}


def _ref_key(run: BatchRun) -> tuple:
    sc = run.scenario
    setup = sc.fingers[run.finger]
    method = setup.ik if run.ik is None else run.ik
    opts = tuple(sorted(sc.ik_options.get(method, {}).items()))
    return (setup.finger, setup.path, method, opts, sc.t0, sc.tf)


def simulate_batch(
    runs: Sequence[BatchRun | tuple],
    *,
    dt: float = 1e-3,
    dt_out: float | None = None,
    sampling: str = "stage",
    keep_trajectories: bool = False,
    max_torque: float = RUNAWAY_TORQUE,
    workers: int | None = None,
    memory_budget: int = 256 * 2**20,
) -> BatchResult:
    """Run many closed loops in parallel on all cores and return their summary metrics.

    Runs are grouped by number of joints, horizon, output sampling and step; each group runs in one
    compiled parallel loop (Numba ``prange``, one run per iteration, threads
    over the cores). References and LQR gain schedules are computed once per
    distinct finger path and LQR weights and shared by the runs that use them.
    Metrics are computed inside the compiled loop from the output samples,
    exactly as `smarthand.analysis.metrics.tracking_metrics` computes them;
    trajectories are not kept unless asked.

    Parameters
    ----------
    runs : sequence of BatchRun or tuple
        ``(scenario, finger, controller[, plant])`` tuples are accepted.
    dt, dt_out, sampling, max_torque
        As in `simulate_compiled` (`dt_out` default: each scenario's).
    keep_trajectories : bool
        Also return a `SimulationResult` per run (memory grows with runs x samples).
    workers : int, optional
        Number of threads; default all cores (Numba's default).
    memory_budget : int
        Bytes of precomputed tables (reference, gain schedules) held at once;
        larger batches of distinct weights are processed in chunks.

    Returns
    -------
    BatchResult
        A diverged run is reported in ``success`` and ``messages``, not raised.
    """
    start = time.perf_counter()
    import numba

    zoh = _check_sampling(sampling)
    max_torque = _check_positive(max_torque, "max_torque", "N m", allow_inf=True)
    memory_budget = int(_check_positive(memory_budget, "memory_budget", "bytes"))
    items = [_as_run(r, i) for i, r in enumerate(runs)]
    conds = []
    for i, r in enumerate(items):
        _check_controller(r.controller)
        if r.finger not in r.scenario.fingers:
            raise SmarthandError(f"`runs[{i}].finger` must be one of {sorted(r.scenario.fingers)}, got {r.finger!r}")
        conds.append(_check_conditions(r.conditions, r.scenario, f"runs[{i}].conditions"))
    R = len(items)
    n_joints = np.array([r.scenario.fingers[r.finger].finger.n_joints for r in items], dtype=np.int64)
    n_max = int(n_joints.max()) if R else 0
    values = np.full((R, len(METRIC_NAMES), n_max), np.nan)
    success = np.zeros(R, dtype=bool)
    messages = ["ok"] * R
    trajectories: list[SimulationResult | None] | None = [None] * R if keep_trajectories else None
    groups: dict[tuple, list[int]] = {}
    for i, r in enumerate(items):
        sc = r.scenario
        d_out = dt_out or sc.dt_out
        groups.setdefault((int(n_joints[i]), sc.t0, sc.tf, d_out, _run_step(dt, conds[i], d_out, zoh)), []).append(i)
    refs = _REFERENCES  # shared by batches: a study's (or a tuning's) batches reuse their references
    previous_threads = numba.get_num_threads()
    if workers is not None:
        limit = numba.config.NUMBA_NUM_THREADS
        if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= limit:
            raise SmarthandError(f"`workers` must be an integer in [1, {limit}], got {workers!r}")
        numba.set_num_threads(workers)
    try:
        # one batch at a time per process: each is parallel over the cores already, and the shared caches
        # and Numba's thread pool are not for concurrent callers (e.g. a Dask worker with several threads)
        with _BATCH_LOCK:
            for (n, t0, tf, d_out, step), idx in groups.items():
                grid = step_grid(t0, tf, dt=step, dt_out=d_out)
                for chunk in _chunks(items, idx, n, grid, memory_budget):
                    batch = _run_chunk(items, conds, chunk, n, grid, refs, zoh, max_torque, keep_trajectories)
                    for i, ok, message, traj in batch:
                        success[i] = ok
                        messages[i] = message
                        values[i, :, :n] = traj[0] if ok else np.nan
                        if trajectories is not None:
                            trajectories[i] = traj[1]
    finally:
        if workers is not None:
            numba.set_num_threads(previous_threads)
    return BatchResult(
        values=values,
        n_joints=n_joints,
        success=success,
        messages=tuple(messages),
        keys=tuple(r.key for r in items),
        trajectories=None if trajectories is None else tuple(trajectories),
        elapsed_s=time.perf_counter() - start,
    )


def _gain_key(run: BatchRun) -> tuple:
    sc = run.scenario
    if run.controller == "lqr":
        w = sc.lqr[run.finger]
        return ("lqr", w.Q.tobytes(), w.R.tobytes(), w.F.tobytes(), sc.t0, sc.tf)
    if run.controller == "pid":
        return ("pid", sc.pid.kp, sc.pid.ki, sc.pid.kd)
    return ("other", run.controller, id(sc), run.finger)


def _chunks(items: list[BatchRun], idx: list[int], n: int, grid: StepGrid, budget: int):
    """Split `idx` into chunks whose distinct reference tables and gain schedules fit in `budget` bytes."""
    S = len(grid.stage_times)
    cost = {"ref": S * 3 * n * 8, "lqr": S * 2 * n * n * 8}
    chunk: list[int] = []
    seen: set = set()
    used = 0
    for i in idx:
        keys = [("ref", _ref_key(items[i])), _gain_key(items[i])]
        extra = sum(cost.get(k[0], 0) for k in keys if k not in seen)
        if chunk and used + extra > budget:
            yield chunk
            chunk, seen, used = [], set(), 0
            extra = sum(cost.get(k[0], 0) for k in keys)
        chunk.append(i)
        seen.update(keys)
        used += extra
    if chunk:
        yield chunk


def _run_chunk(items, conds, chunk, n, grid, refs, zoh, max_torque, keep):
    """Run one chunk in the parallel kernel; yields ``(i, ok, message, (metrics, trajectory))`` per run."""
    ref_rows: dict[tuple, int] = {}
    ref_list = []
    gain_rows: dict[tuple, int] = {}
    gain_list = []
    offset = 0
    m = len(chunk)
    ref_idx = np.empty(m, dtype=np.int64)
    K_off = np.empty(m, dtype=np.int64)
    K_step = np.empty(m, dtype=np.int64)
    y0s = np.zeros((m, 3 * n))
    pps = np.empty((m, 4 * n + 1))
    pms = np.empty((m, 4 * n + 1))
    same = np.empty(m, dtype=np.bool_)
    kis = np.zeros((m, n))
    nzs = np.zeros(m, dtype=np.int64)
    cvs = np.empty((m, _N_CONDITIONS))
    for row, i in enumerate(chunk):
        r = items[i]
        sc = r.scenario
        setup = sc.fingers[r.finger]
        rk = _ref_key(r)
        if rk not in ref_rows:
            if rk not in refs:
                if len(refs) >= 32:
                    refs.pop(next(iter(refs)))
                refs[rk] = scenario_reference(sc, r.finger, ik=r.ik)
            ref_rows[rk] = len(ref_list)
            ref_list.append(reference_table(refs[rk], grid.stage_times, n))
        ref_idx[row] = ref_rows[rk]
        gk = _gain_key(r)
        if gk not in gain_rows:
            outer = COMPILED_CONTROLLERS[r.controller](sc, r.finger, grid)
            gain_rows[gk] = (offset, outer)
            gain_list.append(outer.K)
            offset += len(outer.K)
        K_off[row], outer = gain_rows[gk]
        K_step[row] = 1 if len(outer.K) > 1 else 0
        kis[row] = outer.K_I
        nzs[row] = outer.n_internal
        y0s[row, : 2 * n] = np.concatenate([setup.initial_q, setup.initial_dq])
        pms[row] = dynamics_parameters(setup.finger, g=sc.gravity)
        pps[row] = _plant_vector(_default_plant(r.plant, setup.finger, conds[i]), setup.finger, sc.gravity,
                                 f"runs[{i}].plant")  # fmt: skip
        cvs[row] = _condition_vector(conds[i], outer)
        same[row] = bool(np.array_equal(pps[row], pms[row]))
    ref_tab = np.ascontiguousarray(np.stack(ref_list))
    K_tab = np.ascontiguousarray(np.concatenate(gain_list))
    n_out = len(grid.t_out)
    shape = (m, n_out, n) if keep else (1, 1, n)
    q_all, dq_all, tau_all = (np.empty(shape) for _ in range(3))
    metrics_out = np.empty((m, len(METRIC_NAMES), n))
    fails = np.zeros((m, 4))
    kernels(n).run_batch(
        grid.ts,
        grid.out_steps,
        grid.t_out,
        y0s,
        pps,
        pms,
        same,
        ref_tab,
        ref_idx,
        K_tab,
        K_off,
        K_step,
        kis,
        nzs,
        max_torque,
        zoh,
        cvs,
        keep,
        q_all,
        dq_all,
        tau_all,
        metrics_out,
        fails,
    )
    sampling = "zoh" if zoh else "stage"
    for row, i in enumerate(chunk):
        if fails[row, 0] != 0:
            yield i, False, _divergence_message(fails[row], max_torque), (None, None)
            continue
        traj = None
        if keep:
            r = items[i]
            ref = ref_tab[ref_idx[row]]
            traj = _result(r.finger, r.controller, grid, ref, q_all[row], dq_all[row], tau_all[row], sampling)
        yield i, True, "ok", (metrics_out[row], traj)
