"""Assembling the report: one self-contained HTML page from an `OutputDirectory`.

The page embeds Plotly's JavaScript bundle from the installed ``plotly`` wheel (no CDN, nothing fetched: it
opens from disk with no network), every figure as JSON, and the script of `smarthand.report.assets`. The
page is deterministic: the same directory gives the same bytes.
"""

from __future__ import annotations

import html
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smarthand._validation import SmarthandError
from smarthand.models.hand_presets import scenario_hand
from smarthand.report import figures as F
from smarthand.report import sections as S
from smarthand.report.animation import (
    DEFAULT_FRAMES,
    HAND_CAMERA,
    MovingShape,
    animation_figure,
    arrow_points,
    frame_indices,
    object_outline,
    palm_outline,
    planar_link_motion,
    spatial_link_motion,
)
from smarthand.report.assets import SCRIPT, STYLE
from smarthand.report.reading import OutputDirectory, read_output_directory

__all__ = [
    "DISPLAY_BUDGET",
    "INSTALL_HINT",
    "Report",
    "build_report",
    "points_per_curve",
    "render_report",
    "require_plotly",
]

#: Most displayed samples over every curve of a report: the paper's study keeps 1001 per curve (6.5 MB); a
#: study of many fingers and controllers keeps fewer, so that its page stays under 10 MB.
DISPLAY_BUDGET = 120_000
#: What the report needs beyond smarthand's own dependencies, and how to get it.
INSTALL_HINT = "the report needs Plotly: pip install 'smarthand[report]'"


@dataclass(frozen=True)
class Report:
    """A built report.

    Attributes
    ----------
    html : str
        The page, self-contained.
    title : str
        Its title.
    figures : tuple of str
        The element ids of its figures, in page order.
    animated : bool
        Whether it holds an animation of the fingers.
    notes : tuple of str
        What the report could not show, and why (a scenario that could not be rebuilt, ...).
    """

    html: str
    title: str
    figures: tuple[str, ...]
    animated: bool
    notes: tuple[str, ...] = ()

    @property
    def size_bytes(self) -> int:
        """Size of the page in UTF-8 [bytes]."""
        return len(self.html.encode("utf-8"))


def require_plotly():
    """The ``plotly`` module, imported; a missing Plotly raises `SmarthandError` with the command to install it.

    Returns
    -------
    module
    """
    try:
        import plotly
        import plotly.offline
    except ImportError:
        raise SmarthandError(INSTALL_HINT) from None
    return plotly


class _Page:
    """The page being built: its sections and figures."""

    def __init__(self) -> None:
        self.sections: list[tuple[str, str, str]] = []  # (id, title, body)
        self.figures: list[tuple[str, str]] = []  # (id, JSON)

    def figure(self, fig_id: str, fig, *, cls: str = "plot") -> str:
        self.figures.append((fig_id, fig.to_json()))
        return f'<div id="{fig_id}" class="{cls}"></div>'

    def section(self, sec_id: str, title: str, body: str) -> None:
        self.sections.append((sec_id, title, body))

    def animation(self, fig_id: str, fig) -> str:
        """An animation figure (`animation_figure`) under its controls: play/pause, time slider, speed."""
        controls = (
            '<div class="controls"><button class="sh-play" type="button">\u25b6 Play</button>'
            '<input class="sh-slider" type="range" min="0" max="0" step="1" value="0" aria-label="time">'
            '<span class="sh-time">t = 0.00 s</span><label>speed <select class="sh-speed">'
            '<option value="1">1x</option><option value="2" selected>2x</option><option value="5">5x</option>'
            '<option value="0.25">0.25x</option></select></label></div>'
        )
        return f'<div class="sh-animation">{controls}{self.figure(fig_id, fig)}</div>'

    def html(self, title: str, subtitle: str, notes: list[str]) -> str:
        """The whole page: Plotly's bundle, the sections, what is not shown, the figures' JSON, the script."""
        plotly = require_plotly()
        nav = "".join(f'<a href="#{sid}">{html.escape(t.split(":")[0])}</a>' for sid, t, _ in self.sections)
        body = "".join(f'<section id="{sid}"><h2>{html.escape(t)}</h2>{b}</section>' for sid, t, b in self.sections)
        if notes:
            items = "".join(f'<li class="note">{html.escape(n)}</li>' for n in notes)
            body += f'<section id="notes"><h2>Not shown</h2><ul>{items}</ul></section>'
        data = "".join(
            f'<script type="application/json" id="{fid}-json">{_script_safe(text)}</script>'
            for fid, text in self.figures
        )
        ids = [fid for fid, _ in self.figures]
        return (
            '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{html.escape(title)}</title><style>{STYLE}</style>"
            f"<script>{plotly.offline.get_plotlyjs()}</script></head><body>"
            f"<header><h1>{html.escape(title)}</h1><p>{html.escape(subtitle)}</p></header>"
            f"<nav>{nav}</nav><main>{body}</main>"
            f'<script type="application/json" id="sh-figure-list">{json.dumps(ids)}</script>{data}'
            f"<script>{SCRIPT}</script></body></html>\n"
        )


def _animation(page: _Page, output: OutputDirectory, frames: int) -> tuple[str, str | None]:
    """The animation section's body and None, or a note and why it is missing.

    The paper's planar fingers are drawn in their plane with the object; a hand's fingers in one 3-D scene per
    panel, in the hand frame, with the palm through their mounts (`palm_outline`).
    """
    sc = output.scenario
    if sc is None:
        return "", f"no animation: the scenario could not be rebuilt from the record ({output.scenario_problem})"
    hand = sc.hand
    panels: dict[str, list] = {}
    for run in output.runs.values():
        setup = sc.fingers.get(run.finger)
        if setup is None:
            return "", f"no animation: run {run.key!r} names finger {run.finger!r}, which the scenario lacks"
        idx = frame_indices(run.t.shape[0], frames)
        if hand is not None:
            motion = spatial_link_motion(hand, run.finger, run.t[idx], run.q_des[idx], run.q[idx])
        else:
            motion = planar_link_motion(setup.finger, run.t[idx], run.q_des[idx], run.q[idx])
        panels.setdefault(F.CONTROLLER_LABELS.get(run.controller, run.controller), []).append(motion)
    try:
        if hand is not None:
            fig = animation_figure(panels, outlines=[palm_outline(hand)], camera=HAND_CAMERA, height=520)
        else:
            fig = animation_figure(panels, obstacles=[F.object_shape(sc)])
    except SmarthandError as exc:
        return "", f"no animation: {exc}"
    if hand is not None:
        what = (
            f"the {len(hand.fingers)} fingers of hand {hand.name!r} in 3-D, in the hand frame (x along the "
            "fingers, z out of the palm); drag to turn a scene. Grey: the palm through the fingers' mounts; lines: "
            "the fingertip paths."
        )
    else:
        what = "the planar fingers. Lines: the fingertip paths; square: the object."
    body = (
        '<p class="lead">Each finger follows the recorded joint angles (forward kinematics of the CSVs; nothing '
        "simulated). Left: the desired motion; then each controller's actual motion, its desired motion dotted "
        f"behind. Shown: {html.escape(what)}</p>" + page.animation("fig-animation", fig)
    )
    return body, None


def points_per_curve(runs, max_points: int = F.MAX_POINTS, budget: int = DISPLAY_BUDGET) -> int:
    """How many samples each displayed curve keeps, so that all of them together stay within `budget`.

    Parameters
    ----------
    runs : sequence of RunSeries
    max_points : int
        Most samples per curve.
    budget : int
        Most samples over every curve of the report (each run's angles, errors and torques, and the
        comparison); at least 201 per curve are kept whatever the count.

    Returns
    -------
    int
    """
    curves = sum(4 * r.n_joints for r in runs)  # desired, actual, error, torque of each joint
    curves += sum(r.n_joints for r in runs) + len({r.finger for r in runs})  # the comparison, the workspace
    return int(min(max_points, max(201, budget // max(curves, 1))))


def _reproduce(page: _Page, output: OutputDirectory, *, max_points: int, frames: int) -> list[str]:
    notes = []
    runs = list(output.runs.values())
    max_points = points_per_curve(runs, max_points)
    glance = S.headline_html(output) + page.figure("fig-comparison", F.comparison_figure(runs, max_points=max_points))
    page.section("glance", "At a glance: each controller against the desired joint angles", glance)
    body, note = _animation(page, output, frames)
    if note is None:
        page.section("animation", "The fingers in motion: desired and actual", body)
    else:
        notes.append(note)
    cells = []
    for i, run in enumerate(runs):
        label = F.CONTROLLER_LABELS.get(run.controller, run.controller)
        cells.append(
            f"<div><h3>{html.escape(label)}, {html.escape(run.finger)}</h3>"
            + page.figure(f"fig-run-{i}", F.tracking_figure(run, max_points=max_points))
            + "</div>"
        )
    page.section("runs", "Runs: angles, errors and torques", '<div class="grid">' + "".join(cells) + "</div>")
    page.section("metrics", "Metrics", S.metrics_html(output.record))
    page.section("checks", "Checks", S.checks_html(output.record))
    if output.scenario is not None and output.scenario.hand is not None:
        notes.append(
            "no workspace figure: it is the paper's planar figure 4; a hand's fingertip paths are drawn in 3-D in "
            "the animation"
        )
    elif output.scenario is not None:
        fig = F.workspace_figure(output.scenario, runs, max_points=max_points)
        page.section(
            "workspace",
            "Workspace, object and fingertip paths",
            '<p class="lead">The joint-limited workspace of each fingertip (the paper\'s figure 4), the desired '
            "fingertip paths (dashed) and each run's actual path.</p>" + page.figure("fig-workspace", fig),
        )
    return notes


def _grasp_animation(page: _Page, output: OutputDirectory, frames: int) -> tuple[str, str | None]:
    """A grasp's animation: the planar fingers, the object moving with its recorded centre, the contact forces.

    The object's centre and the net force are recorded in the world frame; the fingers' plane is the hand frame
    of `scenario_hand` (world <- hand: its rotation, the palm at the origin), so both are rotated into it.
    """
    sc, series, record = output.scenario, output.grasp, output.record
    if sc is None:
        return "", f"no animation: the scenario could not be rebuilt from the record ({output.scenario_problem})"
    if sc.hand is not None:
        return "", "no animation: a hand's grasp is not drawn yet (only the paper's planar fingers)"
    missing = [f for f in series.fingers if f not in sc.fingers]
    if missing:
        return "", f"no animation: the grasp names finger {missing[0]!r}, which the scenario lacks"
    idx = frame_indices(series.t.shape[0], frames)
    t = series.t[idx]
    motions = [
        planar_link_motion(sc.fingers[f].finger, t, series.q_des[i][idx], series.q[i][idx])
        for i, f in enumerate(series.fingers)
    ]
    R = scenario_hand(sc).rotation  # world <- hand; row vectors: p_hand = p_world @ R
    centre = (series.object_position[idx] @ R)[:, :2]
    net = (series.net_force[idx] @ R)[:, :2]
    args = record.get("arguments") or {}
    obj = record.get("object") if isinstance(record.get("object"), dict) else {}
    size = obj.get("size_m")
    shape = str(obj.get("shape") or args.get("object") or "square")
    size = float(size[0]) if isinstance(size, list) and size else float(args.get("size") or sc.object_side)
    obj = MovingShape("object", t, centre[:, None, :] + object_outline(shape, size)[None], color="#1f77b4", fill=True)
    # the normal forces press on the pads along the pinch axis (x), toward the object; drawn so that the largest
    # is as long as the object, and the net contact force so that the weight is
    peak = float(series.normal_force.max())
    scale = size / peak if peak > 0 else 0.0
    tips = np.stack([m.actual[:, -1, :] for m in motions], axis=1)  # (T, f, 2)
    inward = np.sign(centre[:, None, 0] - tips[..., 0])
    normal = np.zeros_like(tips)
    normal[..., 0] = inward * scale * series.normal_force[:, idx].T
    weight = float(record.get("weight_N") or 0.0)
    net_scale = size / weight if weight > 0 else scale
    arrows = [
        MovingShape("normal forces", t, arrow_points(tips, normal), color="#d62728", width=2.5),
        MovingShape(
            "net contact force", t, arrow_points(centre[:, None] + net_scale * net[:, None], net_scale * net[:, None]),
            color="#111111", width=2.5,
        ),
    ]  # fmt: skip
    controller = str(record.get("controller", ""))
    label = f"actual: {F.CONTROLLER_LABELS.get(controller, controller)} approach, then the contact law"
    try:
        fig = animation_figure(
            {label: motions},
            desired_title="approach reference",
            bodies={"approach reference": [obj], label: [obj, *arrows]},
            height=560,
        )
    except SmarthandError as exc:
        return "", f"no animation: {exc}"
    mm = 1e3 * scale
    body = (
        '<p class="lead">The fingers follow the recorded joint angles (forward kinematics of grasp.csv; nothing '
        "simulated), the object its recorded centre (its rotation is not recorded: drawn upright). Left: the "
        "approach reference; right: the actual motion, its reference dotted behind. Red arrows: the normal forces "
        f"on the object at the fingertips, along the pinch axis ({mm:.3g} mm per N); black: the net contact force "
        f"on the object at its centre ({1e3 * net_scale:.3g} mm per N: the weight as long as the object). "
        "It appears when the support is removed and balances the weight while the object is held.</p>"
        + page.animation("fig-animation", fig)
    )
    return body, None


def _grasp(page: _Page, output: OutputDirectory, *, max_points: int, frames: int) -> list[str]:
    notes = []
    record, series = output.record, output.grasp
    switches = {
        f: [(float(s["t_s"]), str(s["phase"])) for s in sw if isinstance(s, dict)]
        for f, sw in (record.get("switches") or {}).items()
    }
    fig = F.grasp_figure(
        series,
        release_time=float(record.get("release_time_s", 0.0)),
        switches=switches,
        weight=record.get("weight_N"),
        max_points=max_points,
    )
    lead = (
        '<p class="lead">Shaded: the approach, until the first finger touches; dashed green: each finger\'s switch '
        "to contact; solid grey: the support removed. From grasp.csv, every control period (thinned for display).</p>"
    )
    page.section(
        "glance", "At a glance: the grasp", S.grasp_headline_html(record) + lead + page.figure("fig-grasp", fig)
    )
    body, note = _grasp_animation(page, output, frames)
    if note is None:
        page.section("animation", "The fingers, the object and the contact forces in motion", body)
    else:
        notes.append(note)
    page.section("metrics", "Metrics", S.grasp_metrics_html(record))
    page.section("checks", "The grasp and its plant", S.grasp_plant_html(record))
    return notes


def _axis(arguments: dict, flag: str, results: dict) -> tuple[str, list[float]]:
    name = str(arguments.get(flag, "")).partition("=")[0].strip()
    values = results.get(name)
    if values is None:
        return name, []
    return name, list(dict.fromkeys(float(v) for v in values))


def _study(page: _Page, output: OutputDirectory) -> list[str]:
    notes = ["no animation: a study records no time series (only its worst runs, as PNG figures)"]
    record = output.record
    if output.kind == "robustness":
        lead = (
            f'<p class="lead">Monte Carlo over perturbed plants: {record.get("n_simulations", "?")} runs, '
            f"{record.get('failed_simulations', '?')} failed.</p>"
        )
        page.section("glance", "At a glance: the summary", lead + S.summary_html(output.summary))
        if {"controller", "finger", "rms_error_rad", "overshoot_pct"} <= set(output.results):
            page.section(
                "spread",
                "Spread over the perturbed plants",
                page.figure("fig-robustness", F.robustness_figure(output.results)),
            )
        else:
            notes.append("no spread figure: the per-run results could not be read (results.parquet needs pyarrow)")
    else:
        page.section("glance", "At a glance: the best point of each finger", S.summary_html(output.summary))
        args = record.get("arguments") or {}
        x, y = _axis(args, "x", output.results), _axis(args, "y", output.results)
        cells = []
        for i, (finger, cost) in enumerate((record.get("cost_grids") or {}).items()):
            shape = np.shape(cost)
            if len(shape) != 2 or shape != (len(y[1]), len(x[1])):
                notes.append(f"no heat map of {finger}: its cost grid {shape} does not match the results' axes")
                continue
            title = f"{args.get('controller', '')}, {finger}: integral of the squared tracking error"
            cells.append(page.figure(f"fig-sweep-{i}", F.sweep_figure(cost, x, y, title=title)))
        if cells:
            page.section("sweep", "The sweep's grid", '<div class="grid">' + "".join(cells) + "</div>")
    return notes


def render_report(
    output: OutputDirectory,
    *,
    max_points: int = F.MAX_POINTS,
    frames: int = DEFAULT_FRAMES,
    name: str | None = None,
) -> Report:
    """The report of what `output` holds: figures, tables, checks, scenario, provenance, animation.

    Parameters
    ----------
    output : OutputDirectory
        What an output directory holds (`read_output_directory`).
    max_points : int
        Largest number of displayed samples per curve (fewer when many curves share `DISPLAY_BUDGET`; the
        CSVs keep every sample).
    frames : int
        Largest number of frames of the animation.
    name : str, optional
        The directory's name in the title; default ``output.name`` (a command building the report in its
        temporary directory passes the final name).

    Returns
    -------
    Report

    Raises
    ------
    SmarthandError
        If Plotly is not installed (with the command that installs it).
    """
    plotly = require_plotly()
    page = _Page()
    if output.kind == "reproduce":
        notes = _reproduce(page, output, max_points=max_points, frames=frames)
    elif output.kind == "grasp":
        notes = _grasp(page, output, max_points=max_points, frames=frames)
    else:
        notes = _study(page, output)
    hand = None if output.scenario is None else output.scenario.hand
    page.section("scenario", "Scenario", S.scenario_html(output.record, hand=hand))
    page.section(
        "provenance", "Provenance", S.provenance_html(output.record, report_versions={"Plotly": plotly.__version__})
    )
    what = {
        "reproduce": "the paper's study (smarthand reproduce)",
        "robustness": "a robustness study",
        "sweep": "a gain sweep",
        "grasp": "a grasp in MuJoCo (smarthand grasp)",
    }[output.kind]
    title = f"smarthand report: {output.name if name is None else name}"
    sim = (output.record.get("scenario") or {}).get("simulation", {})
    sub = [what, f"smarthand {output.record.get('smarthand_version', '?')}"]
    if output.runs:
        sub.append(f"{len(output.runs)} runs")
    if output.grasp is not None:
        mujoco = output.record.get("mujoco") or {}
        sub.append(f"{output.grasp.t[0]:g}-{output.grasp.t[-1]:g} s")
        sub.append(f"MuJoCo {mujoco.get('integrator', '?')} step {mujoco.get('dt', '?')} s")
    elif "t0" in sim and "tf" in sim:
        sub.append(f"horizon {sim['t0']:g}-{sim['tf']:g} s")
    engine = (output.record.get("checks") or {}).get("engine")
    if isinstance(engine, dict):
        sub.append(
            f"engine {engine.get('name', '?')} {engine.get('integrator', '')} step {engine.get('step_s', '?')} s"
        )
    ids = [fid for fid, _ in page.figures]
    doc = page.html(title, " · ".join(sub), notes)
    return Report(html=doc, title=title, figures=tuple(ids), animated="fig-animation" in ids, notes=tuple(notes))


def _script_safe(text: str) -> str:
    """JSON inside a ``<script>`` element: ``</`` cannot end it early."""
    return text.replace("</", "<\\/")


def build_report(directory: str | Path, *, max_points: int = F.MAX_POINTS, frames: int = DEFAULT_FRAMES) -> Report:
    """Read an output directory and build its report (`read_output_directory`, then `render_report`).

    Nothing is simulated and nothing is written: the caller writes ``Report.html`` (the command line writes
    it atomically, as ``DIR/report.html``).

    Parameters
    ----------
    directory : str or Path
        An output directory of ``smarthand reproduce``, ``smarthand study`` or ``smarthand grasp``.
    max_points : int
        Largest number of displayed samples per curve.
    frames : int
        Largest number of frames of the animation.

    Returns
    -------
    Report

    Raises
    ------
    ReportInputError
        If `directory` is not an output directory, or lacks a file its record lists.
    SmarthandError
        If Plotly is not installed.

    Examples
    --------
    >>> from smarthand.report import build_report
    >>> report = build_report("smarthand-out")  # doctest: +SKIP
    >>> report.animated, report.size_bytes < 10e6  # doctest: +SKIP
    (True, True)
    """
    require_plotly()  # before reading: a missing Plotly is the first thing to say
    return render_report(read_output_directory(directory), max_points=max_points, frames=frames)
