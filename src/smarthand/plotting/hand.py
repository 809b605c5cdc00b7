"""Figures of a whole hand: one controller's runs on every finger, and the hand in 3D.

Each function takes results or precomputed points and returns a Matplotlib `Figure` (no pyplot state, no
numerics: the hand's points come from `smarthand.kinematics.hand_link_points`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from smarthand.simulation.result import SimulationResult

__all__ = ["plot_hand_3d", "plot_hand_tracking"]


def plot_hand_tracking(results: Mapping[str, SimulationResult], *, title: str) -> Figure:
    """One controller on every finger: a row per finger, tracking errors (left) and joint angles (right), in degrees.

    Parameters
    ----------
    results : mapping of str to SimulationResult
        The runs by finger name, in the order to draw.
    title : str
        Figure title.

    Returns
    -------
    Figure
    """
    rows = len(results)
    height = 2.3 * rows + 1.0  # [in]
    fig = Figure(figsize=(11, height))
    fig.subplots_adjust(left=0.075, right=0.985, bottom=0.55 / height, top=1 - 0.75 / height, wspace=0.22, hspace=0.45)
    axes = fig.subplots(rows, 2, squeeze=False)
    deg = np.degrees
    for (ax_e, ax_q), (finger, res) in zip(axes, results.items()):
        for j in range(res.q.shape[1]):
            color = f"C{j}"
            ax_e.plot(res.t, deg(res.e[:, j]), color=color, label=f"$e_{j + 1}$")
            ax_q.plot(res.t, deg(res.q_des[:, j]), "--", color=color, label=f"$q_{{d,{j + 1}}}$")
            ax_q.plot(res.t, deg(res.q[:, j]), "-", color=color, label=f"$q_{j + 1}$")
        ax_e.axhline(0.0, color="k", lw=0.6)
        ax_e.set_ylabel(f"{finger}\nerror [deg]")
        ax_q.set_ylabel("angle [deg]")
        for ax in (ax_e, ax_q):
            ax.grid(True, alpha=0.3)
        ax_e.legend(fontsize="x-small", loc="upper right")
        ax_q.legend(fontsize="x-small", ncol=2, loc="lower right")
    axes[0, 0].set_title("Tracking errors $e = q_d - q$")
    axes[0, 1].set_title("Desired (dashed) vs. actual joint angles")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title)
    return fig


def plot_hand_3d(
    initial: Mapping[str, NDArray[np.float64]],
    final: Mapping[str, NDArray[np.float64]],
    paths: Mapping[str, NDArray[np.float64]],
    *,
    palm: NDArray[np.float64],
    title: str,
) -> Figure:
    """The hand in 3D, in the hand frame: each finger at its initial and final posture, its fingertip path, the palm.

    Parameters
    ----------
    initial, final : mapping of str to ndarray, shape (n + 1, 3)
        Per finger, its joint origins and fingertip (`smarthand.kinematics.hand_link_points`) [m].
    paths : mapping of str to ndarray, shape (m, 3)
        Per finger, the fingertip's path (actual) [m].
    palm : ndarray, shape (k, 3)
        The palm's outline, a closed polygon (e.g. through the fingers' mounts) [m].
    title : str

    Returns
    -------
    Figure
    """
    fig = Figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    outline = np.vstack([palm, palm[:1]]) * 1000
    ax.plot(*outline.T, color="0.4", lw=1.5, label="palm")
    for i, name in enumerate(initial):
        color = f"C{i}"
        a, b, p = (np.asarray(x) * 1000 for x in (initial[name], final[name], paths[name]))
        ax.plot(*a.T, "o--", color=color, alpha=0.45, ms=3)
        ax.plot(*b.T, "o-", color=color, lw=2.2, ms=4, label=f"{name} (final; initial dashed)")
        ax.plot(*p.T, ":", color=color, lw=1.2)
    points = np.vstack([outline, *(np.asarray(v) * 1000 for d in (initial, final, paths) for v in d.values())])
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half),
           zlim=(centre[2] - half, centre[2] + half))  # fmt: skip
    ax.set_box_aspect((1, 1, 1))
    ax.set(xlabel="x [mm] (distal)", ylabel="y [mm]", zlabel="z [mm] (volar)")
    ax.legend(fontsize="small", loc="upper left")
    ax.set_title(title + "\nfingertip paths dotted", fontsize="medium")
    return fig
