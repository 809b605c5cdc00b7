"""From the parsed command line to the library's inputs: the scenario of ``--config`` and ``--preset``, a finger."""

from __future__ import annotations

import argparse

from smarthand._validation import SmarthandError
from smarthand.models.scenario import Scenario
from smarthand.simulation import validated_scenario

__all__ = ["check_finger", "scenario_from_args"]


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The command's scenario: ``--config`` merged over ``--preset``, validated before any work.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``config`` and, where the command has it, ``preset`` (else the paper's).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Every problem of the file at once.
    """
    presets = {"preset": args.preset} if "preset" in vars(args) else {}
    return validated_scenario(args.config, **presets)


def check_finger(scenario: Scenario, finger: str) -> None:
    """Refuse a ``--finger`` the scenario does not have.

    Parameters
    ----------
    scenario : Scenario
    finger : str
        The ``--finger`` given.
    """
    if finger not in scenario.fingers:
        raise SmarthandError(f"--finger must be one of {sorted(scenario.fingers)}, got {finger!r}")
