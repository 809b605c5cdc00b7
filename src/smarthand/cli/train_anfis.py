"""``smarthand train-anfis``: train the ANFIS inverse kinematics of one finger and save it, with its record."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from smarthand._validation import SmarthandError
from smarthand.cli.arguments import check_finger, scenario_from_args
from smarthand.cli.output import atomic_file, json_text, provenance, refuse_existing, sidecar, uninterrupted

__all__ = ["cmd_train_anfis"]


def cmd_train_anfis(args: argparse.Namespace) -> int:
    """Train the ANFIS of ``--finger`` with the scenario's ``[ik.anfis]`` options; save it and ``<out>.json``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``train-anfis`` command line.

    Returns
    -------
    int
        The exit code, 0 (a failed training writes nothing and raises `SmarthandError`).
    """
    from tqdm import tqdm

    from smarthand.kinematics.ik.anfis import ANFISIK

    scenario = scenario_from_args(args)
    check_finger(scenario, args.finger)
    finger = scenario.fingers[args.finger].finger
    opts = dict(scenario.ik_options.get("anfis", {}))
    seed = opts.pop("seed", 0)
    out = Path(args.out or f"anfis-{args.finger}.npz")
    refuse_existing([out, sidecar(out)], force=args.force)
    total = finger.n_independent * int(opts.get("epochs", 50))
    start = time.perf_counter()
    with tqdm(total=total, desc=f"training ANFIS ({args.finger})", unit="epoch", file=sys.stderr) as bar:

        def callback(coordinate: int, epoch: int, train: float, check: float) -> None:
            bar.set_postfix(network=coordinate + 1, rmse=f"{train:.2e}")
            bar.update(1)

        try:
            solver = ANFISIK(finger, rng=seed, callback=callback, **opts)
        except TypeError as exc:
            raise SmarthandError(f"ik.anfis: {exc}") from None
    elapsed = time.perf_counter() - start
    tmp = out.with_name(f".{out.name}.partial")
    report = solver.training
    if not report.success:
        raise SmarthandError(f"ANFIS training failed: {report.message}; nothing was written")
    record = {
        "training_seconds": elapsed,
        "success": report.success,
        "message": report.message,
        "final_training_rmse_rad": list(report.final_rmse),
        **provenance(scenario, args),
    }
    try:
        solver.save(tmp)
        with uninterrupted():
            tmp.replace(out)
            atomic_file(sidecar(out), json_text(record))
    finally:
        tmp.unlink(missing_ok=True)
    print(
        f"trained {finger.n_independent} ANFIS networks for {args.finger!r} in {elapsed:.2f} s (seed {seed}): "
        f"{report.message}; saved to {out}"
    )
    return 0
