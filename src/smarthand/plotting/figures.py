"""Figures 4-8 of the paper. Each function takes results, returns a Matplotlib `Figure`.

No pyplot state is used: figures are created with `matplotlib.figure.Figure`,
so plotting works headless and never opens a window.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle
from matplotlib.path import Path

from smarthand.kinematics.workspace import workspace_boundary
from smarthand.models.finger import Finger
from smarthand.simulation.result import SimulationResult

__all__ = ["plot_workspace", "plot_tracking", "workspace_overlap"]

_COLORS = {"thumb": "#e377c2", "index": "#2ca02c"}  # the paper's pink and green


def workspace_overlap(
    a: Finger, b: Finger, *, resolution: int = 250
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Where two workspaces overlap, on a grid over both.

    Each workspace is the polygon of `workspace_boundary`; the grid spans the bounding box of both.

    Parameters
    ----------
    a, b : Finger
        Fingers with two independent coordinates, in the same hand frame.
    resolution : int
        Grid points ``r`` along each axis.

    Returns
    -------
    xs, ys : ndarray, shapes (r,), (r,)
        Grid coordinates [m].
    inside : ndarray of bool, shape (r, r)
        ``inside[i, j]``: point ``(xs[j], ys[i])`` lies in both workspaces.
    area : float
        Area of the overlap [m^2].
    """
    pa, pb = Path(workspace_boundary(a)), Path(workspace_boundary(b))
    pts = np.concatenate([pa.vertices, pb.vertices])
    lo, hi = pts.min(0), pts.max(0)
    xs, ys = np.linspace(lo[0], hi[0], resolution), np.linspace(lo[1], hi[1], resolution)
    grid = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
    inside = (pa.contains_points(grid) & pb.contains_points(grid)).reshape(resolution, resolution)
    return xs, ys, inside, float(inside.sum() * (xs[1] - xs[0]) * (ys[1] - ys[0]))


def plot_workspace(
    fingers: Mapping[str, Finger],
    *,
    object_center=None,
    object_side: float = 0.010,
    paths: Mapping[str, np.ndarray] | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Figure 4: the joint-limited workspace of each fingertip, their overlap and the square object.

    Parameters
    ----------
    fingers : mapping of str to Finger
    object_center : array_like, shape (2,), optional
        Centre of the square object [m]; omitted if None.
    object_side : float
        Side of the object [m].
    paths : mapping of str to ndarray, optional
        A desired fingertip path per finger, shape (m, 2) [m], drawn as a line
        from start (circle) to end (cross).
    ax : Axes, optional
        Draw into this axes instead of a new figure.
    """
    fig = ax.figure if ax is not None else Figure(figsize=(6.4, 5.6), layout="constrained")
    ax = ax if ax is not None else fig.add_subplot()
    for name, f in fingers.items():
        color = _COLORS.get(name, None)
        boundary = workspace_boundary(f)
        ax.add_patch(
            Polygon(boundary, closed=True, facecolor=color, alpha=0.35, edgecolor=color, label=f"{name} workspace")
        )
        ax.update_datalim(boundary)
        ax.plot(*f.base, "k^", ms=6)
        if paths and name in paths:
            p = np.asarray(paths[name])
            ax.plot(p[:, 0], p[:, 1], "-", color="k", lw=1.2)
            ax.plot(*p[0], "ko", ms=4)
            ax.plot(*p[-1], "kx", ms=6)
    if len(fingers) >= 2:
        a, b = list(fingers.values())[:2]
        xs, ys, inside, area = workspace_overlap(a, b)
        if inside.any():
            ax.contourf(xs, ys, inside.astype(float), levels=[0.5, 1.5], colors=["0.35"], alpha=0.7)
            ax.add_patch(Rectangle((0, 0), 0, 0, color="0.35", alpha=0.7, label=f"overlap ({area * 1e4:.2f} cm$^2$)"))
    if object_center is not None:
        c = np.asarray(object_center, dtype=float)
        ax.add_patch(
            Rectangle(
                c - object_side / 2,
                object_side,
                object_side,
                facecolor="#1f77b4",
                alpha=0.8,
                label=f"object ({object_side * 1000:.0f} mm square)",
            )
        )
    if paths:
        ax.plot([], [], "k-o", ms=3, label="desired fingertip path (o start, x end)")
    ax.set_aspect("equal")
    ax.margins(0.03)
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Fingertip workspaces within the joint limits")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize="small")
    return fig


def plot_tracking(result: SimulationResult, *, title: str | None = None) -> Figure:
    """Figures 5-8: tracking errors (left) and desired vs. actual joint angles (right), in degrees.

    Parameters
    ----------
    result : SimulationResult
        The run to draw.
    title : str, optional
        Figure title. Default: the controller and the finger of `result`.

    Returns
    -------
    Figure
    """
    # a fixed layout: a layout engine would draw every figure twice, and these are saved by the dozen
    fig = Figure(figsize=(11, 4.2))
    fig.subplots_adjust(left=0.065, right=0.985, bottom=0.12, top=0.86, wspace=0.22)
    ax_e, ax_q = fig.subplots(1, 2)
    n = result.q.shape[1]
    colors = [f"C{j}" for j in range(n)]
    deg = np.degrees
    for j in range(n):
        ax_e.plot(result.t, deg(result.e[:, j]), color=colors[j], label=f"$e_{j + 1}$")
        ax_q.plot(result.t, deg(result.q_des[:, j]), "--", color=colors[j], label=f"$q_{{d,{j + 1}}}$ desired")
        ax_q.plot(result.t, deg(result.q[:, j]), "-", color=colors[j], label=f"$q_{j + 1}$ actual")
    ax_e.axhline(0.0, color="k", lw=0.6)
    ax_e.set(xlabel="time [s]", ylabel="tracking error $e = q_d - q$ [deg]", title="Tracking errors")
    ax_q.set(xlabel="time [s]", ylabel="joint angle [deg]", title="Desired vs. actual joint angles")
    for ax in (ax_e, ax_q):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", ncol=2 if ax is ax_q else 1)
    fig.suptitle(title or f"{result.controller.upper()} controller, {result.finger}")
    return fig
