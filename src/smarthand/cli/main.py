"""The ``smarthand`` command: a thin layer over the library.

It is the only part of the package that reads configuration files, prints
and writes files. User mistakes end with a one-line ``smarthand: error: ...``
per problem on standard error and exit code 2; no traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import smarthand
from smarthand._validation import SmarthandError
from smarthand.analysis.metrics import METRIC_NAMES, tracking_metrics
from smarthand.analysis.study import ENGINES, StudyResult, run_study, weight_checks
from smarthand.cli.output import (
    atomic_directory,
    atomic_file,
    atomic_files,
    csv_text,
    json_text,
    provenance,
    uninterrupted,
)
from smarthand.cli.study import add_study_parsers
from smarthand.control.controllers import CONTROLLERS
from smarthand.kinematics.ik.base import IK_METHODS, make_ik_solver
from smarthand.models.scenario import Scenario, ScenarioError, default_scenario_text
from smarthand.simulation.closed_loop import scenario_ik_solver, validated_scenario

__all__ = ["main"]

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
FIGURES = {
    "pid/thumb": "fig5_pid_thumb.png",
    "pid/index": "fig6_pid_index.png",
    "lqr/thumb": "fig7_lqr_thumb.png",
    "lqr/index": "fig8_lqr_index.png",
    "anfis+lqr/thumb": "fig9_anfis_lqr_thumb.png",
    "anfis+lqr/index": "fig10_anfis_lqr_index.png",
}
_LABELS = {"pid": "PID controller", "lqr": "finite-time LQR", "anfis+lqr": "hybrid ANFIS + finite-time LQR"}
_METRIC_HEADERS = {
    "overshoot_pct": "overshoot [%]",
    "settling_time_s": "settling [s]",
    "rms_error_rad": "RMS e [rad]",
    "iae_rad_s": "IAE [rad s]",
    "final_error_rad": "e(tf) [rad]",
    "peak_torque_Nm": "peak |tau| [N m]",
    "effort_N2m2s": "effort [N^2 m^2 s]",
}


def _scenario(path: str | None) -> Scenario:
    return validated_scenario(path)


def _file_stem(key: str) -> str:
    """``"anfis+lqr/thumb"`` -> ``"anfis_lqr_thumb"``."""
    return key.replace("/", "_").replace("+", "_")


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
        "PID closed-form check (perfect feedback linearization): poles "
        + ", ".join(f"{a:.5g}{b:+.5g}j" for a, b in zip(pid["poles_real"], pid["poles_imag"]))
        + f"; predicted overshoot {pid['overshoot_pct']:.4f} % for every joint.",
        "",
    ]
    for key, d in study.checks["hybrid_vs_exact_ik"].items():
        lines.append(
            f"Hybrid run {key}: desired angles within {d['max_abs_q_des_difference_rad']:.2g} rad and "
            f"actual angles within {d['max_abs_q_difference_rad']:.2g} rad of the exact-IK LQR run."
        )
    lines.append("")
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
        study = run_study(
            scenario, controllers=scenario.compare, ik=args.ik, engine=args.engine, dt=args.dt, progress=progress
        )
        (tmp / "runs").mkdir()
        for key, res in study.runs.items():
            atomic_file(tmp / "runs" / f"{_file_stem(key)}.csv", csv_text(res))
        fingers = {name: s.finger for name, s in scenario.fingers.items()}
        paths = {name: np.array([s.path.start, s.path.end]) for name, s in scenario.fingers.items()}
        figs = {
            "fig4_workspace.png": plot_workspace(
                fingers, object_center=scenario.object_center, object_side=scenario.object_side, paths=paths
            )
        }
        for key, res in study.runs.items():
            ctrl, finger = key.split("/")
            fname = FIGURES.get(key, f"fig_{_file_stem(key)}.png")
            figs[fname] = plot_tracking(res, title=f"{_LABELS.get(ctrl, ctrl)}, {finger}")
        for fname, fig in figs.items():
            fig.savefig(tmp / fname, dpi=120)
        payload = {
            "runs": {k: m.as_dict() for k, m in study.metrics.items()},
            "checks": study.checks,
            "warnings": study.warnings,
            **provenance(scenario, args),
        }
        atomic_file(tmp / "metrics.json", json_text(payload))
        atomic_file(tmp / "metrics.md", _metrics_markdown(study, scenario))
    print()
    print(metrics_table(study))
    print()
    print(f"PID closed form: predicted overshoot {study.checks['pid_closed_form']['overshoot_pct']:.4f} % per joint")
    print(f"wrote {out}/: " + ", ".join(sorted(figs)) + ", metrics.json, metrics.md, runs/*.csv")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from smarthand.simulation.closed_loop import simulate_scenario
    from smarthand.simulation.compiled import simulate_compiled

    scenario = _scenario(args.config)
    _check_finger(scenario, args.finger)
    _refuse_existing(args, Path(args.out), _sidecar(Path(args.out)))
    if args.dt_out is not None and not (np.isfinite(args.dt_out) and 0 < args.dt_out <= scenario.tf - scenario.t0):
        raise SmarthandError(f"--dt-out must be in (0, {scenario.tf - scenario.t0:g}] s, got {args.dt_out}")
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
    _write_with_sidecar(
        Path(args.out), csv_text(res), {"metrics": m, "success": res.success, "message": res.message}, scenario, args
    )
    print(
        f"{args.controller}/{args.finger}: {len(res.t)} samples to {args.out}; "
        f"RMS error {', '.join(f'{v:.4g}' for v in m['rms_error_rad'])} rad"
    )
    return 0


def cmd_equations(args: argparse.Namespace) -> int:
    from smarthand.dynamics.symbolic import format_equations

    scenario = _scenario(args.config)
    _check_finger(scenario, args.finger)
    f = scenario.fingers[args.finger].finger
    print(format_equations(f.n_joints, fmt=args.format, finger_name=args.finger))
    c = "%" if args.format == "latex" else ""
    print(
        f"\n{c}Parameters of {args.finger!r}: L = {list(f.lengths)} m, m = {list(f.masses)} kg, "
        f"I = {list(f.inertias)} kg m^2, r = {list(f.com)} m, g = {scenario.gravity} m/s^2"
    )
    return 0


def _read_targets(path: str) -> np.ndarray:
    try:
        with open(path, encoding="utf-8") as fh:
            header = fh.readline().strip().split(",")
            if [h.strip() for h in header] != ["x", "y"]:
                raise SmarthandError(
                    f"--targets {path!r} must have the header 'x,y' (metres), got {','.join(header)!r}"
                )
            rows = []
            for lineno, line in enumerate(fh, start=2):
                if not line.strip():
                    continue
                try:
                    x, y = (float(v) for v in line.split(","))
                except ValueError:
                    raise SmarthandError(
                        f"--targets {path!r} line {lineno}: expected two numbers 'x,y', got {line.strip()!r}"
                    ) from None
                if not (np.isfinite(x) and np.isfinite(y)):
                    raise SmarthandError(f"--targets {path!r} line {lineno}: coordinates must be finite, got {x}, {y}")
                rows.append((x, y))
    except UnicodeDecodeError:
        raise SmarthandError(f"--targets {path!r} is not UTF-8 text") from None
    if not rows:
        raise SmarthandError(f"--targets {path!r} holds no target rows")
    return np.array(rows)


def _ik_solver(scenario: Scenario, finger: str, method: str, model: str | None):
    if model is None:
        return scenario_ik_solver(scenario, finger, method)
    if method != "anfis":
        raise SmarthandError(f"--model goes with --method anfis, got --method {method!r}")
    from smarthand.kinematics.ik.anfis import ANFISIK

    return ANFISIK.load(model, scenario.fingers[finger].finger)


def cmd_ik(args: argparse.Namespace) -> int:
    scenario = _scenario(args.config)
    _check_finger(scenario, args.finger)
    _refuse_existing(args, Path(args.out), _sidecar(Path(args.out)))
    targets = _read_targets(args.targets)
    res = _ik_solver(scenario, args.finger, args.method, args.model).solve(targets)
    n = res.q.shape[1]
    cols = ["x", "y"] + [f"q_{j + 1}" for j in range(n)] + ["position_error_m", "reachable"]
    lines = [",".join(cols)]
    for p, q, err, ok in zip(targets, res.q, res.position_error, res.reachable):
        lines.append(",".join([f"{v:.17g}" for v in (*p, *q, err)] + ["true" if ok else "false"]))
    _write_with_sidecar(
        Path(args.out), "\n".join(lines) + "\n", {"success": res.success, "message": res.message}, scenario, args
    )
    n_bad = int(np.count_nonzero(~res.reachable))
    print(
        f"{args.method} inverse kinematics of {len(targets)} targets for {args.finger!r} to {args.out}: "
        f"max position error {np.max(res.position_error):.3g} m; {n_bad} unreachable"
    )
    if n_bad:
        print(
            f"smarthand: warning: {n_bad} target(s) not reached within the joint limits (flagged reachable = false)",
            file=sys.stderr,
        )
    return 0


def cmd_train_anfis(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from smarthand.kinematics.ik.anfis import ANFISIK

    scenario = _scenario(args.config)
    _check_finger(scenario, args.finger)
    finger = scenario.fingers[args.finger].finger
    opts = dict(scenario.ik_options.get("anfis", {}))
    seed = opts.pop("seed", 0)
    out = Path(args.out or f"anfis-{args.finger}.npz")
    _refuse_existing(args, out, _sidecar(out))
    total = finger.n_independent * int(opts.get("epochs", 50))
    start = time.perf_counter()
    with tqdm(total=total, desc=f"training ANFIS ({args.finger})", unit="epoch", file=sys.stderr) as bar:

        def callback(coordinate: int, epoch: int, train: float, check: float) -> None:
            bar.set_postfix(network=coordinate + 1, rmse=f"{train:.2e}")
            bar.update(1)

        try:
            solver = ANFISIK(finger, rng=seed, callback=callback, **opts)
        except TypeError as exc:
            raise SmarthandError(f"ik.anfis: {exc}") from None
    elapsed = time.perf_counter() - start
    tmp = out.with_name(f".{out.name}.partial")
    report = solver.training
    if not report.success:
        raise SmarthandError(f"ANFIS training failed: {report.message}; nothing was written")
    record = {
        "training_seconds": elapsed,
        "success": report.success,
        "message": report.message,
        "final_training_rmse_rad": list(report.final_rmse),
        **provenance(scenario, args),
    }
    try:
        solver.save(tmp)
        with uninterrupted():
            tmp.replace(out)
            atomic_file(_sidecar(out), json_text(record))
    finally:
        tmp.unlink(missing_ok=True)
    print(
        f"trained {finger.n_independent} ANFIS networks for {args.finger!r} in {elapsed:.2f} s (seed {seed}): "
        f"{report.message}; saved to {out}"
    )
    return 0


def cmd_ik_benchmark(args: argparse.Namespace) -> int:
    from smarthand.analysis.ik_benchmark import benchmark_ik

    scenario = _scenario(args.config)
    if args.n_targets < 1:
        raise SmarthandError(f"--n-targets must be >= 1, got {args.n_targets}")
    if args.out:
        _refuse_existing(args, Path(args.out))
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
        )
        print(f"wrote {args.out}")
    return 0


def _refuse_existing(args: argparse.Namespace, *paths: Path) -> None:
    """Refuse, before any work, to replace existing outputs without ``--force``."""
    if not args.force:
        for path in paths:
            if path.exists():
                raise SmarthandError(f"output file {str(path)!r} already exists; pass --force to replace it")


def _sidecar(out: Path) -> Path:
    return out.with_name(out.name + ".json")


def _write_with_sidecar(out: Path, text: str, summary: dict, scenario: Scenario, args: argparse.Namespace) -> None:
    """Write `out` and, beside it, ``<out>.json`` recording what produced it."""
    atomic_files({out: text, _sidecar(out): json_text({**summary, **provenance(scenario, args)})})


def _check_finger(scenario: Scenario, finger: str) -> None:
    if finger not in scenario.fingers:
        raise SmarthandError(f"--finger must be one of {sorted(scenario.fingers)}, got {finger!r}")


def cmd_config_show(args: argparse.Namespace) -> int:
    sys.stdout.write(default_scenario_text())
    return 0


def _add_engine_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--engine",
        choices=list(ENGINES),
        default="compiled",
        help="compiled: fixed-step RK4 in Numba, cached on disk (default); scipy: the adaptive reference",
    )
    p.add_argument("--dt", type=float, default=1e-3, help="RK4 step of the compiled engine [s] (default 0.001)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="smarthand", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"smarthand {smarthand.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("reproduce", help="run the paper's study: figures 4-8, metrics, CSV time series")
    p.add_argument("--out", default="smarthand-out", help="output directory (default: ./smarthand-out)")
    p.add_argument("--config", help="scenario TOML file merged over the default (see `smarthand config show`)")
    p.add_argument(
        "--ik",
        choices=sorted(IK_METHODS),
        help="inverse kinematics of the desired motion (default: each finger's `ik` key: analytic thumb, Newton index)",
    )
    _add_engine_arguments(p)
    p.add_argument("--force", action="store_true", help="replace the output directory if it exists")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("simulate", help="simulate one finger under one controller and write a CSV")
    p.add_argument("--finger", required=True, help="finger name (thumb, index)")
    p.add_argument("--controller", required=True, choices=sorted(CONTROLLERS))
    p.add_argument("--config", help="scenario TOML file")
    p.add_argument("--dt-out", type=float, help="output sampling [s] (default: simulation.dt_out = 0.01)")
    p.add_argument("--ik", choices=sorted(IK_METHODS), help="inverse kinematics of the desired motion")
    p.add_argument("--out", required=True, help="CSV file to write")
    _add_engine_arguments(p)
    p.add_argument("--force", action="store_true", help="replace the output file if it exists")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("equations", help="print the Lagrangian equations of motion M, C, G")
    p.add_argument("--finger", required=True, help="finger name (thumb, index)")
    p.add_argument("--format", choices=["text", "latex"], default="text")
    p.add_argument("--config", help="scenario TOML file")
    p.set_defaults(func=cmd_equations)

    p = sub.add_parser("ik", help="inverse kinematics of fingertip targets read from a CSV (x,y in metres)")
    p.add_argument("--finger", required=True, help="finger name (thumb, index)")
    p.add_argument("--method", required=True, choices=sorted(IK_METHODS))
    p.add_argument("--targets", required=True, help="CSV with header x,y [m]")
    p.add_argument("--out", required=True, help="CSV to write: x, y, q_1..n [rad], position_error_m, reachable")
    p.add_argument("--model", help="a trained ANFIS file from `smarthand train-anfis` (with --method anfis)")
    p.add_argument("--config", help="scenario TOML file")
    p.add_argument("--force", action="store_true", help="replace the output file if it exists")
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("train-anfis", help="train the ANFIS inverse kinematics of one finger and save it")
    p.add_argument("--finger", required=True, help="finger name (thumb, index)")
    p.add_argument("--out", help="file to write (default: anfis-FINGER.npz)")
    p.add_argument("--config", help="scenario TOML file (options from its [ik.anfis] table)")
    p.add_argument("--force", action="store_true", help="replace the output file if it exists")
    p.set_defaults(func=cmd_train_anfis)

    p = sub.add_parser("ik-benchmark", help="compare the inverse-kinematics methods on held-out targets")
    p.add_argument("--out", help="JSON file to write")
    p.add_argument("--n-targets", type=int, default=500, help="held-out targets per finger (default 500)")
    p.add_argument("--ga-targets", type=int, default=50, help="of which the slow GA solves the first N (default 50)")
    p.add_argument("--seed", type=int, default=12345, help="seed of the held-out targets")
    p.add_argument("--config", help="scenario TOML file")
    p.add_argument("--force", action="store_true", help="replace the output file if it exists")
    p.set_defaults(func=cmd_ik_benchmark)

    p = sub.add_parser("config", help="scenario files")
    csub = p.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    c = csub.add_parser("show", help="print the default scenario (the paper's Table 1) as TOML")
    c.set_defaults(func=cmd_config_show)

    add_study_parsers(sub)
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
