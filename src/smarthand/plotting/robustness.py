"""Figures of robustness studies: box plots per controller, the sweep's heat map, the worst runs' time series."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from smarthand.analysis.sweep import SweepResult
from smarthand.analysis.tables import SUMMARY_METRICS, Table, worst_joint
from smarthand.simulation.result import SimulationResult

__all__ = ["plot_boxes", "plot_heatmap", "plot_worst_runs"]

_LABELS = {
    "overshoot_pct": "overshoot [%]",
    "settling_time_s": "2 % settling time [s]",
    "rms_error_rad": "RMS error [rad]",
    "final_error_rad": "|final error| [rad]",
    "peak_torque_Nm": "peak |torque| [N m]",
}


def plot_boxes(table: Table, *, duration: float, title: str | None = None) -> Figure:
    """Box plots of each summary metric (worst joint per run) per controller, one row per finger.

    Failed runs are left out (their count is in the summary table); unsettled runs are left out of
    the settling-time boxes. Axes with positive values spanning more than two decades are logarithmic.

    Parameters
    ----------
    table : Table
        A study's table (`RobustnessResult.table`).
    duration : float
        The motion duration whose rows are drawn [s].
    title : str, optional
        Default: the duration's.

    Returns
    -------
    Figure
    """
    sub = table.where(table["duration_s"] == duration)
    fingers = list(dict.fromkeys(sub["finger"]))
    controllers = list(dict.fromkeys(sub["controller"]))
    fig = Figure(figsize=(3.2 * len(SUMMARY_METRICS), 2.8 * len(fingers)), layout="constrained")
    axes = fig.subplots(len(fingers), len(SUMMARY_METRICS), squeeze=False)
    for r, finger in enumerate(fingers):
        for c, metric in enumerate(SUMMARY_METRICS):
            ax = axes[r, c]
            data = []
            for ctrl in controllers:
                t = sub.where((sub["finger"] == finger) & (sub["controller"] == ctrl))
                v, ok = worst_joint(t, metric) if len(t) else (np.array([]), np.array([], dtype=bool))
                data.append(v[ok & np.isfinite(v)])
            ax.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=controllers, showfliers=True)
            pos = np.concatenate([d[d > 0] for d in data]) if any(len(d) for d in data) else np.array([])
            if len(pos) and pos.max() / pos.min() > 100:
                ax.set_yscale("log")
            ax.set_title(f"{finger}: {_LABELS[metric]}", fontsize=9)
            ax.tick_params(axis="x", labelsize=8, rotation=30)
            ax.grid(True, alpha=0.3)
    fig.suptitle(title or f"Robustness, motion of {duration:g} s (worst joint of each run)")
    return fig


def plot_heatmap(result: SweepResult, finger: str) -> Figure:
    """The sweep's integral of the squared tracking error of one finger over the grid (log colour scale).

    Parameters
    ----------
    result : SweepResult
    finger : str
        A key of ``result.cost``.

    Returns
    -------
    Figure
        The best point starred, failed points crossed.
    """
    (xn, xv), (yn, yv) = result.x, result.y
    cost = result.cost[finger]
    fig = Figure(figsize=(6.0, 4.8), layout="constrained")
    ax = fig.subplots()
    finite = cost[np.isfinite(cost) & (cost > 0)]
    norm = LogNorm(vmin=finite.min(), vmax=finite.max()) if len(finite) and finite.max() > finite.min() else None
    mesh = ax.pcolormesh(np.arange(len(xv) + 1), np.arange(len(yv) + 1), np.ma.masked_invalid(cost), norm=norm)
    fig.colorbar(mesh, ax=ax, label=r"$\sum_j \int e_j^2\,dt$ [rad$^2$ s]")
    ax.set_xticks(np.arange(len(xv)) + 0.5, [f"{v:.3g}" for v in xv], rotation=45, fontsize=8)
    ax.set_yticks(np.arange(len(yv)) + 0.5, [f"{v:.3g}" for v in yv], fontsize=8)
    ax.set_xlabel(xn)
    ax.set_ylabel(yn)
    if len(finite):
        iy, ix = np.unravel_index(np.nanargmin(cost), cost.shape)
        ax.plot(ix + 0.5, iy + 0.5, marker="*", color="white", markersize=14, markeredgecolor="black")
    failed = ~np.isfinite(cost)
    for iy, ix in zip(*np.nonzero(failed)):
        ax.text(ix + 0.5, iy + 0.5, "x", ha="center", va="center", color="red")
    ax.set_title(f"{result.controller}, {finger}: squared tracking error (star: best; x: diverged)", fontsize=9)
    return fig


def plot_worst_runs(runs: Mapping[str, SimulationResult], *, title: str | None = None) -> Figure:
    """Desired and actual angles [deg] and actuator torques [N m] of each labelled run, one row per run.

    Parameters
    ----------
    runs : mapping of str to SimulationResult
        Label to run (e.g. the `smarthand.analysis.robustness.worst_runs`).
    title : str, optional

    Returns
    -------
    Figure
    """
    fig = Figure(figsize=(10.0, 2.6 * len(runs)), layout="constrained")
    axes = fig.subplots(len(runs), 2, squeeze=False)
    for r, (label, res) in enumerate(runs.items()):
        ax_q, ax_t = axes[r]
        for j in range(res.q.shape[1]):
            (line,) = ax_q.plot(res.t, np.degrees(res.q[:, j]), label=f"q{j + 1}")
            ax_q.plot(res.t, np.degrees(res.q_des[:, j]), "--", color=line.get_color(), alpha=0.7)
            ax_t.plot(res.t, res.tau[:, j], color=line.get_color(), label=f"tau{j + 1}")
        ax_q.set_ylabel("angle [deg]")
        ax_q.set_title(f"{label}: actual (solid), desired (dashed)", fontsize=9)
        ax_t.set_ylabel("torque [N m]")
        ax_t.set_title(f"{label}: actuator torque", fontsize=9)
        for ax in (ax_q, ax_t):
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    return fig
