"""``smarthand grasp``: a grasp in MuJoCo (the contact plant), its record, time series, figures and a picture.

Writes, into ``--out`` whole or not at all (`smarthand.cli.output.atomic_directory`):

* ``grasp.json`` — ``held``, the object's largest displacement and slip in the hold window after the support
  is removed, the weight balance, the closed-form friction limit against the weight, per-finger normal and
  friction force over time (every 10 ms), peak penetration, peak torques, the coupling residual, the phases and
  when they switched, MuJoCo's settings and the provenance;
* ``grasp.csv`` — the time series at every control period;
* ``grasp.png`` — contact forces, object displacement, joint errors (`smarthand.plotting.grasp`);
* ``grasp_render.png`` — the held object rendered offscreen (``MUJOCO_GL=egl``, set here unless already set), and
  ``grasp.gif``, the whole run every 40 ms at real speed; where offscreen rendering does not work the record's
  ``render_note`` says why and neither is written;
* ``report.html`` — the interactive report (`smarthand.cli.report.write_report`; ``smarthand report DIR`` rebuilds it).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

__all__ = ["add_grasp_parser", "add_study_grasp_parser", "cmd_grasp", "cmd_study_grasp", "grasp_csv", "grasp_record"]

#: The presets a grasp runs on.
GRASP_PRESETS = ("paper", "five-finger", "anatomical")
#: Every 10 ms in the record's force series.
_RECORD_EVERY = 10


def add_grasp_parser(sub) -> None:
    """Add the ``grasp`` command to the subparsers `sub`.

    Parameters
    ----------
    sub : argparse._SubParsersAction
    """
    from smarthand.cli.arguments import in_cli_language
    from smarthand.kinematics.grasp import GRASP_TYPES
    from smarthand.models.mjcf import OBJECT_SHAPES

    help_ = "grasp an object in MuJoCo (contact, friction) and hold it after its support is removed"
    p = sub.add_parser("grasp", help=help_, description=help_[0].upper() + help_[1:] + ".")
    p.add_argument("--preset", choices=list(GRASP_PRESETS), default="paper", help="the hand (default paper)")
    p.add_argument("--config", help="scenario TOML file merged over the preset")
    p.add_argument(
        "--object",
        choices=["square", *OBJECT_SHAPES],
        help="square: the paper's 10 mm square as a cube (a tip pinch's default); box (a cube), cylinder, sphere; "
        "default the grasp's own object (a hand preset's ball or bar for the multi-finger grasps)",
    )
    p.add_argument(
        "--size", type=float, help="edge or diameter [m] (default the grasp's object's; a new shape: the square's side)"
    )
    # the object's centre: the scenario's square (planar), the midpoint of the closed fingertips (a hand's pinch),
    # or the hand preset's pose for the grasp
    p.add_argument("--mass", type=float, help="object mass [kg] (default the grasp's object's: 0.01 for the square)")
    p.add_argument("--friction", type=float, help="object friction coefficient (default the grasp's object's: 1)")
    p.add_argument("--grip-force", type=float, default=1.0,
                   help="normal-force set-point of the finger pressing hardest [N] (default 1; in a pinch, each "
                   "finger's; the others' balance it)")  # fmt: skip
    p.add_argument("--grasp", choices=list(GRASP_TYPES), default="tip_pinch", help="grasp type (default tip_pinch)")
    p.add_argument("--controller", default="lqr", help="approach law, a registered controller (default lqr)")
    p.add_argument("--duration", type=float, default=3.0,
                   help="simulated time [s] (default 3): support removed at 1 s, held for the rest")  # fmt: skip
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--force", action="store_true", help="replace the output directory if it exists")
    p.set_defaults(func=in_cli_language(cmd_grasp, grip_force="--grip-force", obj="--object"))


def _object(args, scenario):
    """The object of ``smarthand grasp``: the grasp's default one (`default_grasp_object`), or the shape asked for
    at the same place; ``--size``, ``--mass`` and ``--friction`` override its size, mass and friction."""
    from dataclasses import replace

    from smarthand.models.mjcf import GraspObject
    from smarthand.simulation.contact.grasp import default_grasp_object

    base = default_grasp_object(scenario, args.grasp)
    shape = "box" if args.object == "square" else args.object
    if shape is None or shape == base.shape:
        size = base.size
        if args.size is not None:  # edge, or diameter (a cylinder keeps its length)
            size = {"box": (args.size,) * 3, "cylinder": (args.size, base.size[-1])}.get(base.shape, (args.size,))
        obj = replace(base, size=size)
    else:
        size = float(scenario.object_side) if args.size is None else args.size
        size = {"box": (size,) * 3, "cylinder": (size, 2 * size)}.get(shape, (size,))
        obj = GraspObject(shape, size, base.mass, base.friction, base.position, name=shape, rpy=base.rpy)
    return replace(
        obj, mass=base.mass if args.mass is None else args.mass,
        friction=base.friction if args.friction is None else args.friction,
    )  # fmt: skip


def _object_record(obj) -> dict | None:
    if obj is None:
        return None
    return {"name": obj.name, "shape": obj.shape, "size_m": list(obj.size), "mass_kg": obj.mass,
            "friction": obj.friction, "position_m": list(obj.position), "rpy_rad": list(obj.rpy)}  # fmt: skip


def grasp_record(result) -> dict:
    """The record of `grasp.json` from a `GraspResult` (without provenance).

    Parameters
    ----------
    result : GraspResult

    Returns
    -------
    dict
    """
    from smarthand.control.grasp import PHASES

    every = slice(None, None, _RECORD_EVERY)
    return {
        "held": result.held,
        "max_displacement_m": result.max_displacement,
        "slip_m": result.slip,
        "weight_N": result.weight,
        "friction_limit_N": result.friction_limit,
        "weight_balance": result.weight_balance(),
        "grip_force_N": result.grip_force,
        "grip_forces_N": dict(zip(result.fingers, result.grip_forces)),
        "object": _object_record(result.object),
        "release_time_s": result.release_time,
        "hold_window_s": result.hold_window,
        "peak_penetration_m": result.peak_penetration,
        "max_coupling_error_rad": float(result.coupling_error.max()),
        "peak_torques_Nm": {f: tau for f, tau in zip(result.fingers, result.peak_torques)},
        "phases": list(PHASES),
        "switches": {f: [{"t_s": t, "phase": p} for t, p in s] for f, s in zip(result.fingers, result.switches)},
        "forces": {
            "t_s": result.t[every],
            **{f"{f}_normal_N": result.normal_force[i, every] for i, f in enumerate(result.fingers)},
            **{f"{f}_friction_N": result.friction_force[i, every] for i, f in enumerate(result.fingers)},
        },
        "controller": result.controller,
        "mujoco": {k: v for k, v in result.info.items()},
    }


def grasp_csv(result) -> str:
    """The time series of a `GraspResult` as CSV (s, m, N, rad, N m), 17 significant digits.

    Parameters
    ----------
    result : GraspResult

    Returns
    -------
    str
    """
    import numpy as np

    cols, data = ["t"], [result.t]
    cols += ["object_x", "object_y", "object_z", "net_force_x", "net_force_y", "net_force_z", "penetration",
             "coupling_error"]  # fmt: skip
    data += [*result.object_position.T, *result.net_force.T, result.penetration, result.coupling_error]
    for i, f in enumerate(result.fingers):
        cols += [f"{f}_normal", f"{f}_friction", f"{f}_phase"]
        data += [result.normal_force[i], result.friction_force[i], result.phase[i]]
        n = result.q[i].shape[1]
        for name, arr in (("q_des", result.q_des[i]), ("q", result.q[i]), ("tau", result.tau[i])):
            cols += [f"{f}_{name}_{j + 1}" for j in range(n)]
            data += list(arr.T)
    table = np.column_stack(data)
    lines = [",".join(cols)] + [",".join(f"{v:.17g}" for v in row) for row in table]
    return "\n".join(lines) + "\n"


def cmd_grasp(args: argparse.Namespace) -> int:
    """Run ``smarthand grasp`` (see the module docstring).

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
        0 on success (held or not: the record says which).
    """
    os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is first imported
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from smarthand._validation import SmarthandError
    from smarthand.cli.arguments import scenario_from_args
    from smarthand.cli.output import atomic_directory, atomic_file, json_text, provenance
    from smarthand.cli.report import write_report
    from smarthand.control.grasp import GripParameters
    from smarthand.plotting.grasp import plot_grasp
    from smarthand.simulation.contact import simulate_grasp

    scenario = scenario_from_args(args)
    if not args.duration > 1.0:
        raise SmarthandError(f"--duration must exceed the support's removal at 1 s, got {args.duration!r}")
    obj = _object(args, scenario)
    result = simulate_grasp(
        scenario, obj=obj, grasp=args.grasp, controller=args.controller,
        grip=GripParameters(grip_force=args.grip_force), release_time=1.0, hold_time=args.duration - 1.0,
        picture=True, frame_period=0.04,
    )  # fmt: skip
    out = Path(args.out)
    with atomic_directory(out, force=args.force) as tmp:
        record = grasp_record(result)
        atomic_file(tmp / "grasp.csv", grasp_csv(result))
        fig = plot_grasp(result)
        fig.savefig(tmp / "grasp.png", dpi=110)
        plt.close(fig)
        if result.image is not None:
            plt.imsave(tmp / "grasp_render.png", result.image)
        if result.frames:
            from PIL import Image  # Matplotlib's own dependency

            images = [Image.fromarray(f).quantize(colors=64) for f in result.frames[::1]]
            images[0].save(tmp / "grasp.gif", save_all=True, append_images=images[1:], duration=40, loop=0)
        atomic_file(tmp / "grasp.json", json_text({**record, **provenance(scenario, args)}))
        write_report(tmp, name=out.name)
    verdict = "held" if result.held else "NOT held"
    print(
        f"{verdict}: the {obj.name} moved {1e3 * result.max_displacement:.3g} mm in the {result.hold_window:g} s "
        f"after its support was removed (grip {', '.join(f'{f:.3g}' for f in result.grip_forces)} N, friction limit "
        f"{result.friction_limit:.3g} N vs weight {result.weight:.3g} N); wrote {out} (report.html: open it in a "
        "browser)"
    )
    if "render_note" in result.info:
        print(f"smarthand: note: no picture: {result.info['render_note']}")
    return 0


def add_study_grasp_parser(ssub) -> None:
    """Add ``study grasp`` to the ``study`` command's subparsers `ssub`.

    Parameters
    ----------
    ssub : argparse._SubParsersAction
    """
    from smarthand.cli.arguments import in_cli_language

    help_ = "the paper's pinch over sampled object mass, friction and size, and controllers: success rates"
    p = ssub.add_parser("grasp", help=help_, description=help_[0].upper() + help_[1:] + ".")
    p.add_argument("--n", type=int, required=True, help="cases (sampled objects)")
    p.add_argument("--controllers", default="lqr,pid", help="comma-separated approach laws (default lqr,pid)")
    for name, lo, hi, unit in (("mass", 0.005, 0.2, "kg"), ("friction", 0.05, 1.0, ""), ("size", 0.008, 0.012, "m")):
        p.add_argument(f"--{name}", default=f"{lo}:{hi}", help=f"uniform range LOW:HIGH {unit} (default {lo}:{hi})")
    p.add_argument("--grip-force", type=float, default=1.0, help="grip-force set-point [N] (default 1)")
    p.add_argument("--hold", type=float, default=1.0, help="hold window after the release at 1 s [s] (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    p.add_argument("--config", help="scenario TOML file merged over the paper's")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--force", action="store_true", help="replace the output directory if it exists")
    p.set_defaults(func=in_cli_language(cmd_study_grasp, grip_force="--grip-force", hold_time="--hold", rng="--seed"))


def _range_arg(text: str, name: str) -> tuple[float, float]:
    from smarthand._validation import SmarthandError

    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise SmarthandError(f"--{name} must be LOW:HIGH, got {text!r}") from None
    return lo, hi


def cmd_study_grasp(args: argparse.Namespace) -> int:
    """Run ``smarthand study grasp``: ``cases.csv``, ``summary.json``, ``summary.md``, ``study_grasp.png``.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
        0.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from smarthand.analysis.grasp_study import grasp_study
    from smarthand.cli.arguments import scenario_from_args
    from smarthand.cli.output import atomic_directory, atomic_file, json_text, provenance, refuse_existing
    from smarthand.plotting.grasp import plot_grasp_study

    out = Path(args.out)
    refuse_existing([out], force=args.force)
    scenario = scenario_from_args(args)
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    ranges = {k: _range_arg(getattr(args, k), k) for k in ("mass", "friction", "size")}
    print(f"smarthand study grasp: {args.n} cases into {out}/", flush=True)

    def progress(done: int, total: int) -> None:
        if done % 10 == 0 or done == total:
            print(f"  {done}/{total}", flush=True)

    study = grasp_study(
        scenario, n=args.n, controllers=controllers, grip_force=args.grip_force, hold_time=args.hold, rng=args.seed,
        progress=progress, **ranges,
    )  # fmt: skip
    rates = study.success_rates()
    head = "controller,mass_kg,friction,size_m,grip_force_N,friction_margin,outcome,max_displacement_m"
    rows = [head] + [
        f"{c.controller},{c.mass:.17g},{c.friction:.17g},{c.size:.17g},{c.grip_force:.17g},{c.friction_margin:.17g},"
        f"{c.outcome},{c.max_displacement:.17g}"
        for c in study.cases
    ]
    md = ["| controller | cases | reachable | held | not dropped iff mu 2 F >= m g |", "|---|---|---|---|---|"]
    md += [
        f"| {c} | {r['cases']} | {r['reachable']} | {100 * r['held_rate']:.1f} % "
        f"| {100 * r['closed_form_agreement']:.1f} % |"
        for c, r in rates.items()
    ]
    with atomic_directory(out, force=args.force) as tmp:
        atomic_file(tmp / "cases.csv", "\n".join(rows) + "\n")
        atomic_file(tmp / "summary.md", "\n".join(md) + "\n")
        atomic_file(
            tmp / "summary.json", json_text({"success_rates": rates, "seed": args.seed, **provenance(scenario, args)})
        )
        fig = plot_grasp_study(study)
        fig.savefig(tmp / "study_grasp.png", dpi=110)
        plt.close(fig)
    print("\n".join(md))
    return 0
