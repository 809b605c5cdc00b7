"""``smarthand study robustness`` and ``smarthand study sweep``: robustness studies, written as tables and figures.

The studies are computed by `smarthand.analysis.robustness` and
`smarthand.analysis.sweep` (with their summaries and worst runs); here they are
checked from the command line's options, run with a progress bar, and written.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from smarthand import _limits
from smarthand._validation import SmarthandError
from smarthand.cli.arguments import scenario_from_args
from smarthand.cli.output import (
    atomic_directory,
    atomic_file,
    json_text,
    provenance,
    refuse_existing,
    table_csv,
    table_markdown,
    write_table,
)
from smarthand.cli.report import write_report
from smarthand.models.scenario import Scenario, ScenarioError

__all__ = ["cmd_study_robustness", "cmd_study_sweep"]


def _csv_list(text: str, name: str) -> list[str]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise SmarthandError(f"{name} must be a comma-separated list, got {text!r}")
    return items


def _check_common(args: argparse.Namespace) -> None:
    if args.format == "parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise SmarthandError("--format parquet needs pyarrow: pip install 'smarthand[parquet]'") from None
    if args.scheduler is not None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise SmarthandError("--scheduler needs Dask's distributed: pip install 'smarthand[dask]'") from None
    if not (isinstance(args.chunk_size, int) and args.chunk_size >= 1):
        raise SmarthandError(f"--chunk-size must be an integer >= 1, got {args.chunk_size}")
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise SmarthandError(f"--dt must be a positive number of seconds, got {args.dt}")
    refuse_existing([Path(args.out)], force=args.force)


def _fingers(args: argparse.Namespace, scenario: Scenario) -> list[str]:
    fingers = _csv_list(args.fingers, "--fingers") if args.fingers else list(scenario.fingers)
    bad = [f for f in fingers if f not in scenario.fingers]
    if bad:
        raise SmarthandError(f"--fingers must name fingers of {sorted(scenario.fingers)}, got {bad[0]!r}")
    return fingers


def _check_duration(d: float) -> float:
    if not (math.isfinite(d) and 0 < d <= 1e4):
        raise SmarthandError(f"--duration must be a number of seconds in (0, 1e4], got {d}")
    return d


def _report_failures(table, runs: int, what: str) -> bool:
    """Print the failed runs of a study's `table` on standard error, grouped by reason; whether all failed.

    Parameters
    ----------
    table : Table
        The study's table.
    runs : int
        How many runs there were.
    what : str
        What a run is called (``"runs"``, ``"points"``).
    """
    from smarthand.analysis.robustness import failure_reasons

    groups = failure_reasons(table)
    failed = sum(count for _, _, count, _ in groups)
    if not failed:
        return False
    every = failed == runs
    head = "error: every run failed" if every else "warning: some runs failed"
    print(f"smarthand: {head}: {failed} of {runs} {what}, by reason:", file=sys.stderr)
    for label, _, count, example in groups:
        print(f"  {label}: {count} {what}: {example}", file=sys.stderr)
    return every


def _progress_bar(total: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="run", file=sys.stderr, smoothing=0.1)


def cmd_study_robustness(args: argparse.Namespace) -> int:
    """Run a Monte Carlo study (`robustness_study`) and write its table, summary, record and figures.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``study robustness`` command line.

    Returns
    -------
    int
        The exit code: 0, or 1 if every run failed (the outputs, which record why, are written).
    """
    from smarthand.analysis.robustness import (
        Perturbation,
        check_robustness_study,
        robustness_study,
        time_scaled,
        worst_runs,
    )
    from smarthand.analysis.tables import summarize
    from smarthand.control import compiled_controllers

    _check_common(args)
    if not (isinstance(args.n, int) and args.n >= 1):
        raise SmarthandError(f"--n must be an integer >= 1, got {args.n}")
    for name in ("mass", "inertia", "length", "com"):
        v = getattr(args, name)
        if not 0 <= v < 1:
            raise SmarthandError(f"--{name} must be a relative half-width in [0, 1), got {v}")
    perturbation = Perturbation(mass=args.mass, inertia=args.inertia, length=args.length, com=args.com)
    controllers = _csv_list(args.controllers, "--controllers")
    bad = [c for c in controllers if c not in compiled_controllers()]
    if bad:
        raise SmarthandError(f"--controllers must name controllers of {compiled_controllers()}, got {bad[0]!r}")
    scenario = scenario_from_args(args)
    fingers = _fingers(args, scenario)
    for d in args.duration or []:
        _check_duration(d)
    durations = args.duration or [scenario.tf - scenario.t0]
    if args.seed < 0:
        raise SmarthandError(f"--seed must be a non-negative integer, got {args.seed}")
    check_robustness_study(
        scenario,
        n=args.n,
        controllers=controllers,
        fingers=fingers,
        durations=durations,
        dt=args.dt,
        names={"n": "--n", "dt": "--dt"},
    )
    if scenario.conditions.model.active:
        print("smarthand: warning: conditions.model is not used: the study draws its own plants", file=sys.stderr)
    total = args.n * len(controllers) * len(fingers) * len(durations)
    out = Path(args.out)
    print(
        f"smarthand study robustness: {args.n} plants x {len(controllers)} controllers x {len(fingers)} fingers "
        f"x {len(durations)} durations = {total} runs into {out}/",
        flush=True,
    )
    with atomic_directory(out, force=args.force) as tmp:
        if "pid_ga" in controllers:  # tuned first (memoised), so that the bar's ETA counts runs only
            from smarthand.analysis.tuning import tune_pid

            for d in durations:
                for finger in fingers:
                    print(f"tuning pid_ga for {finger}, {d:g} s motion (differential evolution) ...", flush=True)
                    tune_pid(time_scaled(scenario, d), finger)
        with _progress_bar(total, "robustness") as bar:
            res = robustness_study(
                scenario,
                n=args.n,
                controllers=controllers,
                fingers=fingers,
                durations=durations,
                perturbation=perturbation,
                seed=args.seed,
                dt=args.dt,
                scheduler=args.scheduler,
                chunk_size=args.chunk_size,
                progress=bar.update,
            )
        from smarthand.plotting.robustness import plot_boxes, plot_worst_runs

        table_path = write_table(res.table, tmp / "results", args.format)
        summary = summarize(res.table)
        atomic_file(tmp / "summary.csv", table_csv(summary))
        atomic_file(tmp / "summary.md", table_markdown(summary))
        figures = []
        for d in res.scenarios:
            tag = f"{d:g}s"
            plot_boxes(res.table, duration=d).savefig(tmp / f"box_{tag}.png", dpi=110)
            worst = {f"{w.controller}, {w.finger}, run {w.run}": w.result for w in worst_runs(res, d)}
            if worst:
                title = f"Worst run (largest RMS error) of each controller, motion of {d:g} s"
                plot_worst_runs(worst, title=title).savefig(tmp / f"worst_{tag}.png", dpi=110)
            figures += [f"box_{tag}.png"] + ([f"worst_{tag}.png"] if worst else [])
        record = {
            "n_simulations": res.n_simulations,
            "elapsed_s": res.elapsed_s,
            "failed_simulations": int(np.sum(~res.table["success"][res.table["joint"] == 1])),
            "pid_ga_gains": {f"{d:g}": g for d, g in res.gains.items()},
            "noise_seeds": res.seeds,
            **provenance(scenario, args),
        }
        atomic_file(tmp / "study.json", json_text(record))
        write_report(tmp, name=out.name)
    print(table_markdown(summary))
    print(f"{res.n_simulations} runs in {res.elapsed_s:.1f} s")
    print(f"wrote {out}/: {table_path.name}, summary.csv, summary.md, study.json, report.html, " + ", ".join(figures))
    return 1 if _report_failures(res.table, res.n_simulations, "runs") else 0


def _parse_axis(text: str, name: str) -> tuple[str, np.ndarray]:
    """A sweep axis: ``kp=1:1000:7`` (7 values log-spaced from 1 to 1000), ``kp=lin:1:10:5`` (linear), or ``kp=1,2,5``.

    Parameters
    ----------
    text : str
        The option's value.
    name : str
        The option (``--x``, ``--y``), for the messages.

    Returns
    -------
    param : str
        The parameter's name.
    values : ndarray
        Its values, each > 0.
    """
    param, sep, spec = text.partition("=")
    if not sep or not param:
        raise SmarthandError(f"{name} must be PARAM=LOW:HIGH:COUNT or PARAM=V1,V2,..., got {text!r}")
    parts = spec.split(":")
    try:
        if len(parts) == 1:
            count = spec.count(",") + 1
            if count <= _limits.MAX_AXIS_POINTS:
                values = np.array([float(v) for v in spec.split(",")])
        else:
            linear = parts[0] == "lin"
            lo, hi, count = float(parts[-3]), float(parts[-2]), int(parts[-1])
            if len(parts) != (4 if linear else 3) or count < 1 or not 0 < lo <= hi < math.inf:
                raise ValueError
            if count <= _limits.MAX_AXIS_POINTS:  # refused below, before anything is allocated
                values = np.linspace(lo, hi, count) if linear else np.geomspace(lo, hi, count)
    except (ValueError, IndexError):
        raise SmarthandError(
            f"{name} must be PARAM=LOW:HIGH:COUNT (log-spaced), PARAM=lin:LOW:HIGH:COUNT or PARAM=V1,V2,... "
            f"with 0 < LOW <= HIGH, got {text!r}"
        ) from None
    if count > _limits.MAX_AXIS_POINTS:
        raise SmarthandError(
            f"{name} must have at most {_limits.MAX_AXIS_POINTS} values (the limit MAX_AXIS_POINTS), got {count}"
        )
    if not np.all(np.isfinite(values) & (values > 0)):
        raise SmarthandError(f"{name} values must be positive numbers, got {text!r}")
    return param.strip(), values


def cmd_study_sweep(args: argparse.Namespace) -> int:
    """Run a gain sweep (`gain_sweep`) and write its table, best points (`best_points`), record and heat maps.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``study sweep`` command line.

    Returns
    -------
    int
        The exit code: 0, or 1 if every point failed (the outputs, which record why, are written).
    """
    from smarthand.analysis.robustness import check_study_size, time_scaled
    from smarthand.analysis.sweep import BYTES_PER_POINT, SWEEP_PARAMETERS, best_points, gain_sweep
    from smarthand.simulation.grid import control_step
    from smarthand.simulation.preparation import condition_errors

    _check_common(args)
    if args.controller not in SWEEP_PARAMETERS:
        raise SmarthandError(f"--controller must be one of {sorted(SWEEP_PARAMETERS)}, got {args.controller!r}")
    x = _parse_axis(args.x, "--x")
    y = _parse_axis(args.y, "--y")
    allowed = SWEEP_PARAMETERS[args.controller]
    for flag, (param, _) in (("--x", x), ("--y", y)):
        if param not in allowed:
            raise SmarthandError(f"{flag} parameter of {args.controller} must be one of {list(allowed)}, got {param!r}")
    if x[0] == y[0]:
        raise SmarthandError(f"--x and --y must sweep two different parameters, got {x[0]!r} twice")
    scenario = scenario_from_args(args)
    if args.duration is not None:
        scenario = time_scaled(scenario, _check_duration(args.duration))
    fingers = _fingers(args, scenario)
    total = len(x[1]) * len(y[1]) * len(fingers)
    joints = sum(scenario.fingers[f].finger.n_joints for f in fingers)
    check_study_size(
        total,
        len(x[1]) * len(y[1]) * joints,
        f"--x x --y = {len(x[1])} x {len(y[1])} points x {len(fingers)} fingers",
        per_run=BYTES_PER_POINT,
    )
    step = control_step(args.dt, scenario.conditions, scenario.dt_out, False)
    shared = condition_errors(scenario, conditions=scenario.conditions, step=step, step_name="--dt")
    if shared:
        raise ScenarioError(shared)
    out = Path(args.out)
    print(f"smarthand study sweep: {args.controller}, {x[0]} x {y[0]} = {total} runs into {out}/", flush=True)
    with atomic_directory(out, force=args.force) as tmp:
        with _progress_bar(total, "sweep") as bar:
            res = gain_sweep(
                scenario,
                args.controller,
                x,
                y,
                fingers=fingers,
                dt=args.dt,
                scheduler=args.scheduler,
                chunk_size=args.chunk_size,
                progress=bar.update,
            )
        from smarthand.plotting.robustness import plot_heatmap

        table_path = write_table(res.table, tmp / "results", args.format)
        for finger in fingers:
            plot_heatmap(res, finger).savefig(tmp / f"heatmap_{finger}.png", dpi=110)
        summary = best_points(res)
        atomic_file(tmp / "summary.csv", table_csv(summary))
        atomic_file(tmp / "summary.md", table_markdown(summary))
        record = {"elapsed_s": res.elapsed_s, "cost_grids": res.cost, **provenance(scenario, args)}
        atomic_file(tmp / "study.json", json_text(record))
        write_report(tmp, name=out.name)
    print(table_markdown(summary))
    heatmaps = ", ".join(f"heatmap_{f}.png" for f in fingers)
    print(f"wrote {out}/: {table_path.name}, summary.csv, summary.md, study.json, report.html, {heatmaps}")
    return 1 if _report_failures(res.table, total, "points") else 0
