"""Figures of a grasp run (`smarthand.simulation.contact.GraspResult`): forces, object displacement, joint errors."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_grasp", "plot_grasp_study"]


def plot_grasp(result, *, fig=None):
    """Three panels: per-finger normal and friction force, the object's displacement, the joints' approach errors.

    Parameters
    ----------
    result : GraspResult
    fig : matplotlib.figure.Figure, optional
        Drawn into (cleared); default a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(8, 8)) if fig is None else fig
    fig.clear()
    ax_f, ax_d, ax_e = fig.subplots(3, 1, sharex=True)
    t = result.t
    for i, name in enumerate(result.fingers):
        ax_f.plot(t, result.normal_force[i], label=f"{name} normal")
        ax_f.plot(t, result.friction_force[i], "--", label=f"{name} friction")
    ax_f.axhline(result.weight, color="k", lw=0.8, ls=":", label="weight m g")
    ax_f.set_ylabel("force [N]")
    ax_f.legend(fontsize=8, ncol=3)
    ax_d.plot(t, 1e3 * result.displacement, color="C3")
    ax_d.axhline(1.0, color="k", lw=0.8, ls=":", label="1 mm")
    ax_d.set_ylabel("object displacement\nfrom release [mm]")
    ax_d.legend(fontsize=8)
    for i, name in enumerate(result.fingers):
        err = result.q_des[i] - result.q[i]
        for j in range(err.shape[1]):
            ax_e.plot(t, np.degrees(err[:, j]), label=f"{name} q{j + 1}")
    ax_e.set_ylabel("approach reference\n- q [deg]")
    ax_e.set_xlabel("t [s]")
    ax_e.legend(fontsize=8, ncol=5, loc="center right")
    for ax in (ax_f, ax_d, ax_e):
        ax.axvline(result.release_time, color="0.5", lw=0.8)
        for switches in result.switches:
            for ts, phase in switches[1:]:
                ax.axvline(ts, color="g" if phase == "contact" else "r", lw=0.6, ls="--")
    grasp = result.info.get("grasp", "tip_pinch").replace("_", " ")
    who = " + ".join(result.fingers) if len(result.fingers) <= 2 else f"{len(result.fingers)} fingers"
    ax_f.set_title(f"{grasp} ({who}), {result.grip_force:g} N grip, {1e3 * result.object_mass:g} g "
                   f"{result.info.get('object', 'object')}; support removed at {result.release_time:g} s (grey)",
                   fontsize=10)  # fmt: skip
    fig.tight_layout()
    return fig


def plot_grasp_study(study, *, fig=None):
    """The grasp study: each case's displacement against the closed form's friction margin, by outcome.

    Parameters
    ----------
    study : GraspStudy
    fig : matplotlib.figure.Figure, optional
        Drawn into (cleared); default a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(7, 4.5)) if fig is None else fig
    fig.clear()
    ax = fig.subplots()
    markers = {c: m for c, m in zip(sorted({case.controller for case in study.cases}), "os^vD")}
    for outcome, color in (("held", "C2"), ("slid", "C1"), ("dropped", "C3")):
        for controller, marker in markers.items():
            pick = [c for c in study.cases if c.outcome == outcome and c.controller == controller]
            if pick:
                ax.scatter([c.friction_margin for c in pick], [1e3 * c.max_displacement for c in pick], c=color,
                           marker=marker, label=f"{outcome} ({controller})", alpha=0.8)  # fmt: skip
    ax.axvline(1.0, color="k", lw=0.8, ls=":", label="mu 2 F = m g")
    ax.axhline(1.0, color="0.5", lw=0.8, ls="--", label="1 mm")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("friction margin mu 2 F_grip / (m g)")
    ax.set_ylabel("largest displacement after release [mm]")
    rates = study.success_rates()
    ax.set_title(
        "grasp study: held "
        + ", ".join(f"{c} {100 * r['held_rate']:.0f} %" for c, r in rates.items())
        + f" (seed {study.seed})"
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
