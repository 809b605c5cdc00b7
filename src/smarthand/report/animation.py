"""The fingers in motion: link-frame positions over time, and a Plotly figure whose frames replay them.

The animation is built in two steps so that a spatial hand plugs in beside the planar fingers:

1. `planar_link_motion` turns a run's desired and actual joint angles into the positions of the base, every
   joint and the fingertip over time, a `LinkMotion` whose points have ``d = 2`` coordinates;
   `spatial_link_motion` does the same for a finger of a spatial `Hand` (``d = 3``, in the hand frame,
   through its mount).
2. `animation_figure` lays the motions out side by side, one panel for the desired motion and one per
   controller for the actual motion (the desired drawn faintly behind it), and adds one Plotly frame per
   displayed instant. Traces are built by the function registered for the points' dimension in
   `_TRACES`: ``go.Scatter`` in equal-scale axes for ``d = 2``, ``go.Scatter3d`` in a scene per panel for
   ``d = 3`` (to scale, seen through one camera: `HAND_CAMERA` for a hand, whose palm `palm_outline` draws).
   Other moving things (a grasp's object and its contact forces) are `MovingShape` polylines, drawn in the
   panels named for them and moved by the same frames.

The frames are replayed by the report's own controls (play/pause, a time slider) through
``Plotly.animate(..., {mode: "immediate", frame: {duration: 0, redraw: false}})``; 3-D scenes need
``redraw: true``, which the figure asks for in ``layout.meta.redraw`` (see `smarthand.report.assets`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.kinematics.forward import link_points
from smarthand.kinematics.spatial import hand_link_points
from smarthand.models.finger import Finger
from smarthand.models.spatial import Hand

__all__ = [
    "FINGER_COLORS",
    "LinkMotion",
    "MovingShape",
    "animation_figure",
    "arrow_points",
    "HAND_CAMERA",
    "frame_indices",
    "object_outline",
    "palm_outline",
    "planar_link_motion",
    "spatial_link_motion",
]

#: Colours of the paper's fingers (its figure 4: pink thumb, green index); others take Plotly's cycle.
FINGER_COLORS = {"thumb": "#e377c2", "index": "#2ca02c"}
_CYCLE = ("#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#17becf", "#bcbd22", "#7f7f7f", "#d62728")
#: Default number of displayed instants of an animation (every 0.1 s of the paper's 20 s).
DEFAULT_FRAMES = 201
#: Plotly scene camera for a hand drawn in its hand frame (x distal, z out of the palm, y toward the little
#: finger): palm up, seen from above the wrist and a little from the thumb's side, as one sees one's own right
#: hand: the fingers side by side, curling up toward the viewer, the thumb in front on the right.
HAND_CAMERA = dict(up=dict(x=0.0, y=0.0, z=1.0), eye=dict(x=-1.5, y=-0.55, z=1.0), center=dict(x=0.0, y=0.0, z=-0.12))


@dataclass(frozen=True, eq=False)
class LinkMotion:
    """A chain's base, joints and tip over time, desired and actual.

    Attributes
    ----------
    name : str
        The chain (finger) name.
    t : ndarray, shape (T,)
        The displayed instants [s].
    desired, actual : ndarray, shape (T, k, d)
        Positions of the ``k`` points (base, joints, tip: ``k = n + 1`` for ``n`` joints) in ``d = 2`` (planar)
        or ``d = 3`` (spatial) coordinates of the hand frame [m], from the desired and the actual joint angles.
    """

    name: str
    t: NDArray[np.float64]
    desired: NDArray[np.float64]
    actual: NDArray[np.float64]

    def __post_init__(self) -> None:
        t, d, a = (np.asarray(v, dtype=float) for v in (self.t, self.desired, self.actual))
        if t.ndim != 1 or d.ndim != 3 or d.shape != a.shape or d.shape[0] != t.shape[0] or d.shape[2] not in (2, 3):
            raise SmarthandError(
                f"`desired` and `actual` must both have shape (T, k, 2) or (T, k, 3) with T = len(t) = {t.shape}; "
                f"got {d.shape} and {a.shape}"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "desired", d)
        object.__setattr__(self, "actual", a)

    @property
    def dimension(self) -> int:
        """Number of coordinates ``d`` of each point (2 or 3)."""
        return int(self.desired.shape[2])


@dataclass(frozen=True, eq=False)
class MovingShape:
    """A planar polyline over time, drawn beside the chains and moved by the same frames (an object, an arrow).

    Attributes
    ----------
    name : str
        Its name in the legend and on hover.
    t : ndarray, shape (T,)
        The displayed instants [s] (those of the chains).
    points : ndarray, shape (T, p, 2)
        Its ``p`` vertices at each instant [m]; NaN breaks the line (several arrows in one shape).
    color : str
        Its colour.
    fill : bool
        Whether it is a filled polygon (``fill="toself"``) rather than a line.
    width : float
        Its line width [px].
    """

    name: str
    t: NDArray[np.float64]
    points: NDArray[np.float64]
    color: str = "#1f77b4"
    fill: bool = False
    width: float = 2.0

    def __post_init__(self) -> None:
        t, p = np.asarray(self.t, dtype=float), np.asarray(self.points, dtype=float)
        if t.ndim != 1 or p.ndim != 3 or p.shape[0] != t.shape[0] or p.shape[2] != 2:
            raise SmarthandError(f"`points` must have shape (T, p, 2) with T = len(t) = {t.shape}; got {p.shape}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "points", p)

    def trace(self, i: int) -> dict:
        """The keyword arguments of the ``go.Scatter`` drawing instant `i` (NaN as null: a break).

        Parameters
        ----------
        i : int
            The instant's index in `t`.

        Returns
        -------
        dict
            ``x`` and ``y``, lists [m].
        """
        xy = np.round(self.points[i], 6)
        x, y = ([None if np.isnan(v) else float(v) for v in xy[:, j]] for j in (0, 1))
        return dict(x=x, y=y)

    def style(self) -> dict:
        """The constant keyword arguments of its ``go.Scatter`` (mode, line, fill, name).

        Returns
        -------
        dict
        """
        style = dict(mode="lines", line=dict(color=self.color, width=self.width), name=self.name, hoverinfo="name")
        if self.fill:
            style.update(fill="toself", fillcolor=self.color, opacity=0.55, line=dict(color=self.color, width=1))
        return style


def frame_indices(m: int, frames: int = DEFAULT_FRAMES) -> NDArray[np.intp]:
    """Indices of the samples shown as frames: at most `frames`, evenly spaced, the first and last included.

    Parameters
    ----------
    m : int
        Number of samples.
    frames : int
        Largest number of frames (>= 2).

    Returns
    -------
    ndarray of int, shape (min(m, frames),)
    """
    if frames < 2:
        raise SmarthandError(f"`frames` must be an integer >= 2, got {frames}")
    return np.unique(np.linspace(0, m - 1, min(m, frames)).round().astype(np.intp))


def planar_link_motion(
    finger: Finger, t: NDArray[np.float64], q_des: NDArray[np.float64], q: NDArray[np.float64]
) -> LinkMotion:
    """A planar finger's points over time from its desired and actual joint angles (`link_points`).

    Parameters
    ----------
    finger : Finger
    t : ndarray, shape (T,)
        Times [s].
    q_des, q : ndarray, shape (T, n)
        Desired and actual joint angles [rad].

    Returns
    -------
    LinkMotion
        With ``d = 2`` and ``k = n + 1``.
    """
    return LinkMotion(name=finger.name, t=t, desired=link_points(finger, q_des), actual=link_points(finger, q))


def spatial_link_motion(
    hand: Hand, finger_name: str, t: NDArray[np.float64], q_des: NDArray[np.float64], q: NDArray[np.float64]
) -> LinkMotion:
    """A spatial hand's finger over time, in the hand frame, from its desired and actual joint angles.

    Parameters
    ----------
    hand : Hand
    finger_name : str
        A finger of `hand`.
    t : ndarray, shape (T,)
        Times [s].
    q_des, q : ndarray, shape (T, n)
        Desired and actual joint angles [rad].

    Returns
    -------
    LinkMotion
        With ``d = 3`` and ``k = n + 1`` (each joint's origin, then the tip; `hand_link_points`).
    """
    return LinkMotion(
        name=finger_name,
        t=t,
        desired=hand_link_points(hand, finger_name, q_des),
        actual=hand_link_points(hand, finger_name, q),
    )


def palm_outline(hand: Hand) -> NDArray[np.float64]:
    """The palm drawn as the closed polygon through the fingers' mounts, in the hand's finger order.

    Parameters
    ----------
    hand : Hand

    Returns
    -------
    ndarray, shape (F + 1, 3)
        The mount origins ``hand.mounts[i].xyz`` in the hand frame [m], the first repeated at the end.
    """
    xyz = np.array([m.xyz for m in hand.mounts], dtype=float)
    return np.concatenate([xyz, xyz[:1]])


def object_outline(shape: str, size: float) -> NDArray[np.float64]:
    """A grasped object's outline in its plane, about its centre: a square of side `size`, else a circle.

    Parameters
    ----------
    shape : str
        ``"square"`` or ``"box"`` (a cube: a square), ``"cylinder"`` (its axis out of the plane) or ``"sphere"``
        (a circle).
    size : float
        The edge or diameter [m].

    Returns
    -------
    ndarray, shape (p, 2)
        The closed outline (the first vertex repeated) [m].
    """
    h = 0.5 * size
    if shape in ("square", "box"):
        return np.array([[-h, -h], [h, -h], [h, h], [-h, h], [-h, -h]])
    a = np.linspace(0.0, 2 * np.pi, 33)
    return h * np.stack([np.cos(a), np.sin(a)], axis=-1)


def arrow_points(heads: NDArray[np.float64], vectors: NDArray[np.float64]) -> NDArray[np.float64]:
    """Arrows as one polyline per instant: for each, the shaft to its head and the two barbs, NaN between.

    Parameters
    ----------
    heads : ndarray, shape (T, k, 2)
        Where each of the ``k`` arrows points [m].
    vectors : ndarray, shape (T, k, 2)
        Each arrow, tail to head [m]; a zero vector is not drawn (NaN).

    Returns
    -------
    ndarray, shape (T, 7 k, 2)
        Per arrow: tail, head, barb, NaN, head, barb, NaN (the barbs a quarter of the length, 25 degrees off).
    """
    heads, vectors = np.asarray(heads, dtype=float), np.asarray(vectors, dtype=float)
    tails = heads - vectors
    c, s = np.cos(np.radians(25.0)), np.sin(np.radians(25.0))
    back = -0.25 * vectors
    left = heads + np.stack([c * back[..., 0] - s * back[..., 1], s * back[..., 0] + c * back[..., 1]], axis=-1)
    right = heads + np.stack([c * back[..., 0] + s * back[..., 1], -s * back[..., 0] + c * back[..., 1]], axis=-1)
    gap = np.full_like(heads, np.nan)
    out = np.stack([tails, heads, left, gap, heads, right, gap], axis=2)  # (T, k, 7, 2)
    out[np.linalg.norm(vectors, axis=-1) == 0.0] = np.nan
    return out.reshape(heads.shape[0], -1, 2)


def _color(name: str, i: int) -> str:
    return FINGER_COLORS.get(name, _CYCLE[i % len(_CYCLE)])


def _planar_traces(motion: LinkMotion, which: str, *, ghost: bool, color: str, i: int, panel: str) -> dict:
    """A Scatter of one chain at instant `i` (the keyword arguments of `go.Scatter`, minus the axes)."""
    pts = getattr(motion, which)[i]
    hover = f"{motion.name} ({which})<br>x = %{{x:.4f}} m<br>y = %{{y:.4f}} m<extra>{panel}</extra>"
    style = dict(
        mode="lines+markers",
        line=dict(color=color, width=3 if ghost else 6, dash="dot" if ghost else "solid"),
        marker=dict(size=5 if ghost else 9, color=color),
        opacity=0.35 if ghost else 1.0,
    )
    xy = np.round(pts, 6)  # 1 um: plain lists, which Plotly's frames take as they are
    return dict(x=xy[:, 0].tolist(), y=xy[:, 1].tolist(), hovertemplate=hover, **style)


def _spatial_traces(motion: LinkMotion, which: str, *, ghost: bool, color: str, i: int, panel: str) -> dict:
    """A Scatter3d of one chain at instant `i` (the keyword arguments of `go.Scatter3d`, minus the scene)."""
    xyz = np.round(getattr(motion, which)[i], 6)
    hover = f"{motion.name} ({which})<br>x = %{{x:.4f}} m<br>y = %{{y:.4f}} m<br>z = %{{z:.4f}} m<extra>{panel}</extra>"
    style = dict(
        mode="lines+markers",
        line=dict(color=color, width=3 if ghost else 7, dash="dot" if ghost else "solid"),
        marker=dict(size=2 if ghost else 4, color=color),
        opacity=0.35 if ghost else 1.0,
    )
    return dict(x=xyz[:, 0].tolist(), y=xyz[:, 1].tolist(), z=xyz[:, 2].tolist(), hovertemplate=hover, **style)


#: Per dimension of the points: the trace builder, the Plotly trace type, the subplot type, and whether a frame
#: must be redrawn (3-D scenes do not follow ``redraw: false``).
_TRACES = {2: (_planar_traces, "Scatter", "xy", False), 3: (_spatial_traces, "Scatter3d", "scene", True)}


def animation_figure(
    panels: Mapping[str, Sequence[LinkMotion]],
    *,
    desired_title: str = "desired",
    obstacles: Sequence[dict] = (),
    outlines: Sequence[NDArray[np.float64]] = (),
    camera: Mapping | None = None,
    bodies: Mapping[str, Sequence[MovingShape]] | None = None,
    height: int = 460,
):
    """A figure replaying chains side by side: the desired motion, then one panel per entry of `panels`.

    Parameters
    ----------
    panels : mapping of str to sequence of LinkMotion
        Per panel title (a controller), the chains it moves; every motion shares the instants ``t`` and the
        dimension ``d`` of the first. The first panel's desired motions fill the leading "desired" panel;
        each panel draws its actual motion, with its own desired motion faintly behind.
    desired_title : str
        Title of the leading panel.
    obstacles : sequence of dict
        Plotly layout shapes drawn in every planar panel (the object), in data coordinates [m] (their
        ``xref`` and ``yref`` are set per panel); not drawn in 3-D scenes.
    outlines : sequence of ndarray, each shape (p, d)
        Fixed polylines drawn in grey in every panel, in the points' coordinates [m] (a hand's palm,
        `palm_outline`); they do not move with the frames.
    camera : mapping, optional
        The camera of every 3-D scene (Plotly's ``scene.camera``: ``eye``, ``up``, ``center``; `HAND_CAMERA`
        for a hand in its hand frame); default Plotly's. Ignored for ``d = 2``.
    bodies : mapping of str to sequence of MovingShape, optional
        Per panel title (`desired_title` or a key of `panels`), moving polylines drawn over its chains (a
        grasp's object, its contact forces), sharing the chains' instants; planar (``d = 2``) only.
    height : int
        Figure height [px].

    Returns
    -------
    plotly.graph_objects.Figure
        With one frame per instant, named ``"0"``, ``"1"``, ...; ``layout.meta`` holds ``times`` (the instants
        [s]), ``animated`` (the indices of the traces the frames move: the chains', then the bodies') and
        ``redraw`` (whether a frame must be redrawn: true for 3-D).
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    if not panels or not all(panels.values()):
        raise SmarthandError("`panels` must map at least one title to a non-empty sequence of LinkMotion")
    first = next(iter(panels.values()))[0]
    t, d = first.t, first.dimension
    for title, motions in panels.items():
        for m in motions:
            if m.dimension != d or m.t.shape != t.shape or not np.allclose(m.t, t):
                raise SmarthandError(
                    f"`panels` must share the instants and dimension of the first motion; {title!r} {m.name!r} "
                    f"has {m.t.shape[0]} instants in {m.dimension} dimensions, expected {t.shape[0]} in {d}"
                )
    moving: list[tuple[int, MovingShape]] = []
    for title, shapes in (bodies or {}).items():
        cols = [desired_title, *panels]
        if title not in cols:
            raise SmarthandError(f"`bodies` must be keyed by panel titles, one of {cols}; got {title!r}")
        for shape in shapes:
            if d != 2 or shape.t.shape != t.shape or not np.allclose(shape.t, t):
                raise SmarthandError(
                    f"`bodies` must be planar and share the chains' {t.shape[0]} instants; {shape.name!r} has "
                    f"{shape.t.shape[0]} instants, the chains {d} dimensions"
                )
            moving.append((cols.index(title) + 1, shape))
    build, trace_type, subplot, redraw = _TRACES[d]
    Trace = getattr(go, trace_type)
    coords = ("x", "y", "z")[:d]
    titles = [desired_title, *panels]
    fig = make_subplots(
        rows=1,
        cols=len(titles),
        subplot_titles=titles,
        horizontal_spacing=0.04 if d == 2 else 0.01,
        specs=[[{"type": subplot} for _ in titles]],
    )
    # (column, motion, which, ghost) of every animated trace, in trace order
    layout_of: list[tuple[int, LinkMotion, str, bool]] = []
    for m in next(iter(panels.values())):
        layout_of.append((1, m, "desired", False))
    for col, motions in enumerate(panels.values(), start=2):
        for m in motions:
            layout_of.append((col, m, "desired", True))
            layout_of.append((col, m, "actual", False))
    names = sorted({m.name for _, m, _, _ in layout_of}, key=[m.name for _, m, _, _ in layout_of].index)
    colors = {name: _color(name, i) for i, name in enumerate(names)}
    shown: set[str] = set()
    for col, m, which, ghost in layout_of:
        kw = build(m, which, ghost=ghost, color=colors[m.name], i=0, panel=titles[col - 1])
        legend = m.name not in shown and not ghost
        shown.add(m.name)
        fig.add_trace(Trace(name=m.name, legendgroup=m.name, showlegend=legend, **kw), row=1, col=col)
    for col, shape in moving:
        legend = shape.name not in shown
        shown.add(shape.name)
        fig.add_trace(
            go.Scatter(**shape.trace(0), **shape.style(), legendgroup=shape.name, showlegend=legend), row=1, col=col
        )
    # static fingertip paths behind the chains (desired: grey; actual: the finger's colour), then the outlines
    animated = list(range(len(layout_of) + len(moving)))
    outlines = [np.asarray(o, dtype=float) for o in outlines]
    for o in outlines:
        if o.ndim != 2 or o.shape[1] != d:
            raise SmarthandError(f"`outlines` must hold arrays of shape (p, {d}), like the points; got {o.shape}")
    for col, m, which, ghost in layout_of:
        if ghost:
            continue
        tip = getattr(m, which)[:, -1]
        fig.add_trace(
            Trace(
                **{c: tip[:, j] for j, c in enumerate(coords)},
                mode="lines",
                line=dict(color="#888" if which == "desired" else colors[m.name], width=1 if d == 2 else 2),
                opacity=0.6,
                showlegend=False,
                hoverinfo="skip",
            ),
            row=1,
            col=col,
        )
    for col in range(1, len(titles) + 1):
        for o in outlines:
            fig.add_trace(
                Trace(
                    **{c: np.round(o[:, j], 6) for j, c in enumerate(coords)},
                    mode="lines",
                    line=dict(color="#555", width=2 if d == 2 else 4),
                    opacity=0.7,
                    showlegend=False,
                    hoverinfo="skip",
                ),
                row=1,
                col=col,
            )
    pts = np.concatenate([np.concatenate([m.desired, m.actual]).reshape(-1, d) for _, m, _, _ in layout_of] + outlines)
    # a body counts where it starts: an object that falls leaves the view rather than shrinking the fingers
    pts = np.concatenate([pts, *(shape.points[0] for _, shape in moving)])
    lo, hi = np.nanmin(pts, 0), np.nanmax(pts, 0)
    pad = 0.08 * float((hi - lo).max())
    ranges = [[float(lo[j] - pad), float(hi[j] + pad)] for j in range(d)]
    for col in range(1, len(titles) + 1):
        suffix = "" if col == 1 else str(col)
        if d == 2:
            fig.update_xaxes(range=ranges[0], title_text="x [m]", row=1, col=col)
            fig.update_yaxes(
                range=ranges[1],
                scaleanchor=f"x{suffix}",
                scaleratio=1,
                title_text="y [m]" if col == 1 else None,
                row=1,
                col=col,
            )
            for shape in obstacles:
                fig.add_shape(**{**shape, "xref": f"x{suffix}", "yref": f"y{suffix}"})
        else:  # the same box in every scene, to scale
            axes = {f"{c}axis": dict(range=r, title=f"{c} [m]") for c, r in zip(coords, ranges)}
            span = np.array([r[1] - r[0] for r in ranges])
            ratio = dict(zip(coords, (span / span.max()).tolist()))
            scene = dict(**axes, aspectmode="manual", aspectratio=ratio)
            if camera is not None:
                scene["camera"] = dict(camera)
            fig.update_layout({f"scene{suffix}": scene})
    frames = []
    for i in range(t.shape[0]):
        data = [
            Trace(
                **{
                    c: v
                    for c, v in build(m, which, ghost=ghost, color=colors[m.name], i=i, panel="").items()
                    if c in coords
                }
            )
            for _, m, which, ghost in layout_of
        ]
        data += [go.Scatter(**shape.trace(i)) for _, shape in moving]
        frames.append(go.Frame(name=str(i), data=data, traces=animated))
    fig.frames = frames
    fig.update_layout(
        height=height,
        margin=dict(l=50, r=20, t=40, b=40),
        legend=dict(orientation="h", y=-0.15),
        meta=dict(times=[round(float(v), 6) for v in t], animated=animated, redraw=redraw),
        hovermode="closest",
    )
    return fig
