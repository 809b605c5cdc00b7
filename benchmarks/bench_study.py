"""Robustness studies at scale: a 10,000-run Monte Carlo study, against single runs one at a time and on Dask.

Run::

    python benchmarks/bench_study.py [--quick]

The study is the one of docs/robustness.md at the paper's speed (the longest
runs, 20 s of motion at 1 ms steps): the realistic preset (sensor noise,
0.015 N m torque limit, 1 kHz control with a 1 ms delay), +-20 % mass and
inertia, the paper's PID, the finite- and infinite-time LQR and the GA-tuned
PID (its tuning included in the time), on both fingers: 1,250 plants x 4
controllers x 2 fingers = 10,000 runs. Baselines measured in the same run:
the same runs one ``simulate_compiled`` call at a time (a sample, scaled to
10,000), and the study split over a local Dask cluster of two one-thread
worker processes.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import Row, standalone  # noqa: E402

CONTROLLERS = ("pid", "lqr", "lqr_inf", "pid_ga")
TARGET_S = 120.0


def run(quick: bool = False) -> list[Row]:
    from smarthand.analysis import tuning
    from smarthand.analysis.robustness import robustness_study
    from smarthand.models import load_scenario
    from smarthand.simulation.compiled import simulate_compiled

    scenario = load_scenario(None, preset="realistic")
    n = 125 if quick else 1250
    total = n * len(CONTROLLERS) * 2
    # warm-up: compile and load the kernels, tune nothing yet
    robustness_study(scenario, n=2, controllers=["pid"], durations=[0.5])
    tuning._tune.cache_clear()
    start = time.perf_counter()
    res = robustness_study(scenario, n=n, controllers=CONTROLLERS)
    wall = time.perf_counter() - start
    failed = int((~res.table["success"][res.table["joint"] == 1]).sum())
    print(f"  {res.n_simulations} runs in {wall:.1f} s ({res.n_simulations / wall:.0f} runs/s), {failed} failed")

    # baseline 1: one call per run (a sample of each controller and finger, scaled to the study's size)
    per = 5 if quick else 25
    (tuned,) = res.scenarios.values()  # the study's scenario, with the GA-tuned gains that pid_ga needs
    start = time.perf_counter()
    for ctrl in CONTROLLERS:
        for finger in ("thumb", "index"):
            for i in range(per):
                cond = replace(scenario.conditions, sensor=replace(scenario.conditions.sensor, seed=int(res.seeds[i])))
                simulate_compiled(tuned, finger, ctrl, plant=res.plants[finger][i], conditions=cond)
    serial = (time.perf_counter() - start) * total / (per * len(CONTROLLERS) * 2)
    rows = [
        Row(
            f"robustness study, {total} runs (20 s motions, 1 ms steps, GA tuning included)",
            wall,
            "s",
            target=f"< {TARGET_S:g} s for 10,000 runs",
            met=wall < TARGET_S if not quick else None,
            baseline_name="one simulate_compiled call per run (scaled)",
            baseline=serial,
            note=f"{res.n_simulations / wall:.0f} runs/s",
        )
    ]

    # baseline 2: the same study (GA gains already tuned) on a local Dask cluster
    from distributed import LocalCluster

    m = n // 5
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        robustness_study(scenario, n=4, controllers=["pid"], durations=[0.5], scheduler=cluster.scheduler_address)
        start = time.perf_counter()
        robustness_study(scenario, n=m, controllers=CONTROLLERS, scheduler=cluster.scheduler_address)
        dask_wall = time.perf_counter() - start
    start = time.perf_counter()
    robustness_study(scenario, n=m, controllers=CONTROLLERS)
    local_wall = time.perf_counter() - start
    rows.append(
        Row(
            f"the same study, {m * 8} runs, on a local Dask cluster (2 worker processes)",
            dask_wall,
            "s",
            baseline_name="in-process threads (default)",
            baseline=local_wall,
            note="the scale-out path: two 1-thread processes against two threads of one process",
        )
    )
    return rows


if __name__ == "__main__":
    standalone(__doc__, run, quick_help="a 1,000-run study instead of 10,000")
