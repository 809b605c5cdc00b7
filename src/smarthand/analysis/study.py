"""The paper's comparison: every finger under every controller, with metrics and health checks."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from smarthand._validation import SmarthandError
from smarthand.analysis.tuning import tune_scenario
from smarthand.control.error_response import pid_overshoot_pct, pid_poles
from smarthand.control.gains import lqr_riccati
from smarthand.control.riccati import definiteness
from smarthand.models.scenario import Scenario
from smarthand.simulation import SimulationResult, scenario_reference, simulate_compiled, simulate_scenario
from smarthand.simulation.metrics import Metrics, tracking_metrics

#: Simulation routes of a study: the compiled fixed-step engine, or the adaptive SciPy reference.
ENGINES = ("compiled", "scipy")

__all__ = [
    "ENGINES",
    "SimulationFailedError",
    "StudyResult",
    "lqr_warnings",
    "riccati_checks",
    "run_study",
    "weight_checks",
]


class SimulationFailedError(SmarthandError):
    """A run of a study did not reach its end time."""


@dataclass(frozen=True)
class StudyResult:
    """Runs keyed ``"controller/finger"``, their metrics, and the checks made on the way.

    Attributes
    ----------
    runs : dict of str to SimulationResult
    metrics : dict of str to Metrics
    checks : dict
        ``weights`` (definiteness of each Q, R, F), ``riccati`` (symmetry and
        semidefiniteness of P(t)), ``pid_closed_form`` (poles and the
        overshoot predicted by the linear error dynamics), ``hybrid_vs_exact_ik``
        (how far the hybrid runs' desired and actual angles are from the exact-IK LQR run's).
    warnings : list of str
        Findings a user should see (e.g. an indefinite Q).
    """

    runs: dict[str, SimulationResult]
    metrics: dict[str, Metrics]
    checks: dict
    warnings: list[str] = field(default_factory=list)


def weight_checks(scenario: Scenario, fingers: Sequence[str] | None = None) -> tuple[dict, list[str]]:
    """Definiteness of every LQR weight of `scenario`, and the warnings it calls for.

    Parameters
    ----------
    scenario : Scenario
        Its ``lqr`` weights, one set per finger, are checked.
    fingers : sequence of str, optional
        The fingers to check; default every finger with LQR weights.

    Returns
    -------
    checks : dict
        ``finger -> {"Q" | "R" | "F" -> {"definiteness": str, "min_eigenvalue": float}}``, with the
        definiteness as `smarthand.control.riccati.definiteness` names it.
    warnings : list of str
        One per finger whose ``Q`` is indefinite.
    """
    out: dict = {}
    warnings: list[str] = []
    for name, w in scenario.lqr.items():
        if fingers is not None and name not in fingers:
            continue
        out[name] = {}
        for key, M in (("Q", w.Q), ("R", w.R), ("F", w.F)):
            lam = np.linalg.eigvalsh(M)
            out[name][key] = {"definiteness": definiteness(M), "min_eigenvalue": float(lam[0])}
        if out[name]["Q"]["definiteness"] == "indefinite":
            warnings.append(
                f"LQR weight Q of finger {name!r} is indefinite (smallest eigenvalue "
                f"{out[name]['Q']['min_eigenvalue']:.4g}): the cost is not a sum of squares; "
                "run anyway because controllers.lqr.allow_indefinite_q = true"
            )
    return out, warnings


def riccati_checks(scenario: Scenario, fingers: Sequence[str], *, engine: str = "compiled") -> tuple[dict, list[str]]:
    """Symmetry and semidefiniteness of each finger's finite-time LQR solution P(t), and the warnings it calls for.

    The solutions are those the ``lqr`` controller runs with (memoised: `smarthand.control.gains.lqr_riccati`).

    Parameters
    ----------
    scenario : Scenario
    fingers : sequence of str
        Keys of ``scenario.fingers``.
    engine : {"compiled", "scipy"}
        The route the runs take: ``"compiled"`` solves with the fast solver, ``"scipy"`` with DOP853.

    Returns
    -------
    checks : dict
        ``finger -> {"success", "max_asymmetry", "min_eigenvalue_P", "P_positive_semidefinite"}``.
    warnings : list of str
        One per finger whose P(t), solved, is not positive semidefinite (a failed solution is refused by
        the controller itself).
    """
    out: dict = {}
    warnings: list[str] = []
    for name in fingers:
        ric = lqr_riccati(scenario, name, solver="fast" if engine == "compiled" else "dop853")
        out[name] = {
            "success": ric.success,
            "max_asymmetry": ric.max_asymmetry,
            "min_eigenvalue_P": ric.min_eigenvalue,
            "P_positive_semidefinite": ric.positive_semidefinite,
        }
        if ric.success and not ric.positive_semidefinite:
            warnings.append(
                f"Riccati solution P(t) of finger {name!r} is not positive semidefinite "
                f"(smallest eigenvalue {ric.min_eigenvalue:.4g})"
            )
    return out, warnings


def lqr_warnings(scenario: Scenario, controllers: Sequence[str], fingers: Sequence[str], *, engine: str) -> list[str]:
    """What a user should know before LQR runs start: an indefinite weight ``Q``, a P(t) not semidefinite.

    The warnings of `weight_checks` for the fingers under an LQR (``lqr``, ``lqr_inf``), and those of
    `riccati_checks` for the fingers under the finite-time LQR.

    Parameters
    ----------
    scenario : Scenario
    controllers : sequence of str
        The controllers that run (the hybrid runs use ``lqr``).
    fingers : sequence of str
        Keys of ``scenario.fingers``.
    engine : {"compiled", "scipy"}
        The route of the runs (which Riccati solver they use).

    Returns
    -------
    list of str
    """
    warnings: list[str] = []
    if any(c in ("lqr", "lqr_inf") for c in controllers):
        warnings += weight_checks(scenario, fingers)[1]
    if "lqr" in controllers:
        warnings += riccati_checks(scenario, fingers, engine=engine)[1]
    return warnings


def run_study(
    scenario: Scenario,
    *,
    controllers: Sequence[str] = ("pid", "lqr"),
    fingers: Sequence[str] | None = None,
    ik: str | None = None,
    hybrid: bool = True,
    engine: str = "compiled",
    dt: float = 1e-3,
    progress: Callable[[str, SimulationResult], None] | None = None,
) -> StudyResult:
    """Simulate every finger under every controller and measure each run.

    Runs are keyed ``"controller/finger"``. With `hybrid`, the paper's hybrid
    controller is added for each finger: the LQR tracking a desired motion
    whose joint angles come from ``scenario.hybrid_ik`` (ANFIS), keyed
    ``"anfis+lqr/finger"``.

    Parameters
    ----------
    scenario : Scenario
    controllers : sequence of str
        Registered controller names (``pid_ga`` is tuned first, `smarthand.analysis.tuning.tune_scenario`).
    fingers : sequence of str, optional
        Default: every finger of the scenario.
    ik : str, optional
        Inverse-kinematics method of the main runs; default each finger's ``ik``.
    hybrid : bool
        Add the hybrid runs (unless ``scenario.hybrid_ik`` is ``"none"``).
    engine : {"compiled", "scipy"}
        ``"compiled"``: fixed-step RK4 in Numba (`simulate_compiled`), step `dt`;
        ``"scipy"``: the adaptive reference route (`simulate_scenario`, DOP853 at
        the scenario's tolerances). On the paper's runs the two agree to 5e-9 rad.
    dt : float
        RK4 step of the compiled engine [s].
    progress : callable, optional
        Called as ``progress(key, result)`` after each run.
    """
    if engine not in ENGINES:
        raise SmarthandError(f"`engine` must be one of {list(ENGINES)}, got {engine!r}")
    fingers = list(scenario.fingers) if fingers is None else list(fingers)
    if "pid_ga" in controllers:
        scenario = tune_scenario(scenario, fingers)
    weights, warnings = weight_checks(scenario)
    riccati: dict = {}
    if "lqr" in controllers:
        riccati, riccati_warnings = riccati_checks(scenario, fingers, engine=engine)
        warnings += riccati_warnings
    runs: dict[str, SimulationResult] = {}
    metrics: dict[str, Metrics] = {}
    plan = []
    for name in fingers:
        plan += [(f"{ctrl}/{name}", name, ctrl, ik) for ctrl in controllers]
    if hybrid and scenario.hybrid_ik != "none":
        plan += [(f"{scenario.hybrid_ik}+lqr/{name}", name, "lqr", scenario.hybrid_ik) for name in fingers]
    refs = {}
    for key, name, ctrl, method in plan:
        if (name, method) not in refs:
            refs[name, method] = scenario_reference(scenario, name, ik=method)
        if engine == "compiled":
            res = simulate_compiled(scenario, name, ctrl, reference=refs[name, method], dt=dt)
        else:
            res = simulate_scenario(scenario, name, ctrl, reference=refs[name, method])
        if not res.success:
            raise SimulationFailedError(f"run {key} stopped before tf: {res.message}")
        runs[key] = res
        metrics[key] = tracking_metrics(res.t, res.e, res.tau)
        if progress is not None:
            progress(key, res)
    hybrid_vs_exact = {}
    for key, res in runs.items():
        ctrl, name = key.split("/")
        exact = runs.get(f"lqr/{name}")
        if ctrl.endswith("+lqr") and exact is not None:
            hybrid_vs_exact[key] = {
                "max_abs_q_des_difference_rad": float(np.max(np.abs(res.q_des - exact.q_des))),
                "max_abs_q_difference_rad": float(np.max(np.abs(res.q - exact.q))),
            }
    p = scenario.pid
    poles = pid_poles(p.kp, p.ki, p.kd)
    checks = {
        "weights": weights,
        "riccati": riccati,
        "pid_closed_form": {
            "poles_real": poles.real.tolist(),
            "poles_imag": poles.imag.tolist(),
            "overshoot_pct": pid_overshoot_pct(p.kp, p.ki, p.kd),
        },
        "hybrid_vs_exact_ik": hybrid_vs_exact,
        "engine": (
            {"name": "compiled", "integrator": "RK4", "step_s": dt}
            if engine == "compiled"
            else {"name": "scipy", "integrator": "DOP853", "rtol": scenario.rtol, "atol": scenario.atol}
        ),
    }
    return StudyResult(runs=runs, metrics=metrics, checks=checks, warnings=warnings)
