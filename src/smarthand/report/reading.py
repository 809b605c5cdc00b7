"""Reading an output directory of ``smarthand reproduce``, ``smarthand study`` or ``smarthand grasp`` into an
`OutputDirectory`.

What the commands wrote is read as written, never recomputed: the record (``metrics.json``, ``study.json`` or
``grasp.json``), the time series of each run (``runs/*.csv``: ``t, q_des_1..n, q_1..n, dq_1..n, e_1..n,
tau_1..n`` in s, rad, rad/s, rad, N m), a grasp's (``grasp.csv``, `GraspSeries`) and a study's tables
(``summary.csv``, ``results.csv``). The scenario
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
    "GraspSeries",
    "OutputDirectory",
    "ReportInputError",
    "RunSeries",
    "read_grasp_csv",
    "read_output_directory",
    "read_run_csv",
    "run_file_stem",
    "scenario_from_record",
]

#: What an output directory can hold: the paper's study (``metrics.json``), a study (``study.json``), or a grasp
#: (``grasp.json``).
KINDS = ("reproduce", "robustness", "sweep", "grasp")
#: The record of each kind of output directory, in the order they are looked for.
RECORDS = ("metrics.json", "study.json", "grasp.json")
#: The leading columns of ``grasp.csv``: time [s], the object's centre [m] and the net contact force on it [N]
#: (world frame), the deepest penetration [m] and the coupling residual [rad]; then the fingers' columns.
_GRASP_LEAD = ("t", "object_x", "object_y", "object_z", "net_force_x", "net_force_y", "net_force_z", "penetration",
               "coupling_error")  # fmt: skip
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
class GraspSeries:
    """A grasp's time series, as ``grasp.csv`` holds them (every control period).

    Attributes
    ----------
    fingers : tuple of str
        The grasping fingers, in the CSV's order (the first axis of the per-finger arrays).
    t : ndarray, shape (m,)
        Sample times [s].
    object_position : ndarray, shape (m, 3)
        The object's centre, world frame [m] (its orientation is not recorded).
    net_force : ndarray, shape (m, 3)
        The total contact force on the object, world frame [N].
    penetration : ndarray, shape (m,)
        The deepest finger-object penetration [m].
    coupling_error : ndarray, shape (m,)
        The largest coupling residual [rad].
    normal_force, friction_force : ndarray, shape (f, m)
        Per finger, the normal force on the object and the magnitude of the friction force [N].
    phase : ndarray of int, shape (f, m)
        Per finger, the index of its phase in the record's ``phases`` (0: approach, 1: contact).
    q_des, q, tau : tuple of ndarray, each shape (m, n_f)
        Per finger: the approach reference [rad], the joint angles [rad] and the applied torques [N m].
    """

    fingers: tuple[str, ...]
    t: NDArray[np.float64]
    object_position: NDArray[np.float64]
    net_force: NDArray[np.float64]
    penetration: NDArray[np.float64]
    coupling_error: NDArray[np.float64]
    normal_force: NDArray[np.float64]
    friction_force: NDArray[np.float64]
    phase: NDArray[np.int64]
    q_des: tuple[NDArray[np.float64], ...]
    q: tuple[NDArray[np.float64], ...]
    tau: tuple[NDArray[np.float64], ...]

    def displacement(self, release_time: float) -> NDArray[np.float64]:
        """The object's distance from its position when its support was removed, at every sample [m].

        Parameters
        ----------
        release_time : float
            When the support was removed [s] (the record's ``release_time_s``).

        Returns
        -------
        ndarray, shape (m,)
            As `smarthand.simulation.contact.GraspResult.displacement` defines it.
        """
        k = min(int(np.searchsorted(self.t, release_time - 1e-12)), self.t.shape[0] - 1)
        return np.linalg.norm(self.object_position - self.object_position[k], axis=1)


@dataclass(frozen=True, eq=False)
class OutputDirectory:
    """What an output directory holds, read as written.

    Attributes
    ----------
    name : str
        The directory's own name (never its path: a report names no place on the machine).
    kind : {"reproduce", "robustness", "sweep", "grasp"}
        Which command wrote it (see `KINDS`).
    record : dict
        The command's JSON record: ``metrics.json`` (reproduce), ``study.json`` (studies) or ``grasp.json``
        (grasp), provenance included.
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
    grasp : GraspSeries or None
        A grasp's time series (``grasp.csv``); None for the other kinds.
    """

    name: str
    kind: str
    record: dict
    runs: Mapping[str, RunSeries]
    scenario: Scenario | None
    scenario_problem: str | None = None
    summary: list[dict] = field(default_factory=list)
    results: dict[str, np.ndarray] = field(default_factory=dict)
    grasp: GraspSeries | None = None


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


def read_grasp_csv(path: Path) -> GraspSeries:
    """Read a grasp's time series as ``smarthand grasp`` writes them (``grasp.csv``).

    Parameters
    ----------
    path : Path
        The CSV: header ``t, object_x, object_y, object_z, net_force_x, net_force_y, net_force_z, penetration,
        coupling_error``, then per finger ``<f>_normal, <f>_friction, <f>_phase, <f>_q_des_1..n, <f>_q_1..n,
        <f>_tau_1..n``; one row per sample.

    Returns
    -------
    GraspSeries

    Raises
    ------
    ReportInputError
        If the file is missing, its header is not that of a grasp, or a value is not a number.
    """
    path = Path(path)
    if not path.is_file():
        raise ReportInputError(f"expected the grasp's time series in {path.name}, which is missing")
    with open(path, encoding="utf-8", newline="") as fh:
        header = fh.readline().strip().split(",")
        problem = _grasp_header_problem(header)
        if problem:
            raise ReportInputError(
                f"{path.name} must have the header of a grasp, t,object_x..z,net_force_x..z,penetration,"
                f"coupling_error, then per finger <f>_normal,<f>_friction,<f>_phase,<f>_q_des_1..n,<f>_q_1..n,"
                f"<f>_tau_1..n; {problem}"
            )
        try:
            data = np.loadtxt(fh, delimiter=",", dtype=float, ndmin=2)
        except ValueError as exc:
            raise ReportInputError(f"{path.name} must hold numbers only: {exc}") from None
    if data.shape[0] < 2 or data.shape[1] != len(header):
        raise ReportInputError(
            f"{path.name} must hold at least 2 rows of {len(header)} numbers, got shape {data.shape}"
        )
    col = {name: i for i, name in enumerate(header)}
    fingers = tuple(name[: -len("_normal")] for name in header[len(_GRASP_LEAD) :: 1] if name.endswith("_normal"))

    def block(f: str, what: str) -> NDArray[np.float64]:
        j = col[f"{f}_{what}_1"]
        n = sum(1 for name in header if name.startswith(f"{f}_{what}_") and name[len(f) + len(what) + 2 :].isdigit())
        return data[:, j : j + n]

    return GraspSeries(
        fingers=fingers,
        t=data[:, 0],
        object_position=data[:, 1:4],
        net_force=data[:, 4:7],
        penetration=data[:, 7],
        coupling_error=data[:, 8],
        normal_force=np.array([data[:, col[f"{f}_normal"]] for f in fingers]),
        friction_force=np.array([data[:, col[f"{f}_friction"]] for f in fingers]),
        phase=np.array([data[:, col[f"{f}_phase"]] for f in fingers]).round().astype(np.int64),
        q_des=tuple(block(f, "q_des") for f in fingers),
        q=tuple(block(f, "q") for f in fingers),
        tau=tuple(block(f, "tau") for f in fingers),
    )


def _grasp_header_problem(header: list[str]) -> str | None:
    """What is wrong with a grasp CSV's header (None: nothing)."""
    lead = len(_GRASP_LEAD)
    if tuple(header[:lead]) != _GRASP_LEAD:
        return f"got {','.join(header[:lead])[:120]!r} first"
    rest, fingers = header[lead:], 0
    while rest:
        if not rest[0].endswith("_normal"):
            return f"got {rest[0]!r} where a finger's <f>_normal was expected"
        f = rest[0][: -len("_normal")]
        n = sum(1 for name in rest if name.startswith(f"{f}_q_") and name[len(f) + 3 :].isdigit())
        expected = [f"{f}_normal", f"{f}_friction", f"{f}_phase"] + [
            f"{f}_{what}_{j + 1}" for what in ("q_des", "q", "tau") for j in range(n)
        ]
        if n < 1 or rest[: len(expected)] != expected:
            return f"finger {f!r} has the columns {','.join(rest[: len(expected)])[:120]!r}"
        rest, fingers = rest[len(expected) :], fingers + 1
    return None if fingers else "got no finger's columns"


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
    if file == "grasp.json":
        return "grasp"
    command = record.get("arguments", {}).get("study_command") if isinstance(record.get("arguments"), dict) else None
    return command if command in KINDS else "robustness" if "n_simulations" in record else "sweep"


def read_output_directory(directory: str | Path) -> OutputDirectory:
    """Read what ``smarthand reproduce``, ``smarthand study`` or ``smarthand grasp`` wrote into `directory`.

    Parameters
    ----------
    directory : str or Path
        An output directory: ``metrics.json`` and ``runs/*.csv`` (reproduce), ``study.json`` with
        ``summary.csv`` and ``results.csv`` (study robustness, study sweep), or ``grasp.json`` with
        ``grasp.csv`` (grasp).

    Returns
    -------
    OutputDirectory

    Raises
    ------
    ReportInputError
        If `directory` is not a directory, holds no record, a record is not smarthand's JSON, or a run it lists
        (or the grasp) has no CSV.

    Examples
    --------
    >>> from smarthand.report import read_output_directory
    >>> out = read_output_directory("smarthand-out")  # doctest: +SKIP
    >>> out.kind, list(out.runs)[:2]  # doctest: +SKIP
    ('reproduce', ['pid/thumb', 'lqr/thumb'])
    """
    directory = Path(directory)
    expected = (
        "an output directory of smarthand reproduce, smarthand study or smarthand grasp (holding metrics.json, "
        "study.json or grasp.json)"
    )
    if not directory.is_dir():
        what = "which does not exist" if not directory.exists() else "which is not a directory"
        raise ReportInputError(f"`directory` must be {expected}, got {str(directory)!r}, {what}")
    files = [name for name in RECORDS if (directory / name).is_file()]
    if not files:
        raise ReportInputError(f"`directory` must be {expected}, got {str(directory)!r}, which holds none of them")
    file = files[0]
    record = _read_json(directory / file, directory)
    kind = _kind(record, file)
    runs: dict[str, RunSeries] = {}
    summary: list[dict] = []
    results: dict[str, np.ndarray] = {}
    grasp = None
    if kind == "grasp":
        try:
            grasp = read_grasp_csv(directory / "grasp.csv")
        except ReportInputError as exc:
            raise ReportInputError(f"`directory` {str(directory)!r}: {exc}") from None
    elif kind == "reproduce":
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
        grasp=grasp,
    )
