"""``smarthand report DIR``: rebuild the interactive report of an output directory, without simulating.

The report itself is built by `smarthand.report.build_report`; here it is written, whole or not at all,
through the atomic writers of `smarthand.cli.atomic` (`write_report`, which ``reproduce``, ``study`` and
``grasp`` call on their temporary directory too).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from smarthand.cli.atomic import MARKER, atomic_files, refuse_existing

__all__ = ["REPORT_NAME", "cmd_report", "write_report"]

#: The report's file name in an output directory.
REPORT_NAME = "report.html"


def _marker_with(directory: Path, name: str, size: int) -> str | None:
    """The directory's output marker listing `name` (of `size` bytes) too, or None if it has no valid marker."""
    path = directory / MARKER
    if not path.is_file() or path.is_symlink():
        return None
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(record, dict) and record.get("format") == "smarthand-output"):
        return None
    if not isinstance(record.get("files"), dict):
        return None
    record["files"] = dict(sorted({**record["files"], name: size}.items()))
    return json.dumps(record, indent=1) + "\n"


def write_report(
    directory: str | Path, *, out: str | Path | None = None, force: bool = False, name: str | None = None
) -> Path:
    """Build the report of `directory` and write it, through a temporary file and a rename.

    When the report goes into `directory` itself and the directory carries smarthand's output marker, the
    marker is rewritten with it (both files together), so that ``--force`` still recognises the directory as
    smarthand's.

    Parameters
    ----------
    directory : str or Path
        An output directory of ``smarthand reproduce``, ``smarthand study`` or ``smarthand grasp``.
    out : str or Path, optional
        The file to write; default ``directory / "report.html"``.
    force : bool
        Replace `out` if it is a regular file (else `OutputExistsError`, before any work).
    name : str, optional
        The directory's name in the report's title; default its own. A command writing the report into its
        temporary directory (``atomic_directory``) passes the final name: ``write_report(tmp, name=out.name)``.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ReportInputError
        If `directory` is not an output directory or lacks a file its record lists.
    OutputExistsError, OutputRefusedError
        If `out` exists (without `force`) or is something smarthand never replaces.
    """
    from smarthand.report import read_output_directory, render_report, require_plotly

    directory = Path(directory)
    out = Path(out) if out is not None else directory / REPORT_NAME
    require_plotly()
    output = read_output_directory(directory)
    refuse_existing([out], force=force)
    page = render_report(output, name=name).html.encode("utf-8")
    files: dict[Path, bytes | str] = {out: page}
    if out.parent.resolve() == directory.resolve():
        marker = _marker_with(directory, out.name, len(page))
        if marker is not None:
            files[directory / MARKER] = marker
    # `out` was refused above unless `force`; the marker is smarthand's own file, rewritten in place
    atomic_files(files, force=True)
    return out


def cmd_report(args: argparse.Namespace) -> int:
    """Rebuild the report of ``DIR`` from its files and write it (``DIR/report.html`` or ``--out``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``report`` command line: ``directory``, ``out``, ``force``.

    Returns
    -------
    int
        The exit code, 0.
    """
    out = write_report(args.directory, out=args.out, force=args.force)
    size = out.stat().st_size
    print(f"wrote {out} ({size / 1e6:.1f} MB): open it in a browser; it needs no network")
    return 0
