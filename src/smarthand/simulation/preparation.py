"""What a run needs from a scenario: whole-scenario validation with reachability, the IK solver, the reference.

`scenario_reference` is memoised on what the reference depends on (the
finger, its path, the IK method and options, the horizon), so that the
SciPy route, the compiled engine and its batches share one reference per
distinct motion.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from smarthand._validation import SmarthandError
from smarthand.control.controllers import CONTROLLERS
from smarthand.kinematics.ik.base import IK_METHODS, IKSolver, make_ik_solver
from smarthand.kinematics.reference import JointReference, PathOutsideWorkspaceError, joint_reference
from smarthand.kinematics.workspace import unreachable_targets
from smarthand.models.scenario import FingerSetup, Scenario, ScenarioError
from smarthand.models.scenario_files import load_scenario
from smarthand.trajectory.cubic import cubic_trajectory

__all__ = [
    "check_reachability",
    "reachability_errors",
    "scenario_ik_solver",
    "scenario_reference",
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
    preset : {"paper", "realistic"}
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
    method = scenario.fingers[finger_name].ik if method is None else method
    if method not in IK_METHODS:
        raise ScenarioError([f"{where}: must be one of {sorted(IK_METHODS)}, got {method!r}"])
    options = tuple(sorted((k, _hashable(v)) for k, v in scenario.ik_options.get(method, {}).items()))
    return method, options


def _ik_solver(finger, finger_name: str, method: str, options: tuple) -> IKSolver:
    opts = {k: list(v) if isinstance(v, tuple) else v for k, v in options}
    if "seed" in opts:
        opts["rng"] = opts.pop("seed")
    try:
        return make_ik_solver(method, finger, **opts)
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
