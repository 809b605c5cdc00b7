"""The ``smarthand`` command: a thin layer over the library.

It is the only part of the package that reads configuration files, prints
and writes files. User mistakes end with a one-line ``smarthand: error: ...``
per problem on standard error and exit code 2; no traceback.
"""

from __future__ import annotations

# Only light imports here: the console script imports this module before `main` can catch a Ctrl-C, so the
# library (NumPy, Numba, ~0.8 s) is imported inside the functions, under `main`'s signal handling.
import argparse
import os
import sys

import smarthand
from smarthand.cli.signals import handled_signals, interruption

__all__ = ["build_parser", "main"]

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
DEFAULT_CONTROLLERS = "pid,lqr,lqr_inf,pid_ga"
#: What ``smarthand --help`` says first (plain text: the help is not rendered).
DESCRIPTION = "Design, simulate and compare controllers for a smart prosthetic hand."
EPILOG = "Run 'smarthand COMMAND --help' for a command's options; 'smarthand reproduce' runs the paper's study."


def _command(sub, name: str, *, help: str) -> argparse.ArgumentParser:
    """A command's parser: its one-line help in the list of commands, and atop its own ``--help`` page."""
    return sub.add_parser(name, help=help, description=help[0].upper() + help[1:] + ".")


def _add_engine_arguments(p: argparse.ArgumentParser) -> None:
    from smarthand.analysis.study import ENGINES

    p.add_argument(
        "--engine",
        choices=list(ENGINES),
        default="compiled",
        help="compiled: fixed-step RK4 in Numba, cached on disk (default); scipy: the adaptive reference",
    )
    p.add_argument("--dt", type=float, default=1e-3, help="RK4 step of the compiled engine [s] (default 0.001)")


def _add_preset_argument(p: argparse.ArgumentParser) -> None:
    from smarthand.models.scenario_files import PRESETS

    p.add_argument(
        "--preset",
        choices=list(PRESETS),
        default="paper",
        help="scenario preset under --config: paper (ideal, default), realistic (noise, 0.015 N m limit, 1 kHz), "
        "five-finger (14 joints) or anatomical (20 joints) hand",
    )


def _add_study_arguments(p: argparse.ArgumentParser) -> None:
    from smarthand.cli.output import TABLE_FORMATS

    p.add_argument("--config", help="scenario TOML file merged over the preset (see 'smarthand config show')")
    _add_preset_argument(p)
    p.add_argument("--fingers", help="comma-separated fingers (default: all)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--format", choices=list(TABLE_FORMATS), default="csv", help="results table format (default csv)")
    p.add_argument("--scheduler", help="address of a Dask scheduler (default: this machine's cores)")
    p.add_argument("--chunk-size", type=int, default=250, help="runs per parallel batch (default 250)")
    p.add_argument("--dt", type=float, default=1e-3, help="RK4 step [s] (default 0.001)")
    p.add_argument("--force", action="store_true", help="replace the output directory if it exists")


def _add_study_parsers(sub) -> None:
    from smarthand.cli.arguments import in_cli_language
    from smarthand.cli.grasp import add_study_grasp_parser
    from smarthand.cli.study import cmd_study_robustness, cmd_study_sweep

    p = _command(sub, "study", help="robustness studies: Monte Carlo over perturbed plants, sweeps over gains")
    ssub = p.add_subparsers(dest="study_command", required=True, metavar="STUDY")

    r = _command(ssub, "robustness", help="Monte Carlo over plant perturbations, every controller and finger")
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
    _add_study_arguments(r)
    r.set_defaults(func=in_cli_language(cmd_study_robustness, durations="--duration"))

    s = _command(ssub, "sweep", help="a grid over two gains or weights of one controller, with a heat map")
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
    _add_study_arguments(s)
    s.set_defaults(func=in_cli_language(cmd_study_sweep))
    add_study_grasp_parser(ssub)


def _add_export_parsers(sub) -> None:
    from smarthand.cli.arguments import in_cli_language
    from smarthand.cli.export import add_export_c_parser, cmd_export_urdf
    from smarthand.models.hand_presets import HAND_PRESETS

    p = _command(
        sub,
        "export",
        help="write a hand for other tools: urdf (links, joints, limits, couplings); c (a controller as C99)",
    )
    esub = p.add_subparsers(dest="export_command", required=True, metavar="FORMAT")

    u = _command(
        esub, "urdf", help="write a hand preset as URDF: links with inertials, revolute joints, mimic couplings"
    )
    u.epilog = (
        "The hand comes from a hand preset, or from --config merged over the scenario preset of that name "
        "(its [hand] table, or a planar scenario's fingers). Beside the URDF, OUT.json records the palm link, "
        "the hand's orientation and gravity (not part of URDF) and what produced the file."
    )
    u.add_argument(
        "--preset",
        default="paper",
        metavar="{" + ",".join(HAND_PRESETS) + "}",
        help="hand preset: paper (the paper's thumb and index, 5 joints, default), five-finger (14 joints), "
        "anatomical (20 joints)",
    )
    u.add_argument("--config", help="scenario TOML file merged over the scenario preset of --preset")
    u.add_argument("--out", required=True, help="URDF file to write (and OUT.json, its record)")
    u.add_argument("--force", action="store_true", help="replace the output file if it exists")
    u.set_defaults(func=in_cli_language(cmd_export_urdf))
    add_export_c_parser(esub, _command)


def build_parser() -> argparse.ArgumentParser:
    """The command line's parser: every command, its options, and the function that runs it (``func``).

    Returns
    -------
    argparse.ArgumentParser
    """
    from smarthand.cli.arguments import in_cli_language
    from smarthand.cli.config import cmd_config_show
    from smarthand.cli.equations import cmd_equations
    from smarthand.cli.grasp import add_grasp_parser
    from smarthand.cli.ik import cmd_ik
    from smarthand.cli.ik_benchmark import cmd_ik_benchmark
    from smarthand.cli.report import cmd_report
    from smarthand.cli.reproduce import cmd_reproduce
    from smarthand.cli.simulate import cmd_simulate
    from smarthand.cli.train_anfis import cmd_train_anfis
    from smarthand.control.controllers import CONTROLLERS
    from smarthand.kinematics.ik.base import IK_METHODS

    parser = argparse.ArgumentParser(prog="smarthand", description=DESCRIPTION, epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"smarthand {smarthand.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = _command(sub, "reproduce", help="run the paper's study: figures 4-10, metrics, CSV time series")
    p.add_argument("--out", default="smarthand-out", help="output directory (default: ./smarthand-out)")
    p.add_argument("--config", help="scenario TOML file merged over the preset (see 'smarthand config show')")
    _add_preset_argument(p)
    p.add_argument(
        "--ik",
        choices=sorted(IK_METHODS),
        help="inverse kinematics of the desired motion (default: each finger's ik key: analytic thumb, Newton index)",
    )
    _add_engine_arguments(p)
    p.add_argument("--force", action="store_true", help="replace the output directory if it exists")
    p.set_defaults(func=in_cli_language(cmd_reproduce))

    p = _command(sub, "simulate", help="simulate one finger under one controller and write a CSV")
    p.add_argument("--finger", required=True, help="finger name (thumb, index; a hand's: also middle, ring, little)")
    p.add_argument(
        "--controller",
        required=True,
        choices=sorted(CONTROLLERS),
        help="the paper's pid and lqr (finite-time); lqr_inf (algebraic Riccati), pd (computed torque), "
        "pid_torque (no model), pid_ga (PID gains tuned by a genetic algorithm first)",
    )
    p.add_argument("--config", help="scenario TOML file merged over the preset")
    _add_preset_argument(p)
    p.add_argument("--dt-out", type=float, help="output sampling [s] (default: simulation.dt_out = 0.01)")
    p.add_argument("--ik", choices=sorted(IK_METHODS), help="inverse kinematics of the desired motion")
    p.add_argument("--out", required=True, help="CSV file to write")
    _add_engine_arguments(p)
    p.add_argument("--force", action="store_true", help="replace the output file if it exists")
    p.set_defaults(func=in_cli_language(cmd_simulate))

    p = _command(sub, "equations", help="print the Lagrangian equations of motion M, C, G")
    p.add_argument("--finger", required=True, help="finger name (thumb, index)")
    p.add_argument("--format", choices=["text", "latex"], default="text", help="text (default) or LaTeX")
    p.add_argument("--config", help="scenario TOML file merged over the preset")
    _add_preset_argument(p)
    p.set_defaults(func=in_cli_language(cmd_equations))

    p = _command(sub, "ik", help="inverse kinematics of fingertip targets read from a CSV (x,y in metres)")
    p.add_argument("--finger", required=True, help="finger name (thumb, index)")
    p.add_argument(
        "--method",
        required=True,
        choices=sorted(IK_METHODS),
        help="analytic (closed form, two links), newton, ga (genetic algorithm), anfis (trained first, or --model)",
    )
    p.add_argument("--targets", required=True, help="CSV with header x,y [m]")
    p.add_argument("--out", required=True, help="CSV to write: x, y, q_1..n [rad], position_error_m, reachable")
    p.add_argument("--model", help="a trained ANFIS file from 'smarthand train-anfis' (with --method anfis)")
    p.add_argument("--config", help="scenario TOML file")
    p.add_argument("--force", action="store_true", help="replace the output file if it exists")
    p.set_defaults(func=in_cli_language(cmd_ik, path="--model"))

    p = _command(sub, "train-anfis", help="train the ANFIS inverse kinematics of one finger and save it")
    p.add_argument("--finger", required=True, help="finger name (thumb, index)")
    p.add_argument("--out", help="file to write (default: anfis-FINGER.npz)")
    p.add_argument("--config", help="scenario TOML file (options from its [ik.anfis] table)")
    p.add_argument("--force", action="store_true", help="replace the output file if it exists")
    p.set_defaults(func=in_cli_language(cmd_train_anfis))

    p = _command(sub, "ik-benchmark", help="compare the inverse-kinematics methods on held-out targets")
    p.add_argument("--out", help="JSON file to write")
    p.add_argument("--n-targets", type=int, default=500, help="held-out targets per finger (default 500)")
    p.add_argument("--ga-targets", type=int, default=50, help="of which the slow GA solves the first N (default 50)")
    p.add_argument("--seed", type=int, default=12345, help="seed of the held-out targets")
    p.add_argument("--config", help="scenario TOML file")
    p.add_argument("--force", action="store_true", help="replace the output file if it exists")
    p.set_defaults(func=in_cli_language(cmd_ik_benchmark, rng="--seed"))

    p = _command(sub, "config", help="scenario files")
    csub = p.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    c = _command(csub, "show", help="print the default scenario (the paper's Table 1), or a preset's, as TOML")
    _add_preset_argument(c)
    c.set_defaults(func=in_cli_language(cmd_config_show))

    p = _command(sub, "report", help="rebuild the interactive HTML report of an output directory, without simulating")
    p.add_argument(
        "directory",
        metavar="DIR",
        help="output directory of 'smarthand reproduce', 'smarthand study' or 'smarthand grasp'",
    )
    p.add_argument("--out", help="HTML file to write (default: DIR/report.html)")
    p.add_argument("--force", action="store_true", help="replace the output file if it exists")
    p.set_defaults(func=in_cli_language(cmd_report, directory="DIR"))

    add_grasp_parser(sub)
    _add_study_parsers(sub)
    _add_export_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``smarthand`` console script; returns the exit code.

    Ctrl-C, SIGTERM and SIGHUP are handled from the first statement on, before the library is imported: the
    command stops, its temporary outputs are removed, and one line is printed.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program's name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 on success; 2 for a user mistake (one ``smarthand: error:`` line per problem); 1 for an
        operating-system error, a run that stopped early, or an output that appeared while the command ran
        (its results are kept under a name the line gives); 130, 143 or 129 when ended by SIGINT (Ctrl-C),
        SIGTERM or SIGHUP (no partial output kept).
    """
    try:
        with handled_signals():
            return _run(argv)
    except KeyboardInterrupt as exc:  # also `Interrupted`: SIGTERM and SIGHUP
        line, code = interruption(exc)
        print(line, file=sys.stderr)
        return code


def program() -> None:
    """The ``smarthand`` program (console script, ``python -m smarthand``): `main`, then exit with its code.

    After a command ended by a signal, whose cleanup has run, the process leaves with ``os._exit`` once its
    output is flushed: finalizing an interpreter interrupted inside Numba's compiler or an import can abort
    (a "Fatal Python error" and SIGABRT seen under load), and a late signal would raise again while it exits.
    """
    code = main()
    if code >= 128:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


def _check_out(args: argparse.Namespace) -> None:
    from smarthand._validation import SmarthandError

    if getattr(args, "out", None) == "":  # Path("") is the current directory: never what was meant
        raise SmarthandError("--out must name a file or directory, got ''")


def _run(argv: list[str] | None) -> int:
    from smarthand._validation import SmarthandError
    from smarthand.models.scenario import ScenarioError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        _check_out(args)
        return int(args.func(args))
    except ScenarioError as exc:
        for line in exc.errors:
            print(f"smarthand: error: {line}", file=sys.stderr)
        return EXIT_USAGE
    except SmarthandError as exc:
        print(f"smarthand: error: {exc}", file=sys.stderr)
        return getattr(exc, "exit_code", EXIT_USAGE)
    except OSError as exc:
        print(f"smarthand: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
