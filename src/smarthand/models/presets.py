"""Factories for the paper's fingers (Table 1), used by tests, examples and the CLI."""

from __future__ import annotations

from smarthand.models.finger import Finger
from smarthand.models.scenario_files import default_scenario

__all__ = ["paper_thumb", "paper_index"]


def paper_thumb() -> Finger:
    """The paper's two-link thumb (Table 1; limits q1 in [0, 90] deg, q2 in [-80, 0] deg)."""
    return default_scenario().fingers["thumb"].finger


def paper_index() -> Finger:
    """The paper's three-link index finger (Table 1; q3 = 0.7 q2; base offset d = 0)."""
    return default_scenario().fingers["index"].finger
