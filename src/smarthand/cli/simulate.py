"""``smarthand simulate``: one finger under one controller, written as a CSV time series with its record."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from smarthand._validation import SmarthandError
from smarthand.cli.arguments import check_finger, check_ik, scenario_from_args
from smarthand.cli.output import csv_text, refuse_existing, sidecar, write_with_sidecar
from smarthand.simulation.metrics import tracking_metrics

__all__ = ["cmd_simulate"]


def cmd_simulate(args: argparse.Namespace) -> int:
    """Simulate ``--finger`` under ``--controller`` and write ``--out`` (CSV) and ``<out>.json``.

    A ``pid_ga`` run tunes its gains first (`smarthand.analysis.tuning.tune_scenario`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``simulate`` command line.

    Returns
    -------
    int
        The exit code: 0, or 1 if the integrator stopped before tf (nothing is written).
    """
    from smarthand.analysis.study import lqr_warnings
    from smarthand.simulation import simulate_compiled, simulate_scenario
    from smarthand.simulation.grid import MAX_STEPS

    scenario = scenario_from_args(args)
    check_finger(scenario, args.finger)
    check_ik(scenario, [args.finger], args.ik)
    out = Path(args.out)
    refuse_existing([out, sidecar(out)], force=args.force)
    span = scenario.tf - scenario.t0
    if args.dt_out is not None and not (np.isfinite(args.dt_out) and 0 < args.dt_out <= span):
        raise SmarthandError(f"--dt-out must be in (0, {span:g}] s, got {args.dt_out}")
    if (
        args.engine == "compiled"
        and args.dt_out is not None
        and args.dt_out < args.dt
        and span / args.dt_out > MAX_STEPS
    ):
        # the RK4 steps land on the output samples: here --dt-out, not --dt, sets the step
        raise SmarthandError(
            f"--dt-out must give at most {MAX_STEPS:.0e} RK4 steps over [t0, tf] = [{scenario.t0:g}, "
            f"{scenario.tf:g}] s: at least {span / MAX_STEPS:.3g} s, got {args.dt_out:g}"
        )
    warnings = lqr_warnings(scenario, [args.controller], [args.finger], engine=args.engine)
    for w in warnings:
        print(f"smarthand: warning: {w}", file=sys.stderr, flush=True)
    if args.controller == "pid_ga":
        from smarthand.analysis.tuning import tune_scenario

        scenario = tune_scenario(scenario, [args.finger])
    if args.engine == "compiled":
        res = simulate_compiled(scenario, args.finger, args.controller, ik=args.ik, dt_out=args.dt_out, dt=args.dt)
    else:
        res = simulate_scenario(scenario, args.finger, args.controller, ik=args.ik, dt_out=args.dt_out)
    if not res.success:
        last = f"{res.t[-1]:.6g} s" if len(res.t) else "the first output sample"
        print(
            f"smarthand: error: the integrator stopped before tf (last sample at {last}): {res.message}; "
            "nothing was written",
            file=sys.stderr,
        )
        return 1
    m = tracking_metrics(res.t, res.e, res.tau).as_dict()
    write_with_sidecar(
        out,
        csv_text(res),
        {"metrics": m, "success": res.success, "message": res.message, "warnings": warnings},
        scenario,
        args,
    )
    print(
        f"{args.controller}/{args.finger}: {len(res.t)} samples to {args.out}; "
        f"RMS error {', '.join(f'{v:.4g}' for v in m['rms_error_rad'])} rad"
    )
    return 0
