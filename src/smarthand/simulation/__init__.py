"""Closed-loop simulation of the nonlinear finger dynamics."""

from smarthand.simulation.closed_loop import (
    SimulationDivergedError,
    SimulationResult,
    check_reachability,
    reachability_errors,
    scenario_ik_solver,
    scenario_reference,
    simulate,
    simulate_scenario,
    validated_scenario,
)
from smarthand.simulation.compiled import BatchResult, BatchRun, perturbed_runs, simulate_batch, simulate_compiled

__all__ = [
    "BatchResult",
    "BatchRun",
    "perturbed_runs",
    "simulate_batch",
    "simulate_compiled",
    "SimulationDivergedError",
    "SimulationResult",
    "check_reachability",
    "scenario_ik_solver",
    "scenario_reference",
    "simulate",
    "simulate_scenario",
    "reachability_errors",
    "validated_scenario",
]
