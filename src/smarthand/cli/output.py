"""Writing results: CSV, Parquet, JSON and Markdown, through the atomic writers of `smarthand.cli.atomic`.

Every file the command line writes goes through here: through a temporary
name and a rename (so it appears whole or not at all), never over an existing
output without ``--force`` (and with it, only over what smarthand wrote), with
a record of what produced it (`provenance`). The writers and their errors are
`smarthand.cli.atomic`'s, re-exported here.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

import smarthand
from smarthand.cli.atomic import (
    MARKER,
    OutputConflictError,
    OutputExistsError,
    OutputRefusedError,
    atomic_directory,
    atomic_file,
    atomic_files,
    refuse_existing,
)
from smarthand.cli.signals import uninterrupted
from smarthand.simulation.result import SimulationResult

__all__ = [
    "atomic_directory",
    "atomic_file",
    "atomic_files",
    "csv_text",
    "json_text",
    "MARKER",
    "OutputConflictError",
    "OutputExistsError",
    "OutputRefusedError",
    "provenance",
    "refuse_existing",
    "scenario_record",
    "sidecar",
    "table_csv",
    "table_markdown",
    "TABLE_FORMATS",
    "uninterrupted",
    "write_table",
    "write_with_sidecar",
]


def csv_text(result: SimulationResult) -> str:
    """A run as CSV: ``t, q_des_1..n, q_1..n, dq_1..n, e_1..n, tau_1..n`` (s, rad, rad/s, rad, N m).

    Numbers are written with 17 significant digits, so they read back bit for bit.

    Parameters
    ----------
    result : SimulationResult
    """
    n = result.q.shape[1]
    cols = ["t"] + [f"{name}_{j + 1}" for name in ("q_des", "q", "dq", "e", "tau") for j in range(n)]
    data = np.column_stack([result.t, result.q_des, result.q, result.dq, result.e, result.tau])
    lines = [",".join(cols)]
    lines += [",".join(f"{v:.17g}" for v in row) for row in data]
    return "\n".join(lines) + "\n"


def provenance(scenario, args: argparse.Namespace) -> dict:
    """What produced an output: the command's arguments, seeds, versions and the full scenario.

    Parameters
    ----------
    scenario : Scenario or None
        The scenario the command ran; None for a command that runs none (its record then has no ``seeds``
        nor ``scenario``).
    args : argparse.Namespace
        The parsed command line.
    """
    deps = {}
    for dist in ("numpy", "scipy", "sympy", "matplotlib", "tqdm", "numba", "distributed", "pyarrow"):
        try:
            deps[dist] = version(dist)
        except PackageNotFoundError:
            deps[dist] = None
    record = {
        "arguments": {k: v for k, v in vars(args).items() if k != "func"},
        "seeds": None,
        "smarthand_version": smarthand.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "dependencies": deps,
        "scenario": None,
    }
    if scenario is None:
        del record["seeds"], record["scenario"]
    else:  # filled in place, so the keys keep their order
        record["seeds"] = {f"ik.{m}.seed": o["seed"] for m, o in scenario.ik_options.items() if "seed" in o}
        record["scenario"] = scenario_record(scenario.raw)
    return record


def scenario_record(raw: Any) -> Any:
    """A scenario mapping for a JSON record: non-finite numbers (an unlimited torque) as the strings TOML writes.

    Parameters
    ----------
    raw : object
        ``Scenario.raw`` (or any part of it).
    """
    if isinstance(raw, dict):
        return {k: scenario_record(v) for k, v in raw.items()}
    if isinstance(raw, list):
        return [scenario_record(v) for v in raw]
    if isinstance(raw, float) and not math.isfinite(raw):
        return str(raw)  # "inf", "-inf", "nan"
    return raw


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None  # JSON has no inf: null, documented as "not settled"
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def json_text(obj: Any) -> str:
    """Strict JSON (non-finite numbers become null), indented.

    Parameters
    ----------
    obj : object
        Dicts, lists, tuples, NumPy arrays and scalars, numbers, strings, booleans and None.
    """
    return json.dumps(_jsonable(obj), indent=2, allow_nan=False) + "\n"


def sidecar(out: Path) -> Path:
    """The record beside an output file: ``<out>.json``.

    Parameters
    ----------
    out : Path

    Raises
    ------
    OutputRefusedError
        If `out` names no file (``.``, ``..``, ``/``).
    """
    out = Path(out)
    if out.name in ("", ".", ".."):
        raise OutputRefusedError(f"--out {str(out)!r} names no file; expected a file name such as run.csv")
    return out.with_name(out.name + ".json")


def write_with_sidecar(out: Path, data: str | bytes, summary: dict, scenario, args: argparse.Namespace) -> None:
    """Write `out` and, beside it, ``<out>.json`` recording what produced it; both or neither.

    Nothing is replaced unless ``args.force`` (see `atomic_files`); the command refused its existing outputs
    before its work, so a file in the way now appeared meanwhile, and the pair is kept under another name.

    Parameters
    ----------
    out : Path
    data : str or bytes
        The file's text or bytes.
    summary : dict
        The record's own entries, before the `provenance`.
    scenario : Scenario
    args : argparse.Namespace
        The parsed command line (its ``force``, if it has one).
    """
    record = json_text({**summary, **provenance(scenario, args)})
    atomic_files({out: data, sidecar(out): record}, force=bool(getattr(args, "force", False)), keep=True)


def table_csv(table) -> str:
    """A `Table` as CSV; numbers with 17 significant digits (they read back bit for bit), NaN and inf as written.

    Parameters
    ----------
    table : smarthand.analysis.tables.Table
    """
    names = list(table.columns)
    cols = [table[k] for k in names]
    lines = [",".join(names)]
    for row in zip(*cols):
        cells = []
        for v in row:
            if isinstance(v, (bool, np.bool_)):
                cells.append("true" if v else "false")
            elif isinstance(v, (float, np.floating)):
                cells.append(f"{float(v):.17g}")
            elif isinstance(v, str) and ("," in v or '"' in v):
                cells.append('"' + v.replace('"', '""') + '"')
            else:
                cells.append(str(v))
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def table_markdown(table, *, digits: int = 4) -> str:
    """A `Table` as a Markdown table (numbers to `digits` significant digits, NaN as ``n/a``).

    Parameters
    ----------
    table : smarthand.analysis.tables.Table
    digits : int
    """
    names = list(table.columns)

    def cell(v) -> str:
        if isinstance(v, (float, np.floating)):
            return "n/a" if math.isnan(v) else f"{float(v):.{digits}g}"
        return str(v)

    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in zip(*(table[k] for k in names))]
    return "\n".join(lines) + "\n"


#: Formats of `write_table`.
TABLE_FORMATS = ("csv", "parquet")


def write_table(table, path: Path, fmt: str) -> Path:
    """Write a `Table` as CSV (`table_csv`) or Parquet (needs pyarrow); returns the path written.

    Parameters
    ----------
    table : smarthand.analysis.tables.Table
    path : Path
        The file, its suffix replaced by the format's (``.csv``, ``.parquet``).
    fmt : {"csv", "parquet"}
    """
    if fmt == "csv":
        path = path.with_suffix(".csv")
        atomic_file(path, table_csv(table))
        return path
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = path.with_suffix(".parquet")
    cols = {k: (v.astype(str) if v.dtype == object else v) for k, v in table.columns.items()}
    pq.write_table(pa.table(cols), path)
    return path
