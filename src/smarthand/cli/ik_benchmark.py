"""``smarthand ik-benchmark``: the inverse-kinematics methods compared on held-out targets, as a table and JSON."""

from __future__ import annotations

import argparse
from pathlib import Path

from smarthand import _limits
from smarthand._validation import SmarthandError
from smarthand.cli.arguments import scenario_from_args
from smarthand.cli.output import atomic_file, json_text, provenance, refuse_existing
from smarthand.kinematics.ik.base import make_ik_solver
from smarthand.simulation import scenario_ik_solver

__all__ = ["cmd_ik_benchmark"]


def cmd_ik_benchmark(args: argparse.Namespace) -> int:
    """Benchmark every inverse-kinematics method on each finger; print the table, write ``--out`` (JSON) if given.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``ik-benchmark`` command line.

    Returns
    -------
    int
        The exit code, 0.
    """
    from smarthand.analysis.ik_benchmark import benchmark_ik

    scenario = scenario_from_args(args)
    if args.n_targets < 1:
        raise SmarthandError(f"--n-targets must be >= 1, got {args.n_targets}")
    if args.n_targets > _limits.MAX_IK_TARGETS:
        raise SmarthandError(
            f"--n-targets must be at most {_limits.MAX_IK_TARGETS} (the limit MAX_IK_TARGETS), got {args.n_targets}"
        )
    if not 1 <= args.ga_targets <= _limits.MAX_GA_TARGETS:
        raise SmarthandError(
            f"--ga-targets must be in [1, {_limits.MAX_GA_TARGETS}] (the limit MAX_GA_TARGETS), got {args.ga_targets}"
        )
    if args.seed < 0:
        raise SmarthandError(f"--seed must be a non-negative integer, got {args.seed}")
    if args.out:
        refuse_existing([Path(args.out)], force=args.force)
    rows = []
    for name, setup in scenario.fingers.items():
        methods = [m for m in ("analytic", "newton", "ga", "anfis") if m != "analytic" or setup.finger.n_joints == 2]
        factories = {m: (lambda m=m, name=name: scenario_ik_solver(scenario, name, m)) for m in methods}
        # what the input transform buys: the same ANFIS fed raw (x, y), with a 5 x 5 grid of bells
        factories["anfis, raw (x, y) inputs"] = lambda name=name: make_ik_solver(
            "anfis", scenario.fingers[name].finger, inputs="cartesian", n_mfs=(5, 5), mf="gbell"
        )
        print(f"benchmarking {', '.join(methods)} on {args.n_targets} held-out targets of {name!r} ...", flush=True)
        rows += benchmark_ik(
            setup.finger,
            factories,
            n_targets=args.n_targets,
            rng=args.seed,
            n_targets_for={"ga": min(args.n_targets, args.ga_targets)},
        )
    head = (
        "| finger | method | targets | position RMS [m] | position max [m] | joint RMS [rad] | joint max [rad] "
        "| reached | time/target [s] | setup (training) [s] |"
    )
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        lines.append(
            f"| {r.finger} | {r.method} | {r.n_targets} | {r.position_rms_m:.3g} | {r.position_max_m:.3g} | "
            f"{r.joint_rms_rad:.3g} | {r.joint_max_rad:.3g} | {100 * r.reached_fraction:.0f} % | "
            f"{r.time_per_target_s:.3g} | {r.setup_time_s:.3g} |"
        )
    print("\n".join(lines))
    if args.out:
        atomic_file(
            Path(args.out),
            json_text({"rows": [r.as_dict() for r in rows], "seed": args.seed, **provenance(scenario, args)}),
            force=args.force,
            keep=True,  # refused before the work: a file in the way now appeared meanwhile; keep the results
        )
        print(f"wrote {args.out}")
    return 0
