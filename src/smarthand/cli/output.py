"""Writing results: atomic files and directories, refusing to replace outputs, CSV, Parquet, JSON and Markdown.

Every file the command line writes goes through here: through a temporary
name and a rename (so it appears whole or not at all), never over an existing
output without ``--force``, with a record of what produced it (`provenance`).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import platform
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator, Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

import smarthand
from smarthand._validation import SmarthandError
from smarthand.simulation.result import SimulationResult

__all__ = [
    "atomic_directory",
    "atomic_file",
    "atomic_files",
    "csv_text",
    "json_text",
    "OutputExistsError",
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


class OutputExistsError(SmarthandError):
    """The output path exists and ``--force`` was not given."""


def refuse_existing(paths: Sequence[Path], *, force: bool) -> None:
    """Refuse, before any work, to replace an existing output unless `force`.

    Parameters
    ----------
    paths : sequence of Path
        The outputs (files or directories).
    force : bool
        ``--force``: replacing is allowed.

    Raises
    ------
    OutputExistsError
        Naming the first of `paths` that exists.
    """
    if force:
        return
    for path in map(Path, paths):
        if path.exists():
            kind = "directory" if path.is_dir() else "file"
            raise OutputExistsError(f"output {kind} {str(path)!r} already exists; pass --force to replace it")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def uninterrupted() -> Iterator[None]:
    """Hold Ctrl-C (and SIGTERM) over a few renames, so that outputs appear all together or not at all.

    The signals are recorded by temporary handlers (Python runs handlers in the
    main thread, whichever thread the signal hits) and acted on once the block
    is done: Ctrl-C raises `KeyboardInterrupt`, SIGTERM is sent again.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    previous = {
        sig: signal.signal(sig, lambda signum, frame: held.append(signum)) for sig in (signal.SIGINT, signal.SIGTERM)
    }
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if signal.SIGTERM in held:
            os.kill(os.getpid(), signal.SIGTERM)
        if signal.SIGINT in held:
            raise KeyboardInterrupt


@contextlib.contextmanager
def atomic_directory(path: Path, *, force: bool = False) -> Iterator[Path]:
    """Yield a temporary directory beside `path`; on success it replaces `path` whole.

    On any exception (including Ctrl-C) the temporary directory is removed and
    `path` is left as it was. The swap itself cannot be interrupted halfway.

    Parameters
    ----------
    path : Path
        The output directory.
    force : bool
        Replace `path` if it exists (else `OutputExistsError`, before anything is written).
    """
    path = Path(path)
    refuse_existing([path], force=force)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.partial-", dir=path.parent))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it private; results follow the umask
        with uninterrupted():
            if path.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{path.name}.old-", dir=path.parent))
                os.replace(path, old / path.name)
                os.replace(tmp, path)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def atomic_files(texts: dict[Path, str], *, force: bool = True) -> None:
    """Write several files through temporary names, then rename them all at once.

    Either every file appears, or (on any error or Ctrl-C) none does and the
    previous files are untouched.

    Parameters
    ----------
    texts : dict of Path to str
        Each file's text (UTF-8, written as is).
    force : bool
        Replace existing files (else `OutputExistsError`, before anything is written).
    """
    paths = [Path(p) for p in texts]
    refuse_existing(paths, force=force)
    tmps: list[str] = []
    try:
        for path, text in zip(paths, texts.values()):
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.partial-", dir=path.parent)
            tmps.append(tmp)
            with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
                fh.write(text)
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; results follow the umask
        with uninterrupted():
            for tmp, path in zip(tmps, paths):
                os.replace(tmp, path)
    except BaseException:
        for tmp in tmps:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise


def atomic_file(path: Path, text: str, *, force: bool = True) -> None:
    """Write `text` to `path` through a temporary file and a rename.

    Parameters
    ----------
    path : Path
    text : str
    force : bool
        Replace `path` if it exists (else `OutputExistsError`).
    """
    atomic_files({Path(path): text}, force=force)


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
    scenario : Scenario
        The scenario the command ran.
    args : argparse.Namespace
        The parsed command line.
    """
    deps = {}
    for dist in ("numpy", "scipy", "sympy", "matplotlib", "tqdm", "numba", "distributed", "pyarrow"):
        try:
            deps[dist] = version(dist)
        except PackageNotFoundError:
            deps[dist] = None
    seeds = {f"ik.{m}.seed": o["seed"] for m, o in scenario.ik_options.items() if "seed" in o}
    return {
        "arguments": {k: v for k, v in vars(args).items() if k != "func"},
        "seeds": seeds,
        "smarthand_version": smarthand.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "dependencies": deps,
        "scenario": scenario_record(scenario.raw),
    }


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
    """
    return out.with_name(out.name + ".json")


def write_with_sidecar(out: Path, text: str, summary: dict, scenario, args: argparse.Namespace) -> None:
    """Write `out` and, beside it, ``<out>.json`` recording what produced it; both or neither.

    Parameters
    ----------
    out : Path
    text : str
        The file's text.
    summary : dict
        The record's own entries, before the `provenance`.
    scenario : Scenario
    args : argparse.Namespace
        The parsed command line.
    """
    atomic_files({out: text, sidecar(out): json_text({**summary, **provenance(scenario, args)})})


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
