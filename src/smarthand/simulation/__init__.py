"""Closed-loop simulation of the nonlinear finger dynamics."""

from smarthand.simulation.closed_loop import SimulationResult, scenario_reference, simulate, simulate_scenario

__all__ = ["SimulationResult", "scenario_reference", "simulate", "simulate_scenario"]
