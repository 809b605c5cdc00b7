"""``smarthand ik``: inverse kinematics of fingertip targets read from a CSV, written as a CSV with its record."""

from __future__ import annotations

import argparse
import csv
import os
import stat
import sys
from pathlib import Path

import numpy as np

from smarthand import _limits
from smarthand._validation import SmarthandError
from smarthand.cli.arguments import check_finger, scenario_from_args
from smarthand.cli.output import refuse_existing, sidecar, write_with_sidecar
from smarthand.models.scenario import Scenario
from smarthand.simulation import scenario_ik_solver

__all__ = ["cmd_ik", "read_targets"]


def read_targets(path: str) -> np.ndarray:
    """Fingertip targets from a CSV with the header ``x,y`` [m], one target a row (blank rows skipped).

    Read as a spreadsheet writes it: UTF-8 with or without a byte-order mark, cells quoted or not, any line
    ending.

    Parameters
    ----------
    path : str
        The ``--targets`` file: a regular file of at most ``_limits.MAX_TARGETS_BYTES`` bytes and
        ``_limits.MAX_IK_TARGETS`` rows.

    Returns
    -------
    ndarray, shape (m, 2)
        The targets [m].
    """
    try:
        info = os.stat(path)
    except OSError as exc:
        raise SmarthandError(f"--targets {path!r}: cannot read it: {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise SmarthandError(f"--targets {path!r} must be a regular file (a CSV with the header 'x,y')")
    if info.st_size > _limits.MAX_TARGETS_BYTES:
        raise SmarthandError(
            f"--targets {path!r} holds {info.st_size} bytes, more than the {_limits.MAX_TARGETS_BYTES} allowed "
            "(the limit MAX_TARGETS_BYTES)"
        )
    rows = []
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, [])
            if [h.strip() for h in header] != ["x", "y"]:
                raise SmarthandError(
                    f"--targets {path!r} must have the header 'x,y' (metres), got {','.join(header)!r}"
                )
            for cells in reader:
                if not any(c.strip() for c in cells):
                    continue
                try:
                    x, y = (float(c) for c in cells)
                except ValueError:
                    raise SmarthandError(
                        f"--targets {path!r} line {reader.line_num}: expected two numbers 'x,y', "
                        f"got {','.join(cells).strip()!r}"
                    ) from None
                if not (np.isfinite(x) and np.isfinite(y)):
                    raise SmarthandError(
                        f"--targets {path!r} line {reader.line_num}: coordinates must be finite, got {x}, {y}"
                    )
                if len(rows) == _limits.MAX_IK_TARGETS:
                    raise SmarthandError(
                        f"--targets {path!r} holds more than the {_limits.MAX_IK_TARGETS} targets allowed "
                        "(the limit MAX_IK_TARGETS)"
                    )
                rows.append((x, y))
    except UnicodeDecodeError:
        raise SmarthandError(f"--targets {path!r} is not UTF-8 text") from None
    except csv.Error as exc:
        raise SmarthandError(f"--targets {path!r} is not a CSV file: {exc}") from None
    except OSError as exc:
        raise SmarthandError(f"--targets {path!r}: cannot read it: {exc.strerror}") from None
    if not rows:
        raise SmarthandError(f"--targets {path!r} holds no target rows")
    return np.array(rows)


def _ik_solver(scenario: Scenario, finger: str, method: str, model: str | None):
    if model is None:
        return scenario_ik_solver(scenario, finger, method)
    if method != "anfis":
        raise SmarthandError(f"--model goes with --method anfis, got --method {method!r}")
    from smarthand.kinematics.ik.anfis import ANFISIK

    return ANFISIK.load(model, scenario.fingers[finger].finger)


def cmd_ik(args: argparse.Namespace) -> int:
    """Solve the inverse kinematics of ``--targets`` and write ``--out`` (CSV) and ``<out>.json``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``ik`` command line.

    Returns
    -------
    int
        The exit code, 0 (unreachable targets are flagged in the CSV and warned about).
    """
    scenario = scenario_from_args(args)
    check_finger(scenario, args.finger)
    out = Path(args.out)
    refuse_existing([out, sidecar(out)], force=args.force)
    targets = read_targets(args.targets)
    if args.method == "ga" and len(targets) > _limits.MAX_GA_TARGETS:
        raise SmarthandError(
            f"--targets {args.targets!r}: the genetic algorithm solves at most {_limits.MAX_GA_TARGETS} targets at "
            f"once (the limit MAX_GA_TARGETS; about 0.05 s each), got {len(targets)}"
        )
    res = _ik_solver(scenario, args.finger, args.method, args.model).solve(targets)
    n = res.q.shape[1]
    cols = ["x", "y"] + [f"q_{j + 1}" for j in range(n)] + ["position_error_m", "reachable"]
    lines = [",".join(cols)]
    for p, q, err, ok in zip(targets, res.q, res.position_error, res.reachable):
        lines.append(",".join([f"{v:.17g}" for v in (*p, *q, err)] + ["true" if ok else "false"]))
    write_with_sidecar(out, "\n".join(lines) + "\n", {"success": res.success, "message": res.message}, scenario, args)
    n_bad = int(np.count_nonzero(~res.reachable))
    print(
        f"{args.method} inverse kinematics of {len(targets)} targets for {args.finger!r} to {args.out}: "
        f"max position error {np.max(res.position_error):.3g} m; {n_bad} unreachable"
    )
    if n_bad:
        print(
            f"smarthand: warning: {n_bad} target(s) not reached within the joint limits (flagged reachable = false)",
            file=sys.stderr,
        )
    return 0
