"""Reading an output directory of ``smarthand reproduce`` or ``smarthand study`` into an `OutputDirectory`.

What the commands wrote is read as written, never recomputed: the record (``metrics.json`` or
``study.json``), the time series of each run (``runs/*.csv``: ``t, q_des_1..n, q_1..n, dq_1..n, e_1..n,
tau_1..n`` in s, rad, rad/s, rad, N m) and a study's tables (``summary.csv``, ``results.csv``). The scenario
the command ran is rebuilt from the record (`scenario_from_record`, with its hand if it has one) so that the
report can draw the fingers; nothing is simulated.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.models.scenario import Scenario, ScenarioError
from smarthand.models.scenario_files import scenario_from_mapping

__all__ = [
    "KINDS",
    "OutputDirectory",
    "ReportInputError",
    "RunSeries",
    "read_output_directory",
    "read_run_csv",
    "run_file_stem",
    "scenario_from_record",
]

#: What an output directory can hold: the paper's study (``metrics.json``), or a study (``study.json``).
KINDS = ("reproduce", "robustness", "sweep")
#: Quantities of a run's CSV, in their order, with their units.
_SERIES = (("q_des", "rad"), ("q", "rad"), ("dq", "rad/s"), ("e", "rad"), ("tau", "N m"))
#: Largest record read [bytes]: a record is a few kB to a few MB; anything larger is not smarthand's.
_MAX_RECORD_BYTES = 256 * 2**20


class ReportInputError(SmarthandError):
    """The directory given to the report is not an output directory smarthand wrote, or lacks a file."""


@dataclass(frozen=True, eq=False)
class RunSeries:
    """One run's time series, as its CSV holds them.

    Attributes
    ----------
    key : str
        The run's key, ``"controller/finger"`` (``"anfis+lqr/index"``).
    controller, finger : str
        The two parts of `key`.
    t : ndarray, shape (m,)
        Sample times [s].
    q_des, q : ndarray, shape (m, n)
        Desired and actual joint angles [rad].
    dq : ndarray, shape (m, n)
        Actual joint rates [rad/s].
    e : ndarray, shape (m, n)
        Tracking error ``q_des - q`` [rad].
    tau : ndarray, shape (m, n)
        Applied torques [N m].
    """

    key: str
    controller: str
    finger: str
    t: NDArray[np.float64]
    q_des: NDArray[np.float64]
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    e: NDArray[np.float64]
    tau: NDArray[np.float64]

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return int(self.q.shape[1])


@dataclass(frozen=True, eq=False)
class OutputDirectory:
    """What an output directory holds, read as written.

    Attributes
    ----------
    name : str
        The directory's own name (never its path: a report names no place on the machine).
    kind : {"reproduce", "robustness", "sweep"}
        Which command wrote it (see `KINDS`).
    record : dict
        The command's JSON record: ``metrics.json`` (reproduce) or ``study.json`` (studies), provenance
        included.
    runs : mapping of str to RunSeries
        The time series by run key, in the record's order (reproduce; empty for studies).
    scenario : Scenario or None
        The scenario the command ran, rebuilt from the record; None if it could not be (`scenario_problem`).
    scenario_problem : str or None
        Why `scenario` is None.
    summary : list of dict
        Rows of a study's ``summary.csv`` (numbers as float); empty for reproduce.
    results : dict of str to ndarray
        Columns of a study's ``results.csv`` (numeric columns as float arrays, others as arrays of str);
        empty for reproduce, or when the results are in Parquet and pyarrow is missing.
    """

    name: str
    kind: str
    record: dict
    runs: Mapping[str, RunSeries]
    scenario: Scenario | None
    scenario_problem: str | None = None
    summary: list[dict] = field(default_factory=list)
    results: dict[str, np.ndarray] = field(default_factory=dict)


def run_file_stem(key: str) -> str:
    """The file stem of a run's CSV: ``"anfis+lqr/thumb"`` -> ``"anfis_lqr_thumb"`` (as reproduce names it).

    Parameters
    ----------
    key : str
        The run's key, ``"controller/finger"``.
    """
    return key.replace("/", "_").replace("+", "_")


def _read_json(path: Path, directory: Path) -> dict:
    if path.stat().st_size > _MAX_RECORD_BYTES:
        raise ReportInputError(
            f"`directory` {str(directory)!r}: {path.name} must be smarthand's JSON record of at most "
            f"{_MAX_RECORD_BYTES} bytes, got {path.stat().st_size} bytes"
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ReportInputError(
            f"`directory` {str(directory)!r}: {path.name} must be UTF-8 JSON, got a byte it cannot decode at "
            f"{exc.start}"
        ) from None
    except json.JSONDecodeError as exc:
        raise ReportInputError(
            f"`directory` {str(directory)!r}: {path.name} must be JSON, got an error at line {exc.lineno}, "
            f"column {exc.colno}: {exc.msg}"
        ) from None
    if not isinstance(data, dict):
        raise ReportInputError(
            f"`directory` {str(directory)!r}: {path.name} must hold a JSON object, got {type(data).__name__}"
        )
    return data


def read_run_csv(path: Path, key: str) -> RunSeries:
    """Read one run's CSV as ``smarthand reproduce`` writes it.

    Parameters
    ----------
    path : Path
        The CSV: header ``t, q_des_1..n, q_1..n, dq_1..n, e_1..n, tau_1..n``, one row per sample.
    key : str
        The run's key, ``"controller/finger"``.

    Returns
    -------
    RunSeries

    Raises
    ------
    ReportInputError
        If the file is missing, its header is not that of a run, or a value is not a number.
    """
    path = Path(path)
    if not path.is_file():
        raise ReportInputError(
            f"run {key!r}: expected its time series in {path.parent.name}/{path.name}, which is missing"
        )
    with open(path, encoding="utf-8", newline="") as fh:
        header = fh.readline().strip().split(",")
        cols = len(header)
        n = (cols - 1) // len(_SERIES)
        expected = ["t"] + [f"{name}_{j + 1}" for name, _ in _SERIES for j in range(n)]
        if n < 1 or header != expected:
            raise ReportInputError(
                f"run {key!r}: {path.name} must have the header of a run, "
                f"t,q_des_1..n,q_1..n,dq_1..n,e_1..n,tau_1..n; got {','.join(header)[:120]!r}"
            )
        try:
            data = np.loadtxt(fh, delimiter=",", dtype=float, ndmin=2)
        except ValueError as exc:
            raise ReportInputError(f"run {key!r}: {path.name} must hold numbers only: {exc}") from None
    if data.shape[0] < 2 or data.shape[1] != cols:
        raise ReportInputError(
            f"run {key!r}: {path.name} must hold at least 2 rows of {cols} numbers, got shape {data.shape}"
        )
    blocks = {name: data[:, 1 + i * n : 1 + (i + 1) * n] for i, (name, _) in enumerate(_SERIES)}
    controller, _, finger = key.rpartition("/")
    return RunSeries(key=key, controller=controller, finger=finger, t=data[:, 0], **blocks)


def _number(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def _read_table_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return [], []
    return rows[0], rows[1:]


def _columns(header: list[str], rows: list[list[str]]) -> dict[str, np.ndarray]:
    out = {}
    for i, name in enumerate(header):
        cells = [r[i] for r in rows if i < len(r)]
        values = [_number(c) for c in cells]
        numeric = all(isinstance(v, float) for v in values)
        out[name] = np.array(values, dtype=float if numeric else str)
    return out


def _read_results(directory: Path) -> dict[str, np.ndarray]:
    csv_path, parquet_path = directory / "results.csv", directory / "results.parquet"
    if csv_path.is_file():
        return _columns(*_read_table_csv(csv_path))
    if parquet_path.is_file():
        try:
            import pyarrow.parquet as pq
        except ImportError:  # the report shows the summary only
            return {}
        table = pq.read_table(parquet_path)
        return {name: np.asarray(table.column(name).to_numpy()) for name in table.column_names}
    return {}


def _non_finite(value: Any) -> Any:
    """The inverse of the record's spelling of non-finite numbers (``"inf"``, ``"-inf"``, ``"nan"``)."""
    if isinstance(value, dict):
        return {k: _non_finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_non_finite(v) for v in value]
    if isinstance(value, str) and value in ("inf", "-inf", "nan"):
        return float(value)
    return value


def scenario_from_record(record: Mapping[str, Any]) -> Scenario:
    """The scenario a command ran, rebuilt from its record's ``scenario`` entry.

    The record spells non-finite numbers (an unlimited torque) as ``"inf"``; they are read back as floats. A
    record with a ``[hand]`` table (``reproduce --preset five-finger``) gives the scenario with its `Hand`
    (``Scenario.hand``) and spatial fingers, as `smarthand.models.scenario_from_mapping` builds it.

    Parameters
    ----------
    record : mapping
        A command's JSON record (``metrics.json``, ``study.json``).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        If the record has no scenario or it does not validate (a record of another version).
    """
    raw = record.get("scenario")
    if not isinstance(raw, dict):
        raise ScenarioError(["the record holds no scenario"])
    return scenario_from_mapping(_non_finite(raw))


def _kind(record: dict, file: str) -> str:
    if file == "metrics.json":
        return "reproduce"
    command = record.get("arguments", {}).get("study_command") if isinstance(record.get("arguments"), dict) else None
    return command if command in KINDS else "robustness" if "n_simulations" in record else "sweep"


def read_output_directory(directory: str | Path) -> OutputDirectory:
    """Read what ``smarthand reproduce`` or ``smarthand study`` wrote into `directory`.

    Parameters
    ----------
    directory : str or Path
        An output directory: ``metrics.json`` and ``runs/*.csv`` (reproduce), or ``study.json`` with
        ``summary.csv`` and ``results.csv`` (study robustness, study sweep).

    Returns
    -------
    OutputDirectory

    Raises
    ------
    ReportInputError
        If `directory` is not a directory, holds neither record, a record is not smarthand's JSON, or a run
        it lists has no CSV.

    Examples
    --------
    >>> from smarthand.report import read_output_directory
    >>> out = read_output_directory("smarthand-out")  # doctest: +SKIP
    >>> out.kind, list(out.runs)[:2]  # doctest: +SKIP
    ('reproduce', ['pid/thumb', 'lqr/thumb'])
    """
    directory = Path(directory)
    expected = "an output directory of smarthand reproduce or smarthand study (holding metrics.json or study.json)"
    if not directory.is_dir():
        what = "which does not exist" if not directory.exists() else "which is not a directory"
        raise ReportInputError(f"`directory` must be {expected}, got {str(directory)!r}, {what}")
    files = [name for name in ("metrics.json", "study.json") if (directory / name).is_file()]
    if not files:
        raise ReportInputError(f"`directory` must be {expected}, got {str(directory)!r}, which holds neither")
    file = files[0]
    record = _read_json(directory / file, directory)
    kind = _kind(record, file)
    runs: dict[str, RunSeries] = {}
    summary: list[dict] = []
    results: dict[str, np.ndarray] = {}
    if kind == "reproduce":
        listed = record.get("runs")
        if not isinstance(listed, dict) or not listed:
            raise ReportInputError(
                f"`directory` {str(directory)!r}: metrics.json must list the runs (a non-empty 'runs' object), "
                f"got {type(listed).__name__ if not isinstance(listed, dict) else 'none'}"
            )
        for key in listed:
            path = directory / "runs" / f"{run_file_stem(key)}.csv"
            try:
                runs[key] = read_run_csv(path, key)
            except ReportInputError as exc:
                raise ReportInputError(f"`directory` {str(directory)!r}: {exc}") from None
    else:
        if (directory / "summary.csv").is_file():
            header, rows = _read_table_csv(directory / "summary.csv")
            summary = [{h: _number(c) for h, c in zip(header, row)} for row in rows]
        results = _read_results(directory)
    try:
        scenario, problem = scenario_from_record(record), None
    except ScenarioError as exc:
        scenario, problem = None, "; ".join(exc.errors)
    return OutputDirectory(
        name=directory.resolve().name,
        kind=kind,
        record=record,
        runs=runs,
        scenario=scenario,
        scenario_problem=problem,
        summary=summary,
        results=results,
    )
