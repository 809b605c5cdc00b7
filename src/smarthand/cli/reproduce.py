"""``smarthand reproduce``: the paper's study, written as figures 4–10, metrics (JSON, Markdown) and CSV runs."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import smarthand
from smarthand._cache import CACHE_PREFIX, cache_dir
from smarthand.analysis.study import StudyResult, lqr_warnings, run_study
from smarthand.cli.arguments import check_ik, scenario_from_args
from smarthand.cli.output import atomic_directory, atomic_file, csv_text, json_text, provenance
from smarthand.cli.report import write_report
from smarthand.models.scenario import Scenario
from smarthand.report.reading import run_file_stem
from smarthand.simulation.metrics import METRIC_NAMES

__all__ = ["FIGURES", "cmd_reproduce", "compiled_code_cached", "metrics_table"]

#: File of each run's figure (the paper's numbering); other runs get ``fig_<controller>_<finger>.png``.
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


def _fmt(v: float) -> str:
    if not np.isfinite(v):
        return "not settled"
    return f"{v:.4g}"


def metrics_table(study: StudyResult) -> str:
    """A Markdown table: one row per run and joint.

    Parameters
    ----------
    study : StudyResult
    """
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
        "Definitions: see `smarthand.simulation.metrics`.",
        "",
        metrics_table(study),
        "",
    ]
    if "pid" in scenario.compare:
        lines += [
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


def compiled_code_cached() -> bool:
    """Whether the on-disk cache already holds compiled smarthand code (else this run generates and compiles it).

    Looks for Numba's index files of smarthand's modules where Numba keeps them: the cache's ``__pycache__``,
    or ``NUMBA_CACHE_DIR``. A cache whose modules all changed (a new version) counts as warm.
    """
    from smarthand._cache import _machine_code_dirs

    for directory in _machine_code_dirs(cache_dir(create=False)):
        if any(p.name.startswith(CACHE_PREFIX) and p.suffix == ".nbi" for p in directory.iterdir()):
            return True
    return False


def _paper_figures(scenario: Scenario, study: StudyResult) -> dict:
    """Figure 4 (the workspaces) and one figure per run (figures 5-8 for the paper's)."""
    from smarthand.plotting.figures import plot_tracking, plot_workspace  # Matplotlib only for the figures

    models = {name: s.finger for name, s in scenario.fingers.items()}
    paths = {name: np.array([s.path.start, s.path.end]) for name, s in scenario.fingers.items()}
    figs = {
        "fig4_workspace.png": plot_workspace(
            models, object_center=scenario.object_center, object_side=scenario.object_side, paths=paths
        )
    }
    for key, res in study.runs.items():
        ctrl, finger = key.split("/")
        fname = FIGURES.get(key, f"fig_{run_file_stem(key)}.png")
        figs[fname] = plot_tracking(res, title=f"{_LABELS.get(ctrl, ctrl)}, {finger}")
    return figs


def _hand_figures(scenario: Scenario, study: StudyResult) -> dict:
    """Per controller one figure with a row per finger (``fig_<controller>_hand.png``); the hand in 3D."""
    from smarthand.kinematics.spatial import hand_link_points
    from smarthand.plotting.hand import plot_hand_3d, plot_hand_tracking

    hand = scenario.hand
    by_controller: dict[str, dict] = {}
    for key, res in study.runs.items():
        ctrl, finger = key.split("/")
        by_controller.setdefault(ctrl, {})[finger] = res
    joints = sum(f.n_joints for f in hand.fingers)
    figs = {
        f"fig_{run_file_stem(ctrl)}_hand.png": plot_hand_tracking(
            runs, title=f"{_LABELS.get(ctrl, ctrl)} on the {hand.name} hand ({joints} joints)"
        )
        for ctrl, runs in by_controller.items()
    }
    ctrl = "lqr" if "lqr" in by_controller else next(iter(by_controller))
    runs = by_controller[ctrl]
    initial = {f: hand_link_points(hand, f, scenario.fingers[f].initial_q) for f in runs}
    final = {f: hand_link_points(hand, f, r.q[-1]) for f, r in runs.items()}
    paths = {f: hand_link_points(hand, f, r.q)[:, -1] for f, r in runs.items()}
    mounts = np.array([m.xyz for m in hand.mounts])
    x, y = (mounts - mounts.mean(axis=0))[:, :2].T
    palm = mounts[np.argsort(np.arctan2(y, x))]  # the mounts in turn around their centre, in the palm's plane
    figs["fig_hand_3d.png"] = plot_hand_3d(
        initial,
        final,
        paths,
        palm=palm,
        title=f"The {hand.name} hand, {_LABELS.get(ctrl, ctrl)}: initial and final postures",
    )
    return figs


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Run the paper's study and write its figures, metrics and runs into ``--out``, whole or not at all.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``reproduce`` command line.

    Returns
    -------
    int
        The exit code, 0.
    """
    scenario = scenario_from_args(args)
    out = Path(args.out)
    fingers = list(scenario.fingers)
    check_ik(scenario, fingers, args.ik)
    hybrid = scenario.hybrid_ik != "none"
    n_runs = len(fingers) * (len(scenario.compare) + hybrid)
    print(f"smarthand {smarthand.__version__}: reproducing the paper's study into {out}/", flush=True)
    start = last = time.perf_counter()
    done = 0

    def progress(key: str, res) -> None:
        nonlocal last, done
        now = time.perf_counter()
        done += 1
        line = f"  ran {key:<16} [{done}/{n_runs}] ({res.nfev} closed-loop evaluations, {now - last:5.1f} s)"
        print(line, flush=True)
        last = now

    with atomic_directory(out, force=args.force) as tmp:
        if not compiled_code_cached():
            print(
                f"compiling the dynamics and simulation loops into the cache {cache_dir(create=False)} "
                "(first run only, about 15 s) ...",
                flush=True,
            )
        for w in lqr_warnings(scenario, [*scenario.compare, *(["lqr"] if hybrid else [])], fingers, engine=args.engine):
            print(f"smarthand: warning: {w}", file=sys.stderr, flush=True)
        study = run_study(
            scenario, controllers=scenario.compare, ik=args.ik, engine=args.engine, dt=args.dt, progress=progress
        )
        print(f"  {len(study.runs)} runs in {time.perf_counter() - start:.1f} s", flush=True)
        (tmp / "runs").mkdir()
        for key, res in study.runs.items():
            atomic_file(tmp / "runs" / f"{run_file_stem(key)}.csv", csv_text(res))
        figs = _hand_figures(scenario, study) if scenario.hand is not None else _paper_figures(scenario, study)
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
        write_report(tmp, name=out.name)
    print()
    print(metrics_table(study))
    print()
    if "pid" in scenario.compare:
        pid = study.checks["pid_closed_form"]
        print(f"PID closed form: predicted overshoot {pid['overshoot_pct']:.4f} % per joint")
    print(f"wrote {out}/: " + ", ".join(sorted(figs)) + ", metrics.json, metrics.md, report.html, runs/*.csv")
    return 0
