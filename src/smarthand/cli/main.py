"""The ``smarthand`` command: a thin layer over the library.

It is the only part of the package that reads configuration files, prints
and writes files. User mistakes end with a one-line ``smarthand: error: ...``
per problem on standard error and exit code 2; no traceback.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

import smarthand
from smarthand._validation import SmarthandError
from smarthand.analysis.metrics import METRIC_NAMES, tracking_metrics
from smarthand.analysis.study import StudyResult, run_study, weight_checks
from smarthand.cli.output import atomic_directory, atomic_file, csv_text, json_text
from smarthand.control.controllers import CONTROLLERS
from smarthand.models.scenario import Scenario, ScenarioError, default_scenario, default_scenario_text, load_scenario
from smarthand.simulation.closed_loop import check_reachability

__all__ = ["main"]

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
FIGURES = {"pid/thumb": "fig5_pid_thumb.png", "pid/index": "fig6_pid_index.png",
           "lqr/thumb": "fig7_lqr_thumb.png", "lqr/index": "fig8_lqr_index.png"}
_METRIC_HEADERS = {"overshoot_pct": "overshoot [%]", "settling_time_s": "settling [s]", "rms_error_rad": "RMS e [rad]",
                   "iae_rad_s": "IAE [rad s]", "final_error_rad": "e(tf) [rad]", "peak_torque_Nm": "peak |tau| [N m]",
                   "effort_N2m2s": "effort [N^2 m^2 s]"}


def _scenario(path: str | None) -> Scenario:
    scenario = default_scenario() if path is None else load_scenario(path)
    check_reachability(scenario)
    return scenario


def _provenance(scenario: Scenario) -> dict:
    deps = {}
    for dist in ("numpy", "scipy", "sympy", "matplotlib"):
        try:
            deps[dist] = version(dist)
        except PackageNotFoundError:
            deps[dist] = None
    return {"smarthand_version": smarthand.__version__, "python": platform.python_version(),
            "platform": platform.platform(), "dependencies": deps, "scenario": scenario.raw}


def _fmt(v: float) -> str:
    if not np.isfinite(v):
        return "not settled"
    return f"{v:.4g}"


def metrics_table(study: StudyResult) -> str:
    """A Markdown table: one row per run and joint."""
    head = "| run | joint | " + " | ".join(_METRIC_HEADERS[k] for k in METRIC_NAMES) + " |"
    lines = [head, "|" + "---|" * (len(METRIC_NAMES) + 2)]
    for key, m in study.metrics.items():
        d = m.as_dict()
        for j in range(len(d["rms_error_rad"])):
            lines.append(f"| {key} | q{j + 1} | " + " | ".join(_fmt(d[k][j]) for k in METRIC_NAMES) + " |")
    return "\n".join(lines)


def _metrics_markdown(study: StudyResult, scenario: Scenario) -> str:
    pid = study.checks["pid_closed_form"]
    lines = [
        f"# smarthand reproduce — metrics (smarthand {smarthand.__version__})",
        "",
        f"Horizon {scenario.t0:g}–{scenario.tf:g} s, outputs every {scenario.dt_out:g} s; e = q_d − q. "
        "Definitions: see `smarthand.analysis.metrics`.",
        "",
        metrics_table(study),
        "",
        f"PID closed-form check (perfect feedback linearization): poles "
        + ", ".join(f"{a:.5g}{b:+.5g}j" for a, b in zip(pid["poles_real"], pid["poles_imag"]))
        + f"; predicted overshoot {pid['overshoot_pct']:.4f} % for every joint.",
        "",
    ]
    if study.warnings:
        lines += ["## Warnings", ""] + [f"- {w}" for w in study.warnings] + [""]
    return "\n".join(lines)


def cmd_reproduce(args: argparse.Namespace) -> int:
    scenario = _scenario(args.config)
    # import here: Matplotlib is only needed for the figures
    from smarthand.plotting.figures import plot_tracking, plot_workspace

    out = Path(args.out)
    _, warnings = weight_checks(scenario)
    for w in warnings:
        print(f"smarthand: warning: {w}", file=sys.stderr)
    start = time.perf_counter()

    def progress(key: str, res) -> None:
        print(f"  ran {key:<12} ({res.nfev} dynamics evaluations, {time.perf_counter() - start:5.1f} s)", flush=True)

    print(f"smarthand {smarthand.__version__}: reproducing the paper's study into {out}/")
    with atomic_directory(out, force=args.force) as tmp:
        study = run_study(scenario, progress=progress)
        (tmp / "runs").mkdir()
        for key, res in study.runs.items():
            atomic_file(tmp / "runs" / f"{key.replace('/', '_')}.csv", csv_text(res))
        fingers = {name: s.finger for name, s in scenario.fingers.items()}
        paths = {name: np.array([s.path.start, s.path.end]) for name, s in scenario.fingers.items()}
        figs = {"fig4_workspace.png": plot_workspace(fingers, object_center=scenario.object_center,
                                                     object_side=scenario.object_side, paths=paths)}
        for key, fname in FIGURES.items():
            if key in study.runs:
                ctrl, finger = key.split("/")
                label = {"pid": "PID controller", "lqr": "finite-time LQR"}[ctrl]
                figs[fname] = plot_tracking(study.runs[key], title=f"{label}, {finger}")
        for fname, fig in figs.items():
            fig.savefig(tmp / fname, dpi=120)
        payload = {"runs": {k: m.as_dict() for k, m in study.metrics.items()}, "checks": study.checks,
                   "warnings": study.warnings, **_provenance(scenario)}
        atomic_file(tmp / "metrics.json", json_text(payload))
        atomic_file(tmp / "metrics.md", _metrics_markdown(study, scenario))
    print()
    print(metrics_table(study))
    print()
    print(f"PID closed form: predicted overshoot {study.checks['pid_closed_form']['overshoot_pct']:.4f} % per joint")
    print(f"wrote {out}/: fig4_workspace.png, " + ", ".join(FIGURES.values())
          + ", metrics.json, metrics.md, runs/*.csv")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from smarthand.simulation.closed_loop import simulate_scenario

    scenario = _scenario(args.config)
    if args.finger not in scenario.fingers:
        raise SmarthandError(f"--finger must be one of {sorted(scenario.fingers)}, got {args.finger!r}")
    if args.dt_out is not None and not (np.isfinite(args.dt_out) and 0 < args.dt_out <= scenario.tf - scenario.t0):
        raise SmarthandError(f"--dt-out must be in (0, {scenario.tf - scenario.t0:g}] s, got {args.dt_out}")
    res = simulate_scenario(scenario, args.finger, args.controller, dt_out=args.dt_out)
    atomic_file(Path(args.out), csv_text(res), force=args.force)
    m = tracking_metrics(res.t, res.e, res.tau).as_dict()
    print(f"{args.controller}/{args.finger}: {len(res.t)} samples to {args.out}; "
          f"RMS error {', '.join(f'{v:.4g}' for v in m['rms_error_rad'])} rad")
    if not res.success:
        print(f"smarthand: error: the run stopped early: {res.message}", file=sys.stderr)
        return 1
    return 0


def cmd_equations(args: argparse.Namespace) -> int:
    from smarthand.dynamics.symbolic import format_equations

    scenario = _scenario(args.config)
    if args.finger not in scenario.fingers:
        raise SmarthandError(f"--finger must be one of {sorted(scenario.fingers)}, got {args.finger!r}")
    f = scenario.fingers[args.finger].finger
    print(format_equations(f.n_joints, fmt=args.format, finger_name=args.finger))
    c = "%" if args.format == "latex" else ""
    print(f"\n{c}Parameters of {args.finger!r}: L = {list(f.lengths)} m, m = {list(f.masses)} kg, "
          f"I = {list(f.inertias)} kg m^2, r = {list(f.com)} m, g = {scenario.gravity} m/s^2")
    return 0


def cmd_config_show(args: argparse.Namespace) -> int:
    sys.stdout.write(default_scenario_text())
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="smarthand", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"smarthand {smarthand.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("reproduce", help="run the paper's study: figures 4-8, metrics, CSV time series")
    p.add_argument("--out", default="smarthand-out", help="output directory (default: ./smarthand-out)")
    p.add_argument("--config", help="scenario TOML file merged over the default (see `smarthand config show`)")
    p.add_argument("--force", action="store_true", help="replace the output directory if it exists")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("simulate", help="simulate one finger under one controller and write a CSV")
    p.add_argument("--finger", required=True, help="finger name (thumb, index)")
    p.add_argument("--controller", required=True, choices=sorted(CONTROLLERS))
    p.add_argument("--config", help="scenario TOML file")
    p.add_argument("--dt-out", type=float, help="output sampling [s] (default: simulation.dt_out = 0.01)")
    p.add_argument("--out", required=True, help="CSV file to write")
    p.add_argument("--force", action="store_true", help="replace the output file if it exists")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("equations", help="print the Lagrangian equations of motion M, C, G")
    p.add_argument("--finger", required=True, help="finger name (thumb, index)")
    p.add_argument("--format", choices=["text", "latex"], default="text")
    p.add_argument("--config", help="scenario TOML file")
    p.set_defaults(func=cmd_equations)

    p = sub.add_parser("config", help="scenario files")
    csub = p.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    c = csub.add_parser("show", help="print the default scenario (the paper's Table 1) as TOML")
    c.set_defaults(func=cmd_config_show)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``smarthand`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except ScenarioError as exc:
        for line in exc.errors:
            print(f"smarthand: error: {line}", file=sys.stderr)
        return EXIT_USAGE
    except SmarthandError as exc:
        print(f"smarthand: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("smarthand: interrupted; no partial output was kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        print(f"smarthand: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
