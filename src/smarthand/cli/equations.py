"""``smarthand equations``: the Lagrangian equations of motion M, C, G of one finger, as text or LaTeX."""

from __future__ import annotations

import argparse

from smarthand._validation import SmarthandError
from smarthand.cli.arguments import check_finger, scenario_from_args

__all__ = ["cmd_equations"]


def cmd_equations(args: argparse.Namespace) -> int:
    """Print the equations of motion of ``--finger`` and the scenario's parameters of it.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``equations`` command line.

    Returns
    -------
    int
        The exit code, 0.
    """
    from smarthand.dynamics.symbolic import format_equations

    scenario = scenario_from_args(args)
    check_finger(scenario, args.finger)
    setup = scenario.fingers[args.finger]
    if setup.spatial:
        raise SmarthandError(
            f"--finger {args.finger!r} is a spatial chain of a hand: its dynamics are computed by "
            "recursive algorithms (CRBA, RNEA), not derived symbolically; the equations are printed for planar fingers"
        )
    f = setup.finger
    print(format_equations(f.n_joints, fmt=args.format, finger_name=args.finger))
    c = "%" if args.format == "latex" else ""
    print(
        f"\n{c}Parameters of {args.finger!r}: L = {list(f.lengths)} m, m = {list(f.masses)} kg, "
        f"I = {list(f.inertias)} kg m^2, r = {list(f.com)} m, g = {scenario.gravity} m/s^2"
    )
    return 0
