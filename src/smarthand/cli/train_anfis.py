"""``smarthand train-anfis``: train the ANFIS inverse kinematics of one finger and save it, with its record."""

from __future__ import annotations

import argparse
import io
import sys
import time
from pathlib import Path

from smarthand._validation import SmarthandError
from smarthand.cli.arguments import check_finger, scenario_from_args
from smarthand.cli.output import refuse_existing, sidecar, write_with_sidecar

__all__ = ["PROGRESS_INTERVAL", "cmd_train_anfis"]

#: Least time between two redraws of the progress bar [s].
PROGRESS_INTERVAL = 0.5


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
    # a bar only on a terminal (a piped log gets the final line alone), redrawn at most twice a second
    terminal = getattr(sys.stderr, "isatty", lambda: False)()
    with tqdm(
        total=total,
        desc=f"training ANFIS ({args.finger})",
        unit="epoch",
        file=sys.stderr,
        disable=not terminal,
        mininterval=PROGRESS_INTERVAL,
    ) as bar:

        def callback(coordinate: int, epoch: int, train: float, check: float) -> None:
            bar.set_postfix(network=coordinate + 1, rmse=f"{train:.2e}", refresh=False)
            bar.update(1)

        try:
            solver = ANFISIK(finger, rng=seed, callback=callback, **opts)
        except TypeError as exc:
            raise SmarthandError(f"ik.anfis: {exc}") from None
    elapsed = time.perf_counter() - start
    report = solver.training
    if not report.success:
        raise SmarthandError(f"ANFIS training failed: {report.message}; nothing was written")
    record = {
        "training_seconds": elapsed,
        "success": report.success,
        "message": report.message,
        "final_training_rmse_rad": list(report.final_rmse),
    }
    model = io.BytesIO()
    solver.save(model)
    write_with_sidecar(out, model.getvalue(), record, scenario, args)  # the model and its record: both or neither
    print(
        f"trained {finger.n_independent} ANFIS networks for {args.finger!r} in {elapsed:.2f} s (seed {seed}): "
        f"{report.message}; saved to {out}"
    )
    return 0
