"""``smarthand export``: a hand or a controller written for other tools.

``export urdf`` writes a hand preset as URDF; ``export c`` writes one designed controller of one finger as
portable C99 for a microcontroller (`smarthand.export.c_code`).

``export urdf`` writes ``--out`` (the URDF of `smarthand.models.urdf.hand_to_urdf`) and ``<out>.json``, its
record, both or neither, as ``simulate`` writes its CSV (`smarthand.cli.output.write_with_sidecar`'s
machinery): nothing existing is replaced without ``--force``, and ``--force`` replaces only smarthand's own
outputs. The hand comes from a hand preset (``--preset``), or from the scenario of ``--config`` merged over
the scenario preset of that name: its ``[hand]`` (a preset, a URDF, an orientation), or for a planar scenario
its fingers as spatial chains.

``export c`` writes ``smarthand_<finger>.h``, ``smarthand_<finger>.c`` and ``smarthand_<finger>.json`` (the
record: what the code holds, its operation count, what produced it) into the directory ``--out``, all three
or none, never over an existing file without ``--force``. The finger comes from the scenario of
``--config`` merged over ``--preset``, as ``simulate`` reads it, or from a spatial hand preset (``--preset
five-finger`` or ``anatomical``: `smarthand.export.c_code.export_hand_c`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from smarthand._validation import SmarthandError
from smarthand.cli.output import atomic_files, json_text, provenance, refuse_existing, sidecar

__all__ = ["add_export_c_parser", "cmd_export_c", "cmd_export_urdf"]


def _mimic_joints(finger) -> int:
    """How many of `finger`'s joints follow another (URDF ``<mimic>``): joints minus independent coordinates."""
    n, k = finger.coupling_matrix.shape
    return n - k


def _record(hand, preset: str, args: argparse.Namespace) -> dict:
    """The record beside the URDF: what it holds, what URDF cannot (orientation, gravity), what produced it."""
    fingers = {f.name: {"joints": f.n_joints, "mimic_joints": _mimic_joints(f)} for f in hand.fingers}
    produced = provenance(None, args)  # a hand preset has no scenario and no seed
    return {
        "format": "urdf",
        "hand_preset": preset,
        "robot": hand.name,
        "palm_link": hand.palm.name,
        "orientation": hand.orientation,  # world <- hand; not part of URDF: pass it again to hand_from_urdf
        "g": hand.g,
        "joints": sum(f["joints"] for f in fingers.values()),
        "mimic_joints": sum(f["mimic_joints"] for f in fingers.values()),
        "fingers": fingers,
        **produced,
    }


def _scenario_hand(args: argparse.Namespace):
    """The hand of ``--config`` merged over the scenario preset ``--preset``: its own, or its planar fingers'."""
    from smarthand.cli.arguments import scenario_from_args
    from smarthand.models.hand_presets import scenario_hand

    return scenario_hand(scenario_from_args(args))


def cmd_export_urdf(args: argparse.Namespace) -> int:
    """Write the hand of ``--preset`` (or of ``--config`` over it) as URDF to ``--out``, with its record ``<out>.json``.

    Links carry their inertials, revolute joints their limits, and each coupling q = S theta becomes
    ``<mimic>`` joints (`smarthand.models.urdf.hand_to_urdf`). The record holds the palm link, the hand's
    orientation and gravity (which URDF cannot), the joint counts, and what produced the file.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``export urdf`` command line: ``preset``, ``config``, ``out``, ``force``.

    Returns
    -------
    int
        The exit code: 0.

    Raises
    ------
    SmarthandError
        An unknown ``--preset`` (one line listing the presets), or an ``--out`` that exists (without
        ``--force``) or may not be replaced; nothing is written.
    """
    from smarthand.models.hand_presets import HAND_PRESETS, load_hand_preset
    from smarthand.models.urdf import hand_to_urdf

    if args.preset not in HAND_PRESETS:
        raise SmarthandError(f"--preset must be one of {list(HAND_PRESETS)}, got {args.preset!r}")
    out = Path(args.out)
    refuse_existing([out, sidecar(out)], force=args.force)
    hand = load_hand_preset(args.preset).hand if args.config is None else _scenario_hand(args)
    text = hand_to_urdf(hand)
    record = _record(hand, args.preset, args)
    # the pair was refused before the work: a file in the way now appeared meanwhile, and the pair is kept aside
    atomic_files({out: text, sidecar(out): json_text(record)}, force=bool(args.force), keep=True)
    print(
        f"{args.preset}: {len(hand.fingers)} fingers, {record['joints']} revolute joints "
        f"(mimic joints: {record['mimic_joints']}), palm link {hand.palm.name!r}, to {args.out}"
    )
    return 0


def add_export_c_parser(esub, command) -> None:
    """Add ``export c`` to the ``export`` subcommands `esub`, its parser made by `command` (``main._command``).

    Parameters
    ----------
    esub : argparse subparsers action
    command : callable
        ``command(sub, name, help=...) -> ArgumentParser``.
    """
    from smarthand.cli.arguments import in_cli_language
    from smarthand.export.c_code import C_CONTROLLERS, PRECISIONS

    c = command(
        esub, "c", help="write one controller of one finger as portable C99 (header and source) for a microcontroller"
    )
    c.epilog = (
        "Writes OUT/smarthand_FINGER.h, .c and .json (the record). The torque is the feedback-linearizing "
        "tau = M(q)(ddq_des - u) + C + G, with M, C, G generated from the symbolic derivation; u is the PID "
        "(integral in the caller's state), the finite-time LQR (gain table over [t0, tf], quintic Hermite), "
        "the infinite-time LQR or the PD. See docs/embedded.md."
    )
    c.add_argument("--finger", required=True, help="a finger of the scenario (e.g. thumb, index)")
    c.add_argument("--config", help="scenario TOML file merged over the preset (see 'smarthand config show')")
    c.add_argument(
        "--preset",
        default="paper",
        help="scenario preset under --config: paper (default) or realistic; or a spatial hand preset, "
        "five-finger or anatomical (its gains, the paper's horizon and PD; no --config)",
    )
    c.add_argument("--controller", required=True, metavar="{" + ",".join(C_CONTROLLERS) + "}", help="the law")
    c.add_argument(
        "--precision",
        default="float64",
        metavar="{" + ",".join(PRECISIONS) + "}",
        help="double (default) or float throughout; a Cortex-M4F's FPU is single precision",
    )
    c.add_argument(
        "--gain-tol",
        type=float,
        help="lqr only: thin the gain table to this relative error (e.g. 1e-6); default every node of the solver",
    )
    c.add_argument("--out", required=True, help="output directory (created if needed)")
    c.add_argument("--force", action="store_true", help="replace the output files if they exist")
    c.set_defaults(func=in_cli_language(cmd_export_c))


def cmd_export_c(args: argparse.Namespace) -> int:
    """Write ``--controller`` of ``--finger`` as C99 into ``--out``: the header, the source and their record.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``export c`` command line: ``finger``, ``config``, ``preset``, ``controller``,
        ``precision``, ``gain_tol``, ``out``, ``force``.

    Returns
    -------
    int
        The exit code: 0.

    Raises
    ------
    SmarthandError
        One line naming the option, the value and what was expected (an unknown controller, precision,
        preset or finger; ``--config`` with a hand preset; a ``--gain-tol`` out of range or without ``lqr``;
        an output file that exists, without ``--force``); nothing is written.
    """
    import math

    from smarthand.cli.arguments import check_finger, scenario_from_args
    from smarthand.export.c_code import C_CONTROLLERS, PRECISIONS, export_c, export_hand_c
    from smarthand.models.hand_presets import HAND_PRESETS
    from smarthand.models.scenario_files import PRESETS

    if args.controller not in C_CONTROLLERS:
        raise SmarthandError(f"--controller must be one of {list(C_CONTROLLERS)}, got {args.controller!r}")
    if args.precision not in PRECISIONS:
        raise SmarthandError(f"--precision must be one of {list(PRECISIONS)}, got {args.precision!r}")
    planar = [p for p in PRESETS if p not in HAND_PRESETS or p == "paper"]
    spatial = [p for p in HAND_PRESETS if p != "paper"]
    if args.gain_tol is not None:
        if args.controller != "lqr":
            raise SmarthandError(f"--gain-tol applies to --controller lqr only, got --controller {args.controller}")
        if not (math.isfinite(args.gain_tol) and 1e-12 <= args.gain_tol <= 1e-2):
            raise SmarthandError(f"--gain-tol must be a number in [1e-12, 1e-2], got {args.gain_tol!r}")
    if args.preset in spatial:
        if args.config is not None:
            raise SmarthandError(
                f"--config cannot be combined with the hand preset --preset {args.preset}: its controllers are the "
                "preset's own (pid, Q, R, F, with the paper's horizon and PD gains)"
            )
        from smarthand.models.hand_presets import load_hand_preset

        names = list(load_hand_preset(args.preset).hand.finger_names)
        if args.finger not in names:
            raise SmarthandError(f"--finger must be one of {names} (hand preset {args.preset}), got {args.finger!r}")
        scenario = None
    elif args.preset not in PRESETS:
        raise SmarthandError(f"--preset must be one of {planar + spatial}, got {args.preset!r}")
    else:
        scenario = scenario_from_args(args)
        check_finger(scenario, args.finger)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise SmarthandError(f"--out must be a directory, got the file {args.out!r}")
    stem = f"smarthand_{args.finger}"
    paths = [out / f"{stem}.h", out / f"{stem}.c", out / f"{stem}.json"]
    refuse_existing(paths, force=args.force)
    if scenario is None:
        ex = export_hand_c(args.preset, args.finger, args.controller, precision=args.precision, gain_tol=args.gain_tol)
    else:
        ex = export_c(scenario, args.finger, args.controller, precision=args.precision, gain_tol=args.gain_tol)
    ops = ex.operations
    record = {
        "format": "c99",
        "finger": ex.finger,
        "controller": ex.controller,
        "precision": ex.precision,
        "joints": ex.n,
        "model": "planar (Lagrangian derivation)" if scenario is not None else f"spatial, hand preset {args.preset}",
        "files": [ex.header_name, ex.source_name],
        "horizon_s": [ex.t0, ex.tf],
        "gain_table": {
            "nodes": ex.table_nodes,
            "bytes": ex.table_bytes,
            "gain_tol": ex.gain_tol,
            "interpolation": ex.interpolation,
        },
        "state": [{"name": n, "type": t, "length": k} for n, t, k in ex.state_fields],
        "operations_per_step": {
            "add": ops.add,
            "mul": ops.mul,
            "div": ops.div,
            "flops": ops.flops,
            "trig_calls": ops.trig,
            "comparisons": ops.compare,
        },
        **provenance(scenario, args),
    }
    # refused before the work: a file in the way now appeared meanwhile, and the three are kept aside
    atomic_files(
        {paths[0]: ex.header, paths[1]: ex.source, paths[2]: json_text(record)}, force=bool(args.force), keep=True
    )
    table = f", gain table {ex.table_nodes} nodes ({ex.table_bytes} bytes)" if ex.table_nodes else ""
    print(
        f"{ex.controller}/{ex.finger} ({ex.n} joints, {ex.precision}): {ex.header_name} and {ex.source_name} "
        f"to {args.out}; {ops.flops} flops and {ops.trig} sin/cos per step{table}"
    )
    return 0
