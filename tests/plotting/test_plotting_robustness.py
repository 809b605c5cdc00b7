"""Figures of robustness studies (`smarthand.plotting.robustness`): their layout and the data they draw.

Oracles: small synthetic tables and sweeps whose values are known, the worst joint of each run computed
here from the table's rows, and tiny closed-loop runs for the time series.
"""

import re

import numpy as np
import pytest
from matplotlib.collections import QuadMesh
from matplotlib.figure import Figure

from smarthand.analysis.sweep import SweepResult
from smarthand.analysis.tables import SUMMARY_METRICS, Table
from smarthand.models import scenario_from_dict
from smarthand.plotting.robustness import plot_boxes, plot_heatmap, plot_worst_runs
from smarthand.simulation import simulate_scenario

JOINTS = {"thumb": 2, "index": 3}
CONTROLLERS = ["pid", "lqr"]
RUNS = 5


@pytest.fixture(scope="module")
def table():
    """A study's tidy table: 2 durations x 2 controllers x 2 fingers x 5 runs, one row per joint."""
    rng = np.random.default_rng(3)
    cols: dict[str, list] = {k: [] for k in ("duration_s", "controller", "finger", "run", "joint", "success")}
    cols.update({m: [] for m in SUMMARY_METRICS})
    for duration in (1.0, 0.5):
        for ctrl in CONTROLLERS:
            for finger, n in JOINTS.items():
                for run in range(RUNS):
                    for joint in range(n):
                        cols["duration_s"].append(duration)
                        cols["controller"].append(ctrl)
                        cols["finger"].append(finger)
                        cols["run"].append(run)
                        cols["joint"].append(joint)
                        cols["success"].append(not (run == 1 and ctrl == "lqr"))  # one failed run per finger
                        cols["overshoot_pct"].append(rng.uniform(0, 40))
                        unsettled = run == 3 and joint == 0
                        cols["settling_time_s"].append(np.inf if unsettled else rng.uniform(0.1, 1.0))
                        cols["rms_error_rad"].append(10.0 ** rng.uniform(-6, -1))  # five decades: log axis
                        cols["final_error_rad"].append(rng.uniform(-1e-3, 1e-3))  # signed: its magnitude counts
                        cols["peak_torque_Nm"].append(rng.uniform(0.1, 0.5))
    return Table({k: np.array(v, dtype=object if k in ("controller", "finger") else None) for k, v in cols.items()})


def _worst(table, duration, ctrl, finger, metric):
    """Per run that succeeded: the largest value (magnitude for the final error) over its joints, if finite."""
    keep = []
    for run in range(RUNS):
        rows = (
            (table["duration_s"] == duration)
            & (table["controller"] == ctrl)
            & (table["finger"] == finger)
            & (table["run"] == run)
        )
        v = np.asarray(table[metric][rows], dtype=float)
        v = np.abs(v) if metric == "final_error_rad" else v
        if table["success"][rows].all() and np.isfinite(v.max()):
            keep.append(v.max())
    return np.array(keep)


def _horizontal_levels(ax, position):
    """The y of every horizontal segment drawn around box `position` (caps and median)."""
    levels = []
    for line in ax.get_lines():
        x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        if len(x) == 2 and y[0] == y[1] and abs(x.mean() - position) < 0.3:
            levels.append(float(y[0]))
    return np.array(levels)


def _drawn_values(ax, position):
    """The y of every point drawn around box `position`."""
    values = []
    for line in ax.get_lines():
        x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        if len(x) and np.all(np.abs(x - position) < 0.3):
            values.extend(y)
    return np.array(values)


def test_box_plots_one_row_per_finger_one_column_per_metric(table):
    fig = plot_boxes(table, duration=1.0)
    assert isinstance(fig, Figure) and len(fig.axes) == len(JOINTS) * len(SUMMARY_METRICS)
    assert fig._suptitle.get_text() == "Robustness, motion of 1 s (worst joint of each run)"
    axes = np.array(fig.axes).reshape(len(JOINTS), len(SUMMARY_METRICS))
    for r, finger in enumerate(JOINTS):
        for c, metric in enumerate(SUMMARY_METRICS):
            ax = axes[r, c]
            title = ax.get_title()
            assert title.startswith(f"{finger}: ") and re.search(r"\[(%|s|rad|N m)\]$", title), title
            assert [t.get_text() for t in ax.get_xticklabels()] == CONTROLLERS
            for k, ctrl in enumerate(CONTROLLERS):
                data = _worst(table, 1.0, ctrl, finger, metric)
                assert len(data) == RUNS - (ctrl == "lqr") - (metric == "settling_time_s")  # failed, unsettled
                levels = _horizontal_levels(ax, k + 1)
                assert np.isclose(levels, np.median(data), rtol=1e-12, atol=0).any(), (finger, metric, ctrl)
                drawn = _drawn_values(ax, k + 1)  # whiskers, caps and outliers reach the extremes of the data
                assert drawn.min() == pytest.approx(data.min(), rel=1e-12)
                assert drawn.max() == pytest.approx(data.max(), rel=1e-12)
            assert ax.get_yscale() == ("log" if metric == "rms_error_rad" else "linear")


def test_box_plots_keep_to_their_duration(table):
    half = plot_boxes(table, duration=0.5, title="half")
    assert half._suptitle.get_text() == "half"
    ax = half.axes[0]  # thumb, overshoot
    data = _worst(table, 0.5, "pid", "thumb", "overshoot_pct")
    assert np.isclose(_horizontal_levels(ax, 1), np.median(data), rtol=1e-12, atol=0).any()
    assert not np.isclose(
        _horizontal_levels(ax, 1), np.median(_worst(table, 1.0, "pid", "thumb", "overshoot_pct"))
    ).any()


def _sweep(cost):
    xv, yv = np.array([10.0, 100.0, 1000.0]), np.array([5.0, 20.0])
    return SweepResult(
        table=Table({}), x=("kp", xv), y=("kd", yv), cost={"thumb": cost}, controller="pid", elapsed_s=0.0
    )


def test_heatmap_draws_the_cost_grid_marks_the_best_point_and_the_failures():
    cost = np.array([[3e-4, 2e-5, np.nan], [1e-3, 4e-6, 5e-5]])  # (len(y), len(x)); one diverged run
    fig = plot_heatmap(_sweep(cost), "thumb")
    assert isinstance(fig, Figure) and len(fig.axes) == 2  # the map and its colour bar
    ax, bar = fig.axes
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("kp", "kd")
    assert bar.get_ylabel() == r"$\sum_j \int e_j^2\,dt$ [rad$^2$ s]"
    (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
    drawn = np.ma.asarray(mesh.get_array()).reshape(cost.shape)
    np.testing.assert_array_equal(drawn.mask, np.isnan(cost))
    np.testing.assert_array_equal(drawn.filled(np.nan), cost)
    assert mesh.norm.vmin == 4e-6 and mesh.norm.vmax == 1e-3  # a logarithmic scale over the finite costs
    assert [t.get_text() for t in ax.get_xticklabels()] == ["10", "100", "1e+03"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["5", "20"]
    (star,) = [line for line in ax.get_lines() if line.get_marker() == "*"]
    assert (star.get_xdata()[0], star.get_ydata()[0]) == (1.5, 1.5)  # cell (x = 100, y = 20)
    (cross,) = [t for t in ax.texts if t.get_text() == "x"]
    assert cross.get_position() == (2.5, 0.5)  # cell (x = 1000, y = 5)
    assert ax.get_title().startswith("pid, thumb: squared tracking error")


@pytest.fixture(scope="module")
def worst_runs():
    scenario = scenario_from_dict({"simulation": {"tf": 0.3, "dt_out": 0.01}})
    return {
        "pid, thumb": simulate_scenario(scenario, "thumb", "pid"),
        "lqr, index": simulate_scenario(scenario, "index", "lqr"),
    }


def test_worst_runs_draw_angles_in_degrees_and_torques(worst_runs):
    fig = plot_worst_runs(worst_runs, title="worst")
    assert isinstance(fig, Figure) and len(fig.axes) == 2 * len(worst_runs)
    assert fig._suptitle.get_text() == "worst"
    axes = np.array(fig.axes).reshape(len(worst_runs), 2)
    for (label, res), (ax_q, ax_t) in zip(worst_runs.items(), axes):
        n = res.q.shape[1]
        assert ax_q.get_ylabel() == "angle [deg]" and ax_t.get_ylabel() == "torque [N m]"
        assert ax_q.get_title().startswith(f"{label}: ") and ax_t.get_title() == f"{label}: actuator torque"
        assert len(ax_q.get_lines()) == 2 * n and len(ax_t.get_lines()) == n
        for j in range(n):
            (q,) = [ln for ln in ax_q.get_lines() if np.array_equal(ln.get_ydata(), np.degrees(res.q[:, j]))]
            (qd,) = [ln for ln in ax_q.get_lines() if np.array_equal(ln.get_ydata(), np.degrees(res.q_des[:, j]))]
            (tau,) = [ln for ln in ax_t.get_lines() if np.array_equal(ln.get_ydata(), res.tau[:, j])]
            for line in (q, qd, tau):
                np.testing.assert_array_equal(line.get_xdata(), res.t)
            assert qd.get_linestyle() == "--" and q.get_color() == qd.get_color() == tau.get_color()
    assert [ax.get_xlabel() for ax in axes[-1]] == ["t [s]", "t [s]"]  # the time axis, on the bottom row
    assert plot_worst_runs(worst_runs)._suptitle is None
