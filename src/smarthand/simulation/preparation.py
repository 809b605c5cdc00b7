"""What a run needs from a scenario: whole-scenario validation with reachability, the IK solver, the reference.

`scenario_reference` is memoised on what the reference depends on (the
finger, its path, the IK method and options, the horizon), so that the
SciPy route, the compiled engine and its batches share one reference per
distinct motion.

`closed_loop_errors` checks, before a compiled run is prepared, what would make it run and report garbage:
a control rate or RK4 step too slow for the closed loop's fastest mode (from the controller's linearized
loop, `smarthand.control.stability`), a delay not shorter than the motion, a disturbance faster than the
step resolves. `run_bytes` estimates the memory of one run before anything is allocated.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from smarthand import _limits
from smarthand._validation import SmarthandError
from smarthand.control.controllers import CONTROLLERS, compiled_outer_loop
from smarthand.control.stability import LinearizedLoop, linearized_loop
from smarthand.kinematics.finger_ik import finger_ik_methods, make_finger_ik_solver
from smarthand.kinematics.ik.base import IK_METHODS, IKSolver
from smarthand.kinematics.reference import JointReference, PathOutsideWorkspaceError, joint_reference
from smarthand.kinematics.spatial_ik.base import knuckle
from smarthand.kinematics.spatial_workspace import unreachable_spatial_targets
from smarthand.kinematics.workspace import unreachable_targets
from smarthand.models.conditions import Conditions
from smarthand.models.scenario import FingerSetup, Scenario, ScenarioError
from smarthand.models.scenario_files import load_scenario
from smarthand.simulation.grid import StepGrid
from smarthand.trajectory.cubic import cubic_trajectory

__all__ = [
    "check_compiled_run",
    "check_reachability",
    "closed_loop_errors",
    "condition_errors",
    "reachability_errors",
    "run_bytes",
    "sampling_errors",
    "scenario_ik_solver",
    "scenario_reference",
    "transient_rate",
    "validated_scenario",
]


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
        methods = finger_ik_methods(f)
        unreachable_of = unreachable_spatial_targets if setup.spatial else unreachable_targets
        origin = knuckle(f) if setup.spatial else np.asarray(f.base)
        if setup.ik not in methods:
            errors.append(f"fingers.{name}.ik: must be one of {sorted(methods)}, got {setup.ik!r}")
        elif setup.ik == "analytic" and not setup.spatial and (f.n_joints != 2 or f.n_independent != 2):
            errors.append(f"fingers.{name}.ik: 'analytic' needs a two-link finger without coupling; use 'newton'")
        ends_ok = True
        for key in ("start", "end"):
            p = np.asarray(getattr(spec, key), dtype=float)
            with np.errstate(all="ignore"):  # a target at 1e300 m overflows in the norms; reported by key below
                unreachable = unreachable_of(f, p[None])[0]
                dist = float(np.linalg.norm(p - origin))
            if unreachable:
                ends_ok = False
                errors.append(
                    f"fingers.{name}.trajectory.{key}: target {p.tolist()} m is outside the joint-limited workspace "
                    f"of finger {name!r} (distance {dist:.4g} m from its base, reach {f.reach:.4g} m)"
                )
        if ends_ok:
            path = cubic_trajectory(t0, spec.start, spec.start_velocity, tf, spec.end, spec.end_velocity)
            t = np.linspace(t0, tf, samples)
            with np.errstate(all="ignore"):  # so do absurd end velocities along the path
                p = path.evaluate(t)[0]
                bad = np.flatnonzero(unreachable_of(f, p))
            if len(bad):
                i = bad[0]
                errors.append(
                    f"fingers.{name}.trajectory: the desired path leaves the joint-limited workspace of finger "
                    f"{name!r} at t = {t[i]:.4g} s, p = {np.round(p[i], 6).tolist()} m"
                )
    return errors


def check_reachability(scenario: Scenario, *, samples: int = 201) -> None:
    """Check every finger's targets, and its straight desired path, against its joint-limited workspace.

    Parameters
    ----------
    scenario : Scenario
    samples : int
        Points along each path, over ``[scenario.t0, scenario.tf]``, at which reachability is checked.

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

    Parameters
    ----------
    path : str, optional
        A TOML scenario file; None: the preset alone.
    preset : {"paper", "realistic", "five-finger", "anatomical"}
        The scenario the file is merged over (see `smarthand.models.scenario_files.preset_mapping`).

    Returns
    -------
    Scenario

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
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    method : str, optional
        Default: the finger's ``ik`` key. Options come from ``ik.<method>``
        (``seed`` is passed as ``rng``).

    Raises
    ------
    ScenarioError
        Naming the key when the method is unknown or an option is refused.
    """
    method, options = _ik_choice(scenario, finger_name, method)
    return _ik_solver(scenario.fingers[finger_name].finger, finger_name, method, options)


def scenario_reference(scenario: Scenario, finger_name: str, *, ik: str | None = None) -> JointReference:
    """The desired joint motion of one finger of `scenario` (cubic path + inverse kinematics), memoised.

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    ik : str, optional
        Inverse-kinematics method; default the finger's ``ik``.

    Raises
    ------
    ScenarioError
        If the path leaves the joint-limited workspace (naming ``fingers.<name>.trajectory``).
    """
    method, options = _ik_choice(scenario, finger_name, ik)
    return _reference(scenario.fingers[finger_name], finger_name, method, options, scenario.t0, scenario.tf)


def _hashable(value):
    if isinstance(value, (list, tuple)):
        return tuple(_hashable(v) for v in value)
    return value


def _ik_choice(scenario: Scenario, finger_name: str, method: str | None) -> tuple[str, tuple]:
    """The IK method (checked) and its options as a sorted, hashable tuple of items."""
    where = f"fingers.{finger_name}.ik" if method is None else "`method`"
    setup = scenario.fingers[finger_name]
    method = setup.ik if method is None else method
    methods = finger_ik_methods(setup.finger)
    if method not in methods:
        raise ScenarioError([f"{where}: must be one of {sorted(methods)}, got {method!r}"])
    options = tuple(sorted((k, _hashable(v)) for k, v in scenario.ik_options.get(method, {}).items()))
    return method, options


def _ik_solver(finger, finger_name: str, method: str, options: tuple) -> IKSolver:
    opts = {k: list(v) if isinstance(v, tuple) else v for k, v in options}
    if "seed" in opts:
        opts["rng"] = opts.pop("seed")
    try:
        return make_finger_ik_solver(method, finger, **opts)
    except (TypeError, SmarthandError) as exc:
        raise ScenarioError([f"ik.{method} (inverse kinematics of finger {finger_name!r}): {exc}"]) from None


@lru_cache(maxsize=32)
def _reference(
    setup: FingerSetup, finger_name: str, method: str, options: tuple, t0: float, tf: float
) -> JointReference:
    p = setup.path
    path = cubic_trajectory(t0, p.start, p.start_velocity, tf, p.end, p.end_velocity)
    solver = _ik_solver(setup.finger, finger_name, method, options)
    try:
        return joint_reference(setup.finger, path, solver=solver)
    except PathOutsideWorkspaceError as exc:
        raise ScenarioError([f"fingers.{finger_name}.trajectory: {exc}"]) from None


# --- what would make a run report garbage, and what it costs ------------------------------------------------


#: Where RK4's stability function |R(z)| = |1 + z + z^2/2 + z^3/6 + z^4/24| reaches 1 on the negative real axis.
RK4_REAL_LIMIT = 2.785293563405282


#: The radius of the largest half-disk {|z| <= r, Re z <= 0} inside RK4's stability region (|R(z)| <= 1 there; the
#: region's boundary comes nearest the origin in the left half-plane at |z| = 2.6157), rounded down.
RK4_DISK_RADIUS = 2.6


def _rk4_growth(z: np.ndarray) -> np.ndarray:
    """|R(z)| of the classical Runge-Kutta method: the growth per step of a mode exp(lambda t), z = h lambda."""
    return np.abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0))))


@lru_cache(maxsize=64)
def _memo_loop(spec, scenario: Scenario, finger_name: str, controller_name: str, configurations: tuple | None):
    return linearized_loop(controller_name, scenario, finger_name, configurations=configurations)


def _loop(
    scenario: Scenario, finger_name: str, controller_name: str, reference: JointReference | None
) -> LinearizedLoop | None:
    """The controller's linearized loop (`linearized_loop`), at the configurations of the finger's motion.

    A feedback-linearized loop's error dynamics do not depend on the configuration: it is memoised on the
    registry entry and the scenario (by value). A model-free loop is linearized at the initial configuration
    and at the reference at 21 times, and memoised on those configurations too.
    """
    spec = CONTROLLERS.lookup(controller_name)
    if spec.lower is not None and compiled_outer_loop(controller_name, scenario, finger_name).feedback_linearized:
        return _memo_loop(spec, scenario, finger_name, controller_name, None)  # its error dynamics have no q in them
    setup = scenario.fingers[finger_name]
    ref = reference if reference is not None else scenario_reference(scenario, finger_name)
    q = np.vstack([np.asarray(setup.initial_q, dtype=float), ref(np.linspace(scenario.t0, scenario.tf, 21))[0]])
    return _memo_loop(spec, scenario, finger_name, controller_name, tuple(map(tuple, q.tolist())))


def transient_rate(
    scenario: Scenario, finger_name: str, controller_name: str, reference: JointReference | None = None
) -> float:
    """How fast the closed loop's fastest decaying mode decays [1/s]: the largest ``-Re(lambda)``.

    Over the linearized loop's poles (`smarthand.control.stability`) along the motion; 0 if the controller
    has no linearized loop. The graded step grid (`smarthand.simulation.grid.step_grid`) grows its step
    at this rate.

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
    controller_name : str
    reference : JointReference, optional
        The run's desired motion; default the scenario's.
    """
    loop = _loop(scenario, finger_name, controller_name, reference)
    if loop is None:
        return 0.0
    lam = loop.poles()
    scale = np.maximum(1.0, np.abs(lam).max(axis=1, keepdims=True))
    decaying = lam.real[lam.real < -1e-9 * scale]
    return float(-decaying.min()) if decaying.size else 0.0


def _rk4_unstable(loop: LinearizedLoop, step: float) -> float:
    """Largest |R(h lambda)| over the modes that decay in continuous time (<= 1: RK4 keeps them decaying)."""
    lam = loop.poles()
    scale = np.maximum(1.0, np.abs(lam).max(axis=1, keepdims=True))
    lam = lam[lam.real < -1e-9 * scale]
    return float(_rk4_growth(step * lam).max()) if lam.size else 0.0


def _longest_rk4_step(loop: LinearizedLoop, step: float) -> float:
    low, high = 0.0, step
    while high - low > 1e-3 * high:
        mid = 0.5 * (low + high)
        if _rk4_unstable(loop, mid) > 1.0:
            high = mid
        else:
            low = mid
    return low


def closed_loop_errors(
    scenario: Scenario,
    finger_name: str,
    controller_name: str,
    *,
    conditions: Conditions,
    step: float,
    zoh: bool = False,
    step_name: str = "`dt`",
    reference: JointReference | None = None,
) -> list[str]:
    """What would make a compiled run of this closed loop report garbage, one ``"key: message"`` line each.

    * ``conditions.control.delay`` not shorter than the motion (no command would act before tf);
    * ``conditions.control.rate`` (or, with `zoh`, the step) too slow for the closed loop's fastest mode: a
      mode of the linearized loop (`smarthand.control.stability`) that decays in continuous time grows when
      the error is sampled and held (a double integrator under the controller's gain);
    * the RK4 step too long for it (continuous control): RK4 makes a decaying mode grow, |R(h lambda)| > 1;
    * ``conditions.disturbance.frequency`` above what the step resolves: fewer than
      `smarthand._limits.MIN_STEPS_PER_DISTURBANCE_PERIOD` steps per period.

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    controller_name : str
        A registered controller (one without a compiled form is not analysed).
    conditions : Conditions
        The run's conditions.
    step : float
        The RK4 step [s] (after `smarthand.simulation.grid.control_step`).
    zoh : bool
        Zero-order-hold sampling every step.
    step_name : str
        How messages name the step (``"`dt`"``, or ``"--dt"`` at the command line).
    reference : JointReference, optional
        The run's desired motion (default the scenario's), along which a model-free loop is linearized.

    Returns
    -------
    list of str
    """
    errors = condition_errors(scenario, conditions=conditions, step=step, step_name=step_name)
    return errors + sampling_errors(
        scenario,
        finger_name,
        controller_name,
        conditions=conditions,
        step=step,
        zoh=zoh,
        step_name=step_name,
        reference=reference,
    )


def condition_errors(scenario: Scenario, *, conditions: Conditions, step: float, step_name: str = "`dt`") -> list[str]:
    """The part of `closed_loop_errors` that holds for every controller: the delay, the disturbance.

    Parameters
    ----------
    scenario : Scenario
        Its horizon ``[t0, tf]``.
    conditions : Conditions
    step : float
        The RK4 step [s].
    step_name : str
        How messages name the step.

    Returns
    -------
    list of str
    """
    errors = []
    span = scenario.tf - scenario.t0
    delay = conditions.control.delay
    if delay >= span:
        errors.append(
            f"conditions.control.delay: must be shorter than the motion, tf - t0 = {span:g} s (a command would "
            f"reach the actuator after tf), got {delay:g} s"
        )
    d = conditions.disturbance
    if d.amplitude > 0 and d.frequency * step * _limits.MIN_STEPS_PER_DISTURBANCE_PERIOD > 1.0 + 1e-9:
        most = 1.0 / (_limits.MIN_STEPS_PER_DISTURBANCE_PERIOD * step)
        errors.append(
            f"conditions.disturbance.frequency: {d.frequency:g} Hz is not resolved by the RK4 step {step:g} s "
            f"({step_name}): a period needs at least {_limits.MIN_STEPS_PER_DISTURBANCE_PERIOD} steps (the limit "
            f"MIN_STEPS_PER_DISTURBANCE_PERIOD), so at most {most:.4g} Hz at this step; use a step of at most "
            f"{1.0 / (_limits.MIN_STEPS_PER_DISTURBANCE_PERIOD * d.frequency):.3g} s or a lower frequency"
        )
    return errors


def sampling_errors(
    scenario: Scenario,
    finger_name: str,
    controller_name: str,
    *,
    conditions: Conditions,
    step: float,
    zoh: bool = False,
    step_name: str = "`dt`",
    reference: JointReference | None = None,
) -> list[str]:
    """The part of `closed_loop_errors` that depends on the controller: its sampling or RK4 step.

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
    controller_name : str
    conditions : Conditions
    step : float
        The RK4 step [s].
    zoh : bool
    step_name : str
    reference : JointReference, optional
        See `closed_loop_errors`.

    Returns
    -------
    list of str
    """
    errors: list[str] = []
    loop = _loop(scenario, finger_name, controller_name, reference)
    if loop is None:
        return errors
    who = f"controller {controller_name!r} on finger {finger_name!r}"
    period = step if zoh else conditions.control.period
    if period == 0 and step * loop.pole_bound() <= RK4_DISK_RADIUS:
        return errors  # every pole within RK4's half-disk: no decaying mode can grow (no eigenvalues needed)
    pole = loop.fastest_pole()
    pole_text = f"{pole.real:.4g} 1/s" if abs(pole.imag) < 1e-9 * abs(pole) else f"{pole:.4g} 1/s"
    if period > 0 and loop.sampling_unstable(period):
        radius = float(loop.sampled_radius(period).max())
        least = loop.minimum_rate()
        key = f"{step_name} (sampling 'zoh')" if zoh else "conditions.control.rate"
        got = f"{step:g} s" if zoh else f"{conditions.control.rate:g} Hz"
        need = f"a step of at most {1.0 / least:.3g} s" if zoh else f"at least {least:.4g} Hz"
        errors.append(
            f"{key}: {got} is too slow for {who}: its fastest closed-loop pole is {pole_text}, and measured and "
            f"held every {period:.4g} s the linearized error (a double integrator under this gain) grows where the "
            f"continuous loop decays (spectral radius {radius:.4g}); it needs {need}"
        )
    elif period == 0 and _rk4_unstable(loop, step) > 1.0:
        errors.append(
            f"{step_name}: the RK4 step {step:g} s is too long for {who}: its fastest closed-loop pole is "
            f"{pole_text}, and RK4 makes a decaying mode grow where |R(h lambda)| > 1 (h |lambda| > "
            f"{RK4_REAL_LIMIT:.3f} on the real axis; here |R| = {_rk4_unstable(loop, step):.4g}); use a step of "
            f"at most {_longest_rk4_step(loop, step):.3g} s"
        )
    return errors


def run_bytes(n: int, *, stages: int, samples: int, adaptive: bool = False) -> int:
    """Estimated memory of one run [bytes], before anything is allocated.

    Parameters
    ----------
    n : int
        Joints.
    stages : int
        RK4 stage times ``2N + 1`` of a compiled run (0 on the SciPy route): the grid holds them and the step
        times (the reference and the gain are evaluated inside the loop, from their nodes).
    samples : int
        Output samples.
    adaptive : bool
        The SciPy route: per sample its solution, the reference, the torque and a small array (measured
        364 bytes per sample for three joints).

    Returns
    -------
    int
    """
    if adaptive:
        return samples * (8 * (12 * n + 4) + 120)
    return 8 * (2 * stages + samples * (4 * n + 2))


def check_compiled_run(
    scenario: Scenario,
    finger_name: str,
    controller_name: str,
    *,
    conditions: Conditions,
    grid: StepGrid,
    zoh: bool,
    step_name: str = "`dt`",
    reference: JointReference | None = None,
) -> None:
    """Refuse a compiled run before anything is allocated: `closed_loop_errors`, and its memory (`run_bytes`).

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
    controller_name : str
    conditions : Conditions
    grid : StepGrid
        The run's steps.
    zoh : bool
    step_name : str
    reference : JointReference, optional
        See `closed_loop_errors`.

    Raises
    ------
    ScenarioError
        Listing every problem found.
    """
    errors = closed_loop_errors(
        scenario,
        finger_name,
        controller_name,
        conditions=conditions,
        step=grid.step,
        zoh=zoh,
        step_name=step_name,
        reference=reference,
    )
    n = scenario.fingers[finger_name].finger.n_joints
    need = run_bytes(n, stages=2 * grid.n_steps + 1, samples=len(grid.t_out))
    if need > _limits.MAX_RUN_BYTES:
        errors.append(
            f"{step_name}: {grid.n_steps} RK4 steps of {grid.step:g} s for the {n} joints of finger {finger_name!r} "
            f"would need about {need / 2**30:.3g} GiB, more than the {_limits.MAX_RUN_BYTES / 2**30:g} GiB allowed "
            f"(the limit MAX_RUN_BYTES); use a longer step or a shorter motion"
        )
    if errors:
        raise ScenarioError(errors)
