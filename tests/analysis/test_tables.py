"""Tidy tables and their summaries: the worst joint per run and its statistics, computed again from the rows."""

import numpy as np
import pytest

from smarthand import SmarthandError
from smarthand.analysis.tables import (
    SUMMARY_METRICS,
    Summary,
    SummaryColumn,
    Table,
    metric_columns,
    summarize,
    worst_joint,
)
from smarthand.simulation import BatchRun, simulate_batch
from smarthand.simulation.metrics import METRIC_NAMES


def test_table_helpers():
    t = Table({"a": np.arange(3), "b": np.array(["x", "y", "z"], dtype=object)})
    assert len(t) == 3 and list(t.where(t["a"] > 0)["b"]) == ["y", "z"]
    assert list(t.where(np.array([2, 0]))["a"]) == [2, 0]  # rows by index, in the order given
    assert len(Table.concat([t, t])) == 6 and list(Table.concat([t, t])["a"]) == [0, 1, 2, 0, 1, 2]
    assert len(Table({})) == 0


def test_summary_is_the_worst_joint_statistics(study):
    s = summarize(study.table)
    assert len(s) == 2 * 2 * 2
    t = study.table
    sel = t.where((t["duration_s"] == 2.0) & (t["controller"] == "pid") & (t["finger"] == "index"))
    worst = np.array([sel["rms_error_rad"][sel["run"] == r].max() for r in range(4)])
    i = next(
        i for i in range(len(s)) if (s["duration_s"][i], s["controller"][i], s["finger"][i]) == (2.0, "pid", "index")
    )
    assert s["rms_error_rad_median"][i] == pytest.approx(np.median(worst), rel=1e-15)
    assert s["rms_error_rad_max"][i] == worst.max() and s["runs"][i] == 4 and s["failed"][i] == 0
    # the signed final error is summarized by magnitude
    final = np.array([np.abs(sel["final_error_rad"][sel["run"] == r]).max() for r in range(4)])
    assert s["final_error_rad_max"][i] == final.max() and s["final_error_rad_median"][i] == np.median(final)
    assert s["not_settled"][i] == np.sum(
        ~np.isfinite([sel["settling_time_s"][sel["run"] == r].max() for r in range(4)])
    )
    assert {f"{m}_{stat}" for m in SUMMARY_METRICS for stat in ("median", "p95", "max")} <= set(s.columns)


def test_a_summary_column_is_labelled_by_its_group(study):
    s = summarize(study.table)
    median = s["rms_error_rad_median"]
    assert isinstance(s, Summary) and isinstance(median, SummaryColumn)
    assert s.by == ("duration_s", "controller", "finger")
    assert median.groups == s.groups and len(set(s.groups)) == len(s) == 8 and (2.0, "pid", "index") in s.groups
    i = s.groups.index((2.0, "pid", "index"))
    # by group, by position, as an array, as a mapping: the same entry
    assert median[2.0, "pid", "index"] == median[i] == np.asarray(median)[i] == median.as_dict()[(2.0, "pid", "index")]
    assert list(median) == list(s.columns["rms_error_rad_median"])
    assert s["runs"][0.5, "lqr_inf", "thumb"] == 4
    assert list(s["controller"]) == [g[1] for g in s.groups]  # the labels themselves stay plain arrays
    assert "duration_s=2.0, controller=pid, finger=index" in repr(median)
    with pytest.raises(SmarthandError, match=r"`group` \(1\.0, 'pid', 'index'\) is not a group of the summary"):
        median[1.0, "pid", "index"]
    by_finger = summarize(study.table, by=("finger",))["overshoot_pct_max"]
    assert by_finger["thumb"] == by_finger.as_dict()[("thumb",)]


def test_worst_joint_and_summary_leave_failed_runs_out():
    # two runs of two joints of one finger, rows shuffled; run 1 failed
    t = Table(
        {
            "finger": np.array(["thumb"] * 4, dtype=object),
            "run": np.array([1, 0, 0, 1]),
            "joint": np.array([2, 2, 1, 1]),
            "success": np.array([False, True, True, False]),
            **{m: np.array([np.nan, 1.0, 2.0, np.nan]) for m in SUMMARY_METRICS},
        }
    )
    t.columns["final_error_rad"] = np.array([np.nan, -0.3, 0.1, np.nan])
    worst, ok = worst_joint(t, "final_error_rad")
    assert worst[0] == 0.3 and np.isnan(worst[1]) and list(ok) == [True, False]
    s = summarize(t, by=("finger",))
    assert list(s["finger"]) == ["thumb"] and s["runs"][0] == 2 and s["failed"][0] == 1
    assert s["overshoot_pct_max"][0] == 2.0 and s["final_error_rad_median"][0] == 0.3


def test_metric_columns_are_the_batch_metrics_one_row_per_run_and_joint(short_paper):
    batch = simulate_batch([BatchRun(short_paper, "index", c) for c in ("pid", "lqr_inf", "pd")], dt=2e-3)
    cols = metric_columns(batch, slice(1, 3), 3)
    assert list(cols["joint"]) == [1, 2, 3, 1, 2, 3]
    for k, name in enumerate(METRIC_NAMES):
        np.testing.assert_array_equal(cols[name], batch.values[1:3, k, :3].reshape(-1))
    assert cols["success"].all() and list(cols["message"]) == ["ok"] * 6
