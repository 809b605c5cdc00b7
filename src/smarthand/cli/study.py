"""``smarthand study robustness`` and ``smarthand study sweep``: tables, summaries and figures of robustness studies."""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from smarthand._validation import SmarthandError
from smarthand.cli.output import atomic_directory, atomic_file, json_text, provenance
from smarthand.models.scenario import PRESETS, Scenario

__all__ = ["add_study_parsers", "table_csv", "table_markdown"]

FORMATS = ("csv", "parquet")
DEFAULT_CONTROLLERS = "pid,lqr,lqr_inf,pid_ga"


def table_csv(table) -> str:
    """A `Table` as CSV; numbers with 17 significant digits (they read back bit for bit), NaN and inf as written."""
    names = list(table.columns)
    cols = [table[k] for k in names]
    lines = [",".join(names)]
    for row in zip(*cols):
        cells = []
        for v in row:
            if isinstance(v, (bool, np.bool_)):
                cells.append("true" if v else "false")
            elif isinstance(v, (float, np.floating)):
                cells.append(f"{float(v):.17g}")
            elif isinstance(v, str) and ("," in v or '"' in v):
                cells.append('"' + v.replace('"', '""') + '"')
            else:
                cells.append(str(v))
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def table_markdown(table, *, digits: int = 4) -> str:
    """A `Table` as a Markdown table (numbers to `digits` significant digits)."""
    names = list(table.columns)

    def cell(v) -> str:
        if isinstance(v, (float, np.floating)):
            return "n/a" if math.isnan(v) else f"{float(v):.{digits}g}"
        return str(v)

    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in zip(*(table[k] for k in names))]
    return "\n".join(lines) + "\n"


def _write_table(table, path: Path, fmt: str) -> Path:
    if fmt == "csv":
        path = path.with_suffix(".csv")
        atomic_file(path, table_csv(table))
        return path
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = path.with_suffix(".parquet")
    cols = {k: (v.astype(str) if v.dtype == object else v) for k, v in table.columns.items()}
    pq.write_table(pa.table(cols), path)
    return path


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
    out = Path(args.out)
    if out.exists() and not args.force:
        kind = "directory" if out.is_dir() else "file"
        raise SmarthandError(f"output {kind} {str(out)!r} already exists; pass --force to replace it")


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


def _progress_bar(total: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="run", file=sys.stderr, smoothing=0.1)


def _scenario(args: argparse.Namespace) -> Scenario:
    from smarthand.simulation.closed_loop import validated_scenario

    return validated_scenario(args.config, preset=args.preset)


def cmd_study_robustness(args: argparse.Namespace) -> int:
    from smarthand.analysis.robustness import Perturbation, robustness_study, summarize
    from smarthand.simulation.compiled import COMPILED_CONTROLLERS, simulate_compiled

    _check_common(args)
    if not (isinstance(args.n, int) and args.n >= 1):
        raise SmarthandError(f"--n must be an integer >= 1, got {args.n}")
    for name in ("mass", "inertia", "length", "com"):
        v = getattr(args, name)
        if not 0 <= v < 1:
            raise SmarthandError(f"--{name} must be a relative half-width in [0, 1), got {v}")
    perturbation = Perturbation(mass=args.mass, inertia=args.inertia, length=args.length, com=args.com)
    controllers = _csv_list(args.controllers, "--controllers")
    bad = [c for c in controllers if c not in COMPILED_CONTROLLERS]
    if bad:
        raise SmarthandError(f"--controllers must name controllers of {sorted(COMPILED_CONTROLLERS)}, got {bad[0]!r}")
    scenario = _scenario(args)
    fingers = _fingers(args, scenario)
    for d in args.duration or []:
        _check_duration(d)
    durations = args.duration or [scenario.tf - scenario.t0]
    if args.seed < 0:
        raise SmarthandError(f"--seed must be a non-negative integer, got {args.seed}")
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
            from smarthand.analysis.robustness import time_scaled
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

        table_path = _write_table(res.table, tmp / "results", args.format)
        summary = summarize(res.table)
        atomic_file(tmp / "summary.csv", table_csv(summary))
        atomic_file(tmp / "summary.md", table_markdown(summary))
        figures = []
        rms = res.table["rms_error_rad"]
        for d, sc in res.scenarios.items():
            tag = f"{d:g}s"
            plot_boxes(res.table, duration=d).savefig(tmp / f"box_{tag}.png", dpi=110)
            worst = {}
            for ctrl in controllers:
                mask = (res.table["duration_s"] == d) & (res.table["controller"] == ctrl) & res.table["success"]
                if not mask.any():
                    continue
                i = int(np.flatnonzero(mask)[np.nanargmax(rms[mask])])
                finger, run = res.table["finger"][i], int(res.table["run"][i])
                cond = replace(sc.conditions, sensor=replace(sc.conditions.sensor, seed=int(res.seeds[run])))
                traj = simulate_compiled(sc, finger, ctrl, dt=args.dt, plant=res.plants[finger][run], conditions=cond)
                worst[f"{ctrl}, {finger}, run {run}"] = traj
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
    print(table_markdown(summary))
    print(f"{res.n_simulations} runs in {res.elapsed_s:.1f} s")
    print(f"wrote {out}/: {table_path.name}, summary.csv, summary.md, study.json, " + ", ".join(figures))
    return 0


def _parse_axis(text: str, name: str) -> tuple[str, np.ndarray]:
    """``kp=1:1000:7`` (7 values log-spaced from 1 to 1000), ``kp=lin:1:10:5`` (linear), or ``kp=1,2,5``."""
    param, sep, spec = text.partition("=")
    if not sep or not param:
        raise SmarthandError(f"{name} must be PARAM=LOW:HIGH:COUNT or PARAM=V1,V2,..., got {text!r}")
    parts = spec.split(":")
    try:
        if len(parts) == 1:
            values = np.array([float(v) for v in spec.split(",")])
        else:
            linear = parts[0] == "lin"
            lo, hi, count = float(parts[-3]), float(parts[-2]), int(parts[-1])
            if len(parts) != (4 if linear else 3) or count < 1 or not 0 < lo <= hi < math.inf:
                raise ValueError
            values = np.linspace(lo, hi, count) if linear else np.geomspace(lo, hi, count)
    except (ValueError, IndexError):
        raise SmarthandError(
            f"{name} must be PARAM=LOW:HIGH:COUNT (log-spaced), PARAM=lin:LOW:HIGH:COUNT or PARAM=V1,V2,... "
            f"with 0 < LOW <= HIGH, got {text!r}"
        ) from None
    if not np.all(np.isfinite(values) & (values > 0)):
        raise SmarthandError(f"{name} values must be positive numbers, got {text!r}")
    return param.strip(), values


def cmd_study_sweep(args: argparse.Namespace) -> int:
    from smarthand.analysis.robustness import SWEEP_PARAMETERS, gain_sweep, time_scaled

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
    scenario = _scenario(args)
    if args.duration is not None:
        scenario = time_scaled(scenario, _check_duration(args.duration))
    fingers = _fingers(args, scenario)
    total = len(x[1]) * len(y[1]) * len(fingers)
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
        from smarthand.analysis.robustness import Table
        from smarthand.plotting.robustness import plot_heatmap

        table_path = _write_table(res.table, tmp / "results", args.format)
        best = {"finger": [], x[0]: [], y[0]: [], "ise_rad2_s": [], "failed_points": []}
        for finger in fingers:
            c = res.cost[finger]
            plot_heatmap(res, finger).savefig(tmp / f"heatmap_{finger}.png", dpi=110)
            best["finger"].append(finger)
            best["failed_points"].append(int(np.isnan(c).sum()))
            if np.isfinite(c).any():
                iy, ix = np.unravel_index(np.nanargmin(c), c.shape)
                best[x[0]].append(float(x[1][ix]))
                best[y[0]].append(float(y[1][iy]))
                best["ise_rad2_s"].append(float(c[iy, ix]))
            else:
                for k in (x[0], y[0], "ise_rad2_s"):
                    best[k].append(math.nan)
        summary = Table({k: np.array(v, dtype=object if k == "finger" else None) for k, v in best.items()})
        atomic_file(tmp / "summary.csv", table_csv(summary))
        atomic_file(tmp / "summary.md", table_markdown(summary))
        record = {"elapsed_s": res.elapsed_s, "cost_grids": res.cost, **provenance(scenario, args)}
        atomic_file(tmp / "study.json", json_text(record))
    print(table_markdown(summary))
    heatmaps = ", ".join(f"heatmap_{f}.png" for f in fingers)
    print(f"wrote {out}/: {table_path.name}, summary.csv, summary.md, study.json, {heatmaps}")
    return 0


def _common_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", help="scenario TOML file merged over the preset (see `smarthand config show`)")
    p.add_argument(
        "--preset",
        choices=list(PRESETS),
        default="paper",
        help="scenario preset under --config: paper (ideal, default) or realistic (noise, 0.015 N m limit, 1 kHz)",
    )
    p.add_argument("--fingers", help="comma-separated fingers (default: all)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--format", choices=list(FORMATS), default="csv", help="results table format (default csv)")
    p.add_argument("--scheduler", help="address of a Dask scheduler (default: this machine's cores)")
    p.add_argument("--chunk-size", type=int, default=250, help="runs per parallel batch (default 250)")
    p.add_argument("--dt", type=float, default=1e-3, help="RK4 step [s] (default 0.001)")
    p.add_argument("--force", action="store_true", help="replace the output directory if it exists")


def add_study_parsers(sub) -> None:
    """Add ``study robustness`` and ``study sweep`` to the CLI's subparsers."""
    p = sub.add_parser("study", help="robustness studies: Monte Carlo over perturbed plants, sweeps over gains")
    ssub = p.add_subparsers(dest="study_command", required=True, metavar="STUDY")

    r = ssub.add_parser("robustness", help="Monte Carlo over plant perturbations, every controller and finger")
    r.add_argument("--n", type=int, required=True, help="perturbed plants (runs per controller, finger, duration)")
    r.add_argument(
        "--controllers", default=DEFAULT_CONTROLLERS, help=f"comma-separated (default {DEFAULT_CONTROLLERS})"
    )
    r.add_argument(
        "--duration",
        type=float,
        action="append",
        help="motion duration [s], repeatable (default: the scenario's tf - t0); e.g. --duration 20 --duration 1",
    )
    for name in ("mass", "inertia", "length", "com"):
        default = 0.2 if name in ("mass", "inertia") else 0.0
        r.add_argument(
            f"--{name}",
            type=float,
            default=default,
            help=f"plant {name} factor uniform in [1 - A, 1 + A] per link (default {default:g})",
        )
    r.add_argument("--seed", type=int, default=0, help="seed of the plants and noise (default 0)")
    _common_arguments(r)
    r.set_defaults(func=cmd_study_robustness)

    s = ssub.add_parser("sweep", help="a grid over two gains or weights of one controller, with a heat map")
    s.add_argument(
        "--controller",
        required=True,
        help="pid, pd (kp, ki, kd); pid_torque (kp_scale, ki_scale, kd_scale); lqr, lqr_inf (q_scale, r_scale)",
    )
    s.add_argument(
        "--x", required=True, help="PARAM=LOW:HIGH:COUNT (log-spaced), PARAM=lin:LOW:HIGH:COUNT or PARAM=V1,V2"
    )
    s.add_argument("--y", required=True, help="the second parameter, as --x")
    s.add_argument("--duration", type=float, help="motion duration [s] (default: the scenario's)")
    _common_arguments(s)
    s.set_defaults(func=cmd_study_sweep)
