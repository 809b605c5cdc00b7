"""Closed-loop simulation of the nonlinear finger dynamics: the adaptive SciPy route and the compiled engine.

``preparation`` (validation, reachability, the reference of a scenario's
finger), ``grid`` (output samples and RK4 steps), ``closed_loop`` (the SciPy
route), ``compiled/`` (the Numba engine), ``result`` and ``metrics`` (what a
run gives, and its tracking metrics).
"""

from smarthand.simulation.closed_loop import simulate, simulate_scenario
from smarthand.simulation.compiled import BatchResult, BatchRun, RunMetric, simulate_batch, simulate_compiled
from smarthand.simulation.metrics import METRIC_NAMES, Metrics, settling_time, tracking_metrics
from smarthand.simulation.preparation import (
    check_reachability,
    reachability_errors,
    scenario_ik_solver,
    scenario_reference,
    validated_scenario,
)
from smarthand.simulation.result import RUNAWAY_TORQUE, SimulationDivergedError, SimulationResult

__all__ = [
    "METRIC_NAMES",
    "RUNAWAY_TORQUE",
    "BatchResult",
    "BatchRun",
    "Metrics",
    "RunMetric",
    "SimulationDivergedError",
    "SimulationResult",
    "check_reachability",
    "reachability_errors",
    "scenario_ik_solver",
    "scenario_reference",
    "settling_time",
    "simulate",
    "simulate_batch",
    "simulate_compiled",
    "simulate_scenario",
    "tracking_metrics",
    "validated_scenario",
]
