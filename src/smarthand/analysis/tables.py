"""Tidy tables of closed-loop runs: the `Table`, the metric columns of a batch, and summaries over runs.

A tidy table has one row per observation (a run's joint) and one column per
variable; the studies (`smarthand.analysis.robustness`, `smarthand.analysis.sweep`)
return their results as one, and the CLI writes it as CSV or Parquet.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.simulation.compiled import BatchResult
from smarthand.simulation.metrics import METRIC_NAMES

__all__ = ["SUMMARY_METRICS", "Summary", "SummaryColumn", "Table", "metric_columns", "summarize", "worst_joint"]

#: Metrics summarized and plotted (the worst joint of each run).
SUMMARY_METRICS = ("overshoot_pct", "settling_time_s", "rms_error_rad", "final_error_rad", "peak_torque_Nm")


@dataclass(frozen=True)
class Table:
    """A tidy table: named columns of equal length.

    Attributes
    ----------
    columns : dict of str to ndarray
        Column name to values (numbers, booleans or strings).
    """

    columns: dict[str, NDArray]

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def __getitem__(self, name: str) -> NDArray:
        return self.columns[name]

    def where(self, rows: NDArray) -> Table:
        """The rows where a mask holds, or the rows of an index array.

        Parameters
        ----------
        rows : ndarray of bool, shape (len(self),), or ndarray of int
            A boolean mask over the rows, or row indices (in the order wanted).

        Returns
        -------
        Table
        """
        return Table({k: v[rows] for k, v in self.columns.items()})

    @staticmethod
    def concat(tables: Sequence[Table]) -> Table:
        """The rows of `tables`, one after the other.

        Parameters
        ----------
        tables : sequence of Table
            At least one; each with the columns of the first.

        Returns
        -------
        Table
        """
        return Table({k: np.concatenate([t.columns[k] for t in tables]) for k in tables[0].columns})


def _plain(value):
    return value.item() if isinstance(value, np.generic) else value


@dataclass(frozen=True, eq=False)
class SummaryColumn:
    """One column of a `Summary`, labelled by the group of each row.

    Array access stays: ``np.asarray(c)``, ``c[i]`` and iteration are those of `values`. By group,
    ``c[2.0, "pid", "index"]`` (the values of the summary's `by` columns, in order; a single value when
    it has one) is that group's entry; `as_dict` maps every group to its entry.

    Attributes
    ----------
    name : str
        The column, e.g. ``"rms_error_rad_median"``.
    by : tuple of str
        The columns that define a group.
    groups : tuple of tuple
        Each row's group: its values of `by`.
    values : ndarray, shape (groups,)
    """

    name: str
    by: tuple[str, ...]
    groups: tuple[tuple, ...]
    values: NDArray

    def __array__(self, dtype=None, copy=None) -> NDArray:
        if copy:
            return np.array(self.values, dtype=dtype)
        return np.asarray(self.values, dtype=dtype)

    def __len__(self) -> int:
        return len(self.values)

    def __iter__(self):
        return iter(self.values)

    def __getitem__(self, index):
        if isinstance(index, (str, tuple)):
            group = index if isinstance(index, tuple) else (index,)
            for g, v in zip(self.groups, self.values):
                if g == group:
                    return v
            raise SmarthandError(
                f"`group` {group!r} is not a group of the summary (by {list(self.by)}); groups: {list(self.groups)}"
            )
        return self.values[index]

    def as_dict(self) -> dict[tuple, object]:
        """``group -> value`` for every row (a group is the tuple of its values of `by`)."""
        return dict(zip(self.groups, self.values))

    def __repr__(self) -> str:
        labels = [", ".join(f"{c}={v}" for c, v in zip(self.by, g)) for g in self.groups]
        width = max([0, *map(len, labels)])
        cells = [f"{v:.4g}" if isinstance(v, (float, np.floating)) else str(v) for v in self.values]
        return "\n".join([f"{self.name}:", *(f"  {lab:<{width}}  {c}" for lab, c in zip(labels, cells))])


@dataclass(frozen=True)
class Summary(Table):
    """A `Table` of statistics, one row per group; its statistic columns are labelled by group.

    ``summary[c]`` is a plain array for a column of `by` (the labels themselves) and a `SummaryColumn`
    for every other column.

    Attributes
    ----------
    columns : dict of str to ndarray
    by : tuple of str
        The columns that define a group, the first of `columns`.
    """

    by: tuple[str, ...] = ()

    @property
    def groups(self) -> tuple[tuple, ...]:
        """Each row's group: the tuple of its values of `by`."""
        return tuple(tuple(_plain(v) for v in row) for row in zip(*(self.columns[c] for c in self.by)))

    def __getitem__(self, name: str):
        if name in self.by:
            return self.columns[name]
        return SummaryColumn(name=name, by=self.by, groups=self.groups, values=self.columns[name])


def metric_columns(batch: BatchResult, runs: slice, n_joints: int) -> dict[str, NDArray]:
    """The tidy columns of some runs of a batch, one row per run and joint (the joint varying fastest).

    Parameters
    ----------
    batch : BatchResult
        Summary metrics of the runs (`smarthand.simulation.simulate_batch`, or `merge_batches`).
    runs : slice
        The runs to take, all of one finger.
    n_joints : int
        Joints of that finger.

    Returns
    -------
    dict of str to ndarray
        The metrics of `METRIC_NAMES` (NaN for a failed run), ``success``, ``message`` and ``joint`` (from 1).
    """
    values = batch.values[runs]
    cols = {name: values[:, k, :n_joints].reshape(-1) for k, name in enumerate(METRIC_NAMES)}
    cols["success"] = np.repeat(batch.success[runs], n_joints)
    cols["message"] = np.repeat(np.array(batch.messages[runs], dtype=object), n_joints)
    cols["joint"] = np.tile(np.arange(1, n_joints + 1), values.shape[0])
    return cols


def worst_joint(table: Table, metric: str) -> tuple[NDArray, NDArray[np.bool_]]:
    """Per run of `table` (in order of ``run``): the worst joint's `metric` and whether the run succeeded.

    The worst is the largest value over the run's joints (of the magnitude, for the signed
    ``final_error_rad``).

    Parameters
    ----------
    table : Table
        Rows of one controller, finger and duration, with columns ``run``, ``joint``, ``success`` and `metric`.
    metric : str
        A column of `table`, one of `METRIC_NAMES`.

    Returns
    -------
    worst : ndarray, shape (runs,)
        The worst joint's value per run.
    success : ndarray of bool, shape (runs,)
        Whether the run reached tf.
    """
    order = np.lexsort((table["joint"], table["run"]))
    runs = table["run"][order]
    starts = np.flatnonzero(np.r_[True, runs[1:] != runs[:-1]])
    values = np.asarray(table[metric], dtype=float)[order]
    values = np.abs(values) if metric == "final_error_rad" else values
    ok = np.logical_and.reduceat(np.asarray(table["success"], dtype=bool)[order], starts)
    return np.maximum.reduceat(values, starts), ok


def summarize(table: Table, by: Sequence[str] = ("duration_s", "controller", "finger")) -> Summary:
    """Per group, over runs: the worst joint's metric (`worst_joint`) as median, 95th percentile and max.

    Also ``runs``, ``failed`` (runs that did not reach tf, left out of every statistic) and
    ``not_settled`` (successful runs whose error never settled within the 2 % band: left out of
    the settling-time statistics, which are then those of the runs that settled).

    Parameters
    ----------
    table : Table
        A study's table (`RobustnessResult.table`): columns `by`, ``run``, ``joint``, ``success`` and the
        `SUMMARY_METRICS`.
    by : sequence of str
        The columns that define a group, in the order of the output's first columns.

    Returns
    -------
    Summary
        One row per group, in order of first appearance: `by`, ``runs``, ``failed``, ``not_settled`` and
        ``<metric>_median``, ``<metric>_p95``, ``<metric>_max`` per summary metric; each of these columns
        labelled by group (``summary["rms_error_rad_median"][1.0, "pid", "thumb"]``).
    """
    keys = list(zip(*(table[c] for c in by)))
    groups: dict[tuple, list[int]] = {}
    for i, key in enumerate(keys):
        groups.setdefault(key, []).append(i)
    out: dict[str, list] = {c: [] for c in (*by, "runs", "failed", "not_settled")}
    for m in SUMMARY_METRICS:
        for stat in ("median", "p95", "max"):
            out[f"{m}_{stat}"] = []
    for key, idx in groups.items():
        group = table.where(np.array(idx))
        for c, v in zip(by, key):
            out[c].append(v)
        for m in SUMMARY_METRICS:
            worst, ok = worst_joint(group, m)
            worst = worst[ok]
            if m == "settling_time_s":
                out["not_settled"].append(int(np.sum(~np.isfinite(worst))))
                worst = worst[np.isfinite(worst)]
            stats = (np.median(worst), np.percentile(worst, 95), np.max(worst)) if len(worst) else (np.nan,) * 3
            for stat, v in zip(("median", "p95", "max"), stats):
                out[f"{m}_{stat}"].append(float(v))
        out["runs"].append(len(ok))
        out["failed"].append(int(np.sum(~ok)))
    columns = {k: np.array(v, dtype=object if k in ("controller", "finger") else None) for k, v in out.items()}
    return Summary(columns, by=tuple(by))
