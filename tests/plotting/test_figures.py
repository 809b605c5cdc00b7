"""Figures 4-8 (`smarthand.plotting.figures`): what each figure holds, and that it draws the data it was given.

Oracles: the inputs themselves (a line's data is the result's, in degrees where the figure says degrees), the
workspace boundary of the kinematics stage, and the shoelace area of that boundary for the overlap.
"""

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle

from smarthand.kinematics import workspace_boundary
from smarthand.models import paper_index, paper_thumb, scenario_from_dict
from smarthand.plotting import plot_tracking, plot_workspace, workspace_overlap
from smarthand.simulation import simulate_scenario

FINGERS = {"thumb": paper_thumb(), "index": paper_index()}


@pytest.fixture(scope="module")
def runs():
    """Tiny closed-loop runs (0.3 s) of a two-joint and a three-joint finger."""
    scenario = scenario_from_dict({"simulation": {"tf": 0.3, "dt_out": 0.01}})
    return {name: simulate_scenario(scenario, name, "pid") for name in FINGERS}


def _shoelace(p):
    x, y = np.asarray(p).T
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _lines_with(ax, x, y):
    """The lines of `ax` drawing exactly the points (x, y)."""
    return [
        line
        for line in ax.get_lines()
        if len(line.get_xdata()) == len(x)
        and np.allclose(line.get_xdata(), x, rtol=0, atol=0)
        and np.allclose(line.get_ydata(), y, rtol=0, atol=0)
    ]


# --- workspace_overlap ------------------------------------------------------------------------------------


def test_overlap_of_a_workspace_with_itself_is_its_area():
    thumb = FINGERS["thumb"]
    xs, ys, inside, area = workspace_overlap(thumb, thumb, resolution=400)
    assert xs.shape == ys.shape == (400,) and inside.shape == (400, 400) and inside.dtype == bool
    assert area == pytest.approx(_shoelace(workspace_boundary(thumb)), rel=2e-2)  # to the grid's resolution


def test_overlap_is_symmetric_and_counts_its_cells():
    a, b = FINGERS["thumb"], FINGERS["index"]
    xs, ys, inside, area = workspace_overlap(a, b, resolution=120)
    xs2, ys2, inside2, area2 = workspace_overlap(b, a, resolution=120)
    np.testing.assert_array_equal(inside, inside2)
    assert area == area2 == pytest.approx(inside.sum() * (xs[1] - xs[0]) * (ys[1] - ys[0]), rel=1e-12)
    assert 0 < area < min(_shoelace(workspace_boundary(a)), _shoelace(workspace_boundary(b)))


# --- plot_workspace (figure 4) ------------------------------------------------------------------------------


def test_workspace_figure_draws_each_workspace_the_object_and_the_paths():
    center, side = np.array([0.045, 0.05]), 0.01
    path = np.array([[0.035, 0.06], [0.04, 0.06], [0.0495, 0.06]])
    fig = plot_workspace(FINGERS, object_center=center, object_side=side, paths={"thumb": path})
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    (ax,) = fig.axes
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "y [m]")
    assert ax.get_aspect() == 1.0
    polygons = {p.get_label(): p for p in ax.patches if isinstance(p, Polygon)}
    assert set(polygons) == {"thumb workspace", "index workspace"}
    for name, finger in FINGERS.items():
        boundary = workspace_boundary(finger)
        np.testing.assert_array_equal(polygons[f"{name} workspace"].get_xy()[: len(boundary)], boundary)
        assert _lines_with(ax, [finger.base[0]], [finger.base[1]])  # the base, a triangle
    # the path from start (circle) to end (cross)
    assert _lines_with(ax, path[:, 0], path[:, 1])
    assert _lines_with(ax, [path[0, 0]], [path[0, 1]])[0].get_marker() == "o"
    assert _lines_with(ax, [path[-1, 0]], [path[-1, 1]])[0].get_marker() == "x"
    (obj,) = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_label().startswith("object")]
    np.testing.assert_allclose(obj.get_xy(), center - side / 2, rtol=0, atol=1e-15)
    assert obj.get_width() == obj.get_height() == side and obj.get_label() == "object (10 mm square)"
    # the overlap's legend entry gives its area in cm^2
    area = workspace_overlap(FINGERS["thumb"], FINGERS["index"])[3]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"overlap ({area * 1e4:.2f} cm$^2$)" in labels


def test_workspace_figure_draws_into_a_given_axes():
    outer = Figure()
    ax = outer.add_subplot()
    fig = plot_workspace({"thumb": FINGERS["thumb"]}, ax=ax)
    assert fig is outer and fig.axes == [ax]
    assert [p.get_label() for p in ax.patches] == ["thumb workspace"]  # one finger: no overlap, no object


# --- plot_tracking (figures 5-8) ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(FINGERS))
def test_tracking_figure_draws_errors_and_angles_in_degrees(runs, name):
    res = runs[name]
    n = res.q.shape[1]
    fig = plot_tracking(res)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    ax_e, ax_q = fig.axes
    assert ax_e.get_xlabel() == ax_q.get_xlabel() == "time [s]"
    assert ax_e.get_ylabel().endswith("[deg]") and ax_q.get_ylabel() == "joint angle [deg]"
    assert len(ax_e.get_lines()) == n + 1  # one error per joint and the zero line
    assert len(ax_q.get_lines()) == 2 * n  # desired and actual per joint
    for j in range(n):
        assert _lines_with(ax_e, res.t, np.degrees(res.q_des[:, j] - res.q[:, j]))
        (desired,) = _lines_with(ax_q, res.t, np.degrees(res.q_des[:, j]))
        (actual,) = _lines_with(ax_q, res.t, np.degrees(res.q[:, j]))
        assert desired.get_linestyle() == "--" and actual.get_linestyle() == "-"
        assert desired.get_color() == actual.get_color()
    assert fig._suptitle.get_text() == f"PID controller, {name}"
    assert plot_tracking(res, title="mine")._suptitle.get_text() == "mine"
