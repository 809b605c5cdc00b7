"""The report's interactive figures (Plotly), from what an output directory holds; no numerics beyond display.

Angles are radians in every input and shown in degrees (labelled ``[deg]``); every hover names its quantity
and unit. What is displayed is thinned to at most ``max_points`` samples per curve (`display_indices`); the
CSVs are never changed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from smarthand.kinematics.forward import forward_kinematics
from smarthand.kinematics.workspace import workspace_boundary
from smarthand.models.scenario import Scenario
from smarthand.report.animation import FINGER_COLORS
from smarthand.report.reading import GraspSeries, RunSeries

__all__ = [
    "CONTROLLER_COLORS",
    "CONTROLLER_DASHES",
    "CONTROLLER_LABELS",
    "comparison_figure",
    "display_indices",
    "grasp_figure",
    "object_shape",
    "sweep_figure",
    "robustness_figure",
    "tracking_figure",
    "workspace_figure",
]

#: Names of the paper's controllers in titles and legends.
CONTROLLER_LABELS = {"pid": "PID", "lqr": "finite-time LQR", "anfis+lqr": "ANFIS + finite-time LQR"}
#: A colour per controller, so that a controller looks the same in every figure.
CONTROLLER_COLORS = {
    "pid": "#d62728",
    "lqr": "#1f77b4",
    "anfis+lqr": "#9467bd",
    "lqr_inf": "#17becf",
    "pid_ga": "#ff7f0e",
    "pd": "#8c564b",
    "pid_torque": "#bcbd22",
}
#: Line styles per controller: the hybrid run lies on the LQR's within 1e-8 rad, so it is dotted over it.
CONTROLLER_DASHES = {"anfis+lqr": "dot"}
_OTHER = ("#7f7f7f", "#e377c2", "#2ca02c")
#: Default largest number of displayed samples per curve.
MAX_POINTS = 1001


def _label(controller: str) -> str:
    return CONTROLLER_LABELS.get(controller, controller)


def _controller_color(controller: str, i: int = 0) -> str:
    return CONTROLLER_COLORS.get(controller, _OTHER[i % len(_OTHER)])


def display_indices(m: int, max_points: int = MAX_POINTS) -> NDArray[np.intp]:
    """The samples a curve displays: every ``ceil(m / max_points)``-th, the last always included.

    Parameters
    ----------
    m : int
        Number of samples.
    max_points : int
        Largest number displayed.

    Returns
    -------
    ndarray of int, shape (<= max_points + 1,)
    """
    stride = max(1, -(-m // max_points))
    idx = np.arange(0, m, stride)
    return idx if idx[-1] == m - 1 else np.append(idx, m - 1)


def _deg(x: NDArray[np.float64]) -> NDArray[np.float32]:
    return np.degrees(x).astype(np.float32)  # displayed only: single precision halves the file


def tracking_figure(run: RunSeries, *, max_points: int = MAX_POINTS):
    """One run as the paper draws it (figures 5-10): desired and actual angles, errors and torques over time.

    Parameters
    ----------
    run : RunSeries
    max_points : int
        Largest number of displayed samples per curve.

    Returns
    -------
    plotly.graph_objects.Figure
        Three rows sharing the time axis: angles [deg], errors ``e = q_d - q`` [deg], torques [N m].
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    idx = display_indices(run.t.shape[0], max_points)
    t = run.t[idx].astype(np.float32)
    fig = make_subplots(
        rows=3,
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.06,
        subplot_titles=("joint angles: desired (dashed) and actual", "tracking error e = q_d - q", "joint torque"),
    )
    for j in range(run.n_joints):
        color = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b")[j % 5]
        q = f"q{j + 1}"
        fig.add_trace(
            go.Scatter(
                x=t,
                y=_deg(run.q_des[idx, j]),
                name=f"{q} desired",
                legendgroup=q,
                line=dict(color=color, dash="dash", width=1.5),
                hovertemplate=f"t = %{{x:.2f}} s<br>{q}_d = %{{y:.3f}} deg<extra></extra>",
            ),
            row=1,
            col=1,
        )
        fig.add_trace(
            go.Scatter(
                x=t,
                y=_deg(run.q[idx, j]),
                name=f"{q} actual",
                legendgroup=q,
                line=dict(color=color, width=2),
                hovertemplate=f"t = %{{x:.2f}} s<br>{q} = %{{y:.3f}} deg<extra></extra>",
            ),
            row=1,
            col=1,
        )
        fig.add_trace(
            go.Scatter(
                x=t,
                y=_deg(run.e[idx, j]),
                name=f"e{j + 1}",
                legendgroup=q,
                showlegend=False,
                line=dict(color=color, width=1.5),
                hovertemplate=f"t = %{{x:.2f}} s<br>e{j + 1} = %{{y:.3f}} deg<extra></extra>",
            ),
            row=2,
            col=1,
        )
        fig.add_trace(
            go.Scatter(
                x=t,
                y=run.tau[idx, j].astype(np.float32),
                name=f"tau{j + 1}",
                legendgroup=q,
                showlegend=False,
                line=dict(color=color, width=1.5),
                hovertemplate=f"t = %{{x:.2f}} s<br>tau{j + 1} = %{{y:.4g}} N m<extra></extra>",
            ),
            row=3,
            col=1,
        )
    fig.update_yaxes(title_text="q [deg]", row=1, col=1)
    fig.update_yaxes(title_text="e [deg]", row=2, col=1)
    fig.update_yaxes(title_text="tau [N m]", row=3, col=1)
    fig.update_xaxes(title_text="t [s]", row=3, col=1)
    fig.update_layout(height=620, hovermode="x unified", margin=dict(l=60, r=20, t=40, b=40))
    return fig


def comparison_figure(runs: Sequence[RunSeries], *, max_points: int = MAX_POINTS):
    """The paper's question at a glance: every controller's joint angles against the desired, per finger.

    Parameters
    ----------
    runs : sequence of RunSeries
        The runs to compare (several controllers of the same fingers).
    max_points : int
        Largest number of displayed samples per curve.

    Returns
    -------
    plotly.graph_objects.Figure
        One column per finger, one row per joint: the desired angle (black, dashed) and each controller's
        actual angle [deg] over time [s].
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fingers = list(dict.fromkeys(r.finger for r in runs))
    controllers = list(dict.fromkeys(r.controller for r in runs))
    rows = max(r.n_joints for r in runs)
    titles = [
        f"{f}, q{j + 1}" if j < next(r.n_joints for r in runs if r.finger == f) else ""
        for j in range(rows)
        for f in fingers
    ]
    fig = make_subplots(
        rows=rows,
        cols=len(fingers),
        shared_xaxes=True,
        subplot_titles=titles,
        vertical_spacing=0.07,
        horizontal_spacing=0.07,
    )
    shown: set[str] = set()
    for col, finger in enumerate(fingers, start=1):
        mine = [r for r in runs if r.finger == finger]
        for j in range(mine[0].n_joints):
            first = mine[0]
            idx = display_indices(first.t.shape[0], max_points)
            fig.add_trace(
                go.Scatter(
                    x=first.t[idx].astype(np.float32),
                    y=_deg(first.q_des[idx, j]),
                    name="desired",
                    legendgroup="desired",
                    showlegend="desired" not in shown,
                    line=dict(color="black", dash="dash", width=1.5),
                    hovertemplate=f"t = %{{x:.2f}} s<br>{finger} q{j + 1}_d = %{{y:.3f}} deg<extra>desired</extra>",
                ),
                row=j + 1,
                col=col,
            )
            shown.add("desired")
            for r in mine:
                idx = display_indices(r.t.shape[0], max_points)
                label = _label(r.controller)
                fig.add_trace(
                    go.Scatter(
                        x=r.t[idx].astype(np.float32),
                        y=_deg(r.q[idx, j]),
                        name=label,
                        legendgroup=r.controller,
                        showlegend=r.controller not in shown,
                        line=dict(
                            color=_controller_color(r.controller, controllers.index(r.controller)),
                            width=2.5 if r.controller in CONTROLLER_DASHES else 2,
                            dash=CONTROLLER_DASHES.get(r.controller, "solid"),
                        ),
                        hovertemplate=f"t = %{{x:.2f}} s<br>{finger} q{j + 1} = %{{y:.3f}} deg<extra>{label}</extra>",
                    ),
                    row=j + 1,
                    col=col,
                )
                shown.add(r.controller)
            fig.update_yaxes(title_text="q [deg]" if col == 1 else None, row=j + 1, col=col)
        # the last row of a finger with fewer joints is not the figure's last: it needs its own time ticks
        fig.update_xaxes(title_text="t [s]", showticklabels=True, row=mine[0].n_joints, col=col)
    fig.update_layout(
        height=220 * rows + 80,
        margin=dict(l=60, r=20, t=40, b=40),
        legend=dict(orientation="h", y=1.06, x=0),
        hovermode="x unified",
    )
    return fig


#: Colours of a grasp's phases: the approach (shaded until the first contact), and the support's removal.
PHASE_COLORS = {"approach": "rgba(255, 127, 14, 0.10)", "contact": "#2ca02c", "support removed": "#555"}


def _phase_marks(
    fig, rows: int, *, switches: Mapping[str, Sequence[tuple[float, str]]], release_time: float, t_end: float
) -> None:
    """Shade the approach (until the first finger's contact), a dashed line at each finger's switch, and a
    solid line where the support was removed, in every row; the names over the top row."""
    contacts = [ts for sw in switches.values() for ts, phase in sw if phase == "contact"]
    first = min(contacts) if contacts else t_end
    for row in range(1, rows + 1):
        ref = "" if row == 1 else str(row)
        span = dict(xref=f"x{ref}", yref=f"y{ref} domain", y0=0, y1=1)
        fig.add_shape(
            type="rect", x0=0.0, x1=first, fillcolor=PHASE_COLORS["approach"], line=dict(width=0), layer="below", **span
        )
        for sw in switches.values():
            for ts, phase in sw[1:]:
                color = PHASE_COLORS.get(phase, "#999")
                fig.add_shape(type="line", x0=ts, x1=ts, line=dict(color=color, width=1, dash="dash"), **span)
        color = PHASE_COLORS["support removed"]
        fig.add_shape(type="line", x0=release_time, x1=release_time, line=dict(color=color, width=1.5), **span)
    labels = [(0.5 * first, "approach", "center")]
    labels += [(first, "contact", "left"), (release_time, "support removed", "left")]
    for x, text, align in labels:
        fig.add_annotation(
            x=x,
            y=0.98,
            xref="x",
            yref="y domain",
            text=text,
            showarrow=False,
            yanchor="top",
            xanchor=align,
            xshift=4 if align == "left" else 0,
            font=dict(size=11, color="#444"),
        )


def grasp_figure(
    series: GraspSeries,
    *,
    release_time: float,
    switches: Mapping[str, Sequence[tuple[float, str]]],
    weight: float | None = None,
    max_points: int = MAX_POINTS,
):
    """A grasp over time: per-finger normal and friction forces, the object's displacement, the joint errors.

    Parameters
    ----------
    series : GraspSeries
        The grasp's time series (``grasp.csv``).
    release_time : float
        When the support was removed [s].
    switches : mapping of str to sequence of (float, str)
        Per finger, each ``(t, phase)`` switch [s] (the record's ``switches``), the first the start.
    weight : float, optional
        The object's weight [N], drawn as a dotted line with the forces.
    max_points : int
        Largest number of displayed samples per curve.

    Returns
    -------
    plotly.graph_objects.Figure
        Three rows sharing the time axis [s]: forces [N] (normal solid, friction dashed, per finger), the
        displacement from the position at the release [mm], the approach errors ``q_d - q`` [deg]; the approach
        shaded, each finger's contact dashed, the support's removal a solid line.
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    idx = display_indices(series.t.shape[0], max_points)
    t = series.t[idx].astype(np.float32)
    fig = make_subplots(
        rows=3,
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.07,
        subplot_titles=(
            "contact forces on the object: normal (solid) and friction (dashed)",
            "object displacement from its position at the support's removal",
            "joint errors: approach reference - q",
        ),
    )
    for i, finger in enumerate(series.fingers):
        color = FINGER_COLORS.get(finger, _OTHER[i % len(_OTHER)])
        for what, values, dash in (
            ("normal", series.normal_force, "solid"),
            ("friction", series.friction_force, "dash"),
        ):
            fig.add_trace(
                go.Scatter(
                    x=t,
                    y=values[i, idx].astype(np.float32),
                    name=f"{finger} {what}",
                    legendgroup=finger,
                    line=dict(color=color, dash=dash, width=2 if dash == "solid" else 1.5),
                    hovertemplate=f"t = %{{x:.3f}} s<br>{finger} {what} = %{{y:.4g}} N<extra></extra>",
                ),
                row=1,
                col=1,
            )
    if weight is not None:
        fig.add_trace(
            go.Scatter(
                x=[float(t[0]), float(t[-1])],
                y=[weight, weight],
                mode="lines",
                name="weight m g",
                line=dict(color="black", dash="dot", width=1),
                hovertemplate=f"m g = {weight:.4g} N<extra></extra>",
            ),
            row=1,
            col=1,
        )
    fig.add_trace(
        go.Scatter(
            x=t,
            y=(1e3 * series.displacement(release_time)[idx]).astype(np.float32),
            name="displacement",
            line=dict(color="#d62728", width=2),
            hovertemplate="t = %{x:.3f} s<br>displacement = %{y:.4g} mm<extra></extra>",
        ),
        row=2,
        col=1,
    )
    for i, finger in enumerate(series.fingers):
        color = FINGER_COLORS.get(finger, _OTHER[i % len(_OTHER)])
        e = series.q_des[i] - series.q[i]
        for j in range(e.shape[1]):
            fig.add_trace(
                go.Scatter(
                    x=t,
                    y=_deg(e[idx, j]),
                    name=f"{finger} e{j + 1}",
                    legendgroup=finger,
                    showlegend=False,
                    line=dict(color=color, width=1.5, dash=("solid", "dash", "dot", "dashdot")[j % 4]),
                    hovertemplate=f"t = %{{x:.3f}} s<br>{finger} e{j + 1} = %{{y:.4g}} deg<extra></extra>",
                ),
                row=3,
                col=1,
            )
    _phase_marks(fig, 3, switches=switches, release_time=release_time, t_end=float(series.t[-1]))
    fig.update_yaxes(title_text="force [N]", row=1, col=1)
    fig.update_yaxes(title_text="displacement [mm]", row=2, col=1)
    fig.update_yaxes(title_text="e [deg]", row=3, col=1)
    fig.update_xaxes(title_text="t [s]", row=3, col=1)
    fig.update_layout(height=720, hovermode="x unified", margin=dict(l=60, r=20, t=50, b=40))
    return fig


def object_shape(scenario: Scenario) -> dict:
    """The square object of the paper's figure 4, as a Plotly layout shape in data coordinates [m].

    Parameters
    ----------
    scenario : Scenario
        Its ``object_center`` and ``object_side`` [m].
    """
    (cx, cy), s = scenario.object_center, scenario.object_side
    return dict(
        type="rect",
        x0=cx - s / 2,
        x1=cx + s / 2,
        y0=cy - s / 2,
        y1=cy + s / 2,
        fillcolor="#1f77b4",
        opacity=0.5,
        line=dict(width=0),
        layer="below",
    )


def workspace_figure(scenario: Scenario, runs: Sequence[RunSeries], *, max_points: int = MAX_POINTS):
    """The paper's figure 4 with the runs on it: workspaces, the object, desired and actual fingertip paths.

    Parameters
    ----------
    scenario : Scenario
        The fingers (their joint-limited workspaces) and the object.
    runs : sequence of RunSeries
        Runs whose actual fingertip paths are drawn (forward kinematics of their joint angles).
    max_points : int
        Largest number of displayed samples per path.

    Returns
    -------
    plotly.graph_objects.Figure
        Positions in metres, with equal axis scales.
    """
    import plotly.graph_objects as go

    fig = go.Figure()
    controllers = list(dict.fromkeys(r.controller for r in runs))
    for i, (name, setup) in enumerate(scenario.fingers.items()):
        color = FINGER_COLORS.get(name, _OTHER[i % len(_OTHER)])
        if setup.finger.n_independent == 2:
            b = workspace_boundary(setup.finger)
            fig.add_trace(
                go.Scatter(
                    x=np.append(b[:, 0], b[0, 0]),
                    y=np.append(b[:, 1], b[0, 1]),
                    fill="toself",
                    mode="lines",
                    line=dict(color=color, width=1),
                    opacity=0.35,
                    name=f"{name} workspace",
                    hoverinfo="skip",
                )
            )
        desired = next((r for r in runs if r.finger == name), None)
        if desired is not None:
            idx = display_indices(desired.t.shape[0], max_points)
            p = forward_kinematics(setup.finger, desired.q_des[idx])
            fig.add_trace(
                go.Scatter(
                    x=p[:, 0],
                    y=p[:, 1],
                    mode="lines",
                    line=dict(color="black", dash="dash"),
                    name=f"{name} desired path",
                    hovertemplate="x = %{x:.4f} m<br>y = %{y:.4f} m<extra>desired</extra>",
                )
            )
    for r in runs:
        if r.finger not in scenario.fingers:
            continue
        idx = display_indices(r.t.shape[0], max_points)
        p = forward_kinematics(scenario.fingers[r.finger].finger, r.q[idx])
        label = _label(r.controller)
        fig.add_trace(
            go.Scatter(
                x=p[:, 0],
                y=p[:, 1],
                mode="lines",
                name=f"{r.finger}, {label}",
                line=dict(color=_controller_color(r.controller, controllers.index(r.controller)), width=1.5),
                customdata=r.t[idx],
                hovertemplate="t = %{customdata:.2f} s<br>x = %{x:.4f} m<br>y = %{y:.4f} m"
                f"<extra>{r.finger}, {label}</extra>",
            )
        )
    fig.add_shape(**object_shape(scenario))
    fig.update_xaxes(title_text="x [m]")
    fig.update_yaxes(title_text="y [m]", scaleanchor="x", scaleratio=1)
    fig.update_layout(height=560, margin=dict(l=60, r=20, t=30, b=40), hovermode="closest")
    return fig


def robustness_figure(results: Mapping[str, np.ndarray]):
    """A Monte Carlo study's spread: per controller and finger, box plots of each run's RMS error and overshoot.

    Parameters
    ----------
    results : mapping of str to ndarray
        Columns of ``results.csv``: ``controller``, ``finger``, ``duration_s``, ``rms_error_rad``,
        ``overshoot_pct`` (one row per run and joint).

    Returns
    -------
    plotly.graph_objects.Figure
        RMS error [deg] (left) and overshoot [%] (right).
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fig = make_subplots(rows=1, cols=2, subplot_titles=("RMS tracking error per joint", "overshoot per joint"))
    ctrl, finger = np.asarray(results["controller"]).astype(str), np.asarray(results["finger"]).astype(str)
    dur = np.asarray(results.get("duration_s", np.zeros(ctrl.shape)), dtype=float)
    groups = list(dict.fromkeys(zip(ctrl, dur)))
    for i, (c, d) in enumerate(groups):
        sel = (ctrl == c) & (dur == d)
        name = f"{_label(c)}, {d:g} s" if len(set(dur)) > 1 else _label(c)
        for col, (column, scale, unit) in enumerate(
            (("rms_error_rad", np.degrees(1.0), "deg"), ("overshoot_pct", 1.0, "%")), start=1
        ):
            fig.add_trace(
                go.Box(
                    x=finger[sel],
                    y=np.asarray(results[column], dtype=float)[sel] * scale,
                    name=name,
                    legendgroup=name,
                    showlegend=col == 1,
                    boxpoints="outliers",
                    marker_color=_controller_color(c, i),
                    hovertemplate=f"%{{x}}: %{{y:.4g}} {unit}<extra>{name}</extra>",
                ),
                row=1,
                col=col,
            )
    fig.update_yaxes(title_text="RMS e [deg]", row=1, col=1)
    fig.update_yaxes(title_text="overshoot [%]", row=1, col=2)
    fig.update_layout(boxmode="group", height=460, margin=dict(l=60, r=20, t=40, b=40))
    return fig


def sweep_figure(
    cost: Sequence[Sequence[float | None]],
    x: tuple[str, Sequence[float]],
    y: tuple[str, Sequence[float]],
    *,
    title: str = "",
):
    """A gain sweep's cost over its grid, as a heat map on a log colour scale (empty cells: diverged).

    Parameters
    ----------
    cost : sequence of sequence of float or None, shape (len(y), len(x))
        The integral of the squared tracking error summed over joints [rad^2 s]; None or NaN where a point
        failed.
    x, y : tuple of (str, sequence of float)
        Each axis's parameter name and values.
    title : str
        The figure's title.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    import plotly.graph_objects as go

    c = np.array([[np.nan if v is None else float(v) for v in row] for row in cost], dtype=float)
    ok = np.isfinite(c) & (c > 0)
    z = np.where(ok, np.log10(np.where(ok, c, 1.0)), np.nan)
    xs, ys = [f"{v:.4g}" for v in x[1]], [f"{v:.4g}" for v in y[1]]  # category labels: 1000, not 1e+03
    fig = go.Figure(
        go.Heatmap(
            z=z,
            x=xs,
            y=ys,
            customdata=c,
            colorscale="Viridis",
            colorbar=dict(title="log10 ISE"),
            hovertemplate=f"{x[0]} = %{{x}}<br>{y[0]} = %{{y}}<br>ISE = %{{customdata:.4g}} rad^2 s<extra></extra>",
        )
    )
    if ok.any():
        iy, ix = np.unravel_index(np.nanargmin(np.where(ok, c, np.nan)), c.shape)
        fig.add_trace(
            go.Scatter(
                x=[xs[ix]],
                y=[ys[iy]],
                mode="markers",
                name="best",
                marker=dict(symbol="star", size=16, color="white", line=dict(color="black", width=1)),
                hovertemplate=f"best: ISE = {c[iy, ix]:.4g} rad^2 s<extra></extra>",
            )
        )
    fig.update_layout(title=title, height=480, xaxis_title=x[0], yaxis_title=y[0], margin=dict(l=60, r=20, t=50, b=40))
    return fig
