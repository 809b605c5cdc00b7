"""Benchmark ``smarthand reproduce``: cold (nothing cached) and warm wall times, SciPy route and compiled engine.

Six subprocesses, each a fresh Python:

* ``smarthand reproduce --engine scipy`` (adaptive SciPy route: DOP853, rtol 1e-10), cold then warm;
* ``smarthand reproduce`` (the compiled engine, RK4 at 1 ms, the default), cold then warm;
* both again, warm, with one BLAS thread (``OPENBLAS_NUM_THREADS=1``): on a
  busy machine, BLAS thread wake-ups make SciPy's small-matrix calls slow
  (diagnosis row);
* where the warm compiled run's time goes: one more warm run in a fresh Python
  whose stages are timed from inside (`_common.command_stages`): the
  interpreter, the imports, reading and validating the scenario, the LQR
  checks, the study's runs (timed again in the same process with every memo of
  their preparation emptied, and what only the first call pays: loading the
  compiled code from the cache and the imports made on first use), the CSVs,
  the figures (drawing and PNG encoding), the report and the rest.

"Cold" points ``SMARTHAND_CACHE_DIR`` and ``NUMBA_CACHE_DIR`` at empty
temporary directories (no generated module, no machine code; Python's own
bytecode cache is left alone); "warm" reruns with the same directories. The
compiled outputs are checked against the SciPy outputs: the largest joint-angle
difference over every run's CSV (``runs/*.csv``, 17 significant digits).

Run::

    python benchmarks/bench_reproduce.py
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import Row, command_stages, machine  # noqa: E402


def _reproduce(out: Path, env: dict[str, str], *, compiled: bool) -> float:
    cmd = [sys.executable, "-m", "smarthand", "reproduce", "--out", str(out), "--force"]
    cmd += ["--engine", "compiled" if compiled else "scipy"]
    start = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:3])} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return elapsed


# the stages of `smarthand reproduce` timed by `command_stages`: (label, module, function)
_STAGES = [
    ("scenario: read and validate", "smarthand.cli.reproduce", "scenario_from_args"),
    ("scenario: read and validate", "smarthand.cli.reproduce", "check_ik"),
    ("LQR checks (warnings)", "smarthand.cli.reproduce", "lqr_warnings"),
    ("the study's runs", "smarthand.cli.reproduce", "run_study"),
    ("runs: CSV text", "smarthand.cli.reproduce", "csv_text"),
    ("figures: drawing", "smarthand.cli.reproduce", "_paper_figures"),
    ("figures: drawing", "smarthand.cli.reproduce", "_hand_figures"),
    ("figures: PNG encoding", "matplotlib.figure", "Figure.savefig"),
    ("report.html", "smarthand.cli.reproduce", "write_report"),
]


def _q_columns(path: Path) -> np.ndarray:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    cols = [i for i, name in enumerate(rows[0]) if name.startswith("q_") and not name.startswith("q_des")]
    return np.array([[float(r[i]) for i in cols] for r in rows[1:]])


def run(quick: bool = False) -> list[Row]:
    times: dict[tuple[str, str], float] = {}
    with tempfile.TemporaryDirectory(prefix="smarthand-bench-") as tmp:
        tmp = Path(tmp)
        outs = {}
        for route in ("scipy", "compiled"):
            env = {
                **os.environ,
                "SMARTHAND_CACHE_DIR": str(tmp / route / "smarthand-cache"),
                "NUMBA_CACHE_DIR": str(tmp / route / "numba-cache"),
                "MPLBACKEND": "Agg",
            }
            outs[route] = tmp / route / "out"
            for state in ("cold", "warm"):
                times[route, state] = _reproduce(outs[route], env, compiled=route == "compiled")
                print(f"  smarthand reproduce, {route} route, {state}: {times[route, state]:.2f} s", flush=True)
            # diagnosis: BLAS threads make SciPy's small-matrix calls (expm in the PID overshoot) slow on a busy machine
            env1 = {**env, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
            times[route, "warm1"] = _reproduce(tmp / route / "out1", env1, compiled=route == "compiled")
            print(f"  ... warm, one BLAS thread: {times[route, 'warm1']:.2f} s", flush=True)
            if route == "compiled":
                argv = ["reproduce", "--out", str(tmp / route / "out2"), "--force"]
                spent = command_stages(argv, _STAGES, repeat="the study's runs", env=env)
                print("  where a warm compiled run goes (stages timed from inside a fresh Python):")
                for stage, seconds in spent.items():
                    print(f"    {stage}: {seconds:.3f} s")
                print(f"    sum: {sum(spent.values()):.2f} s", flush=True)
        diffs = {}
        for csv_path in sorted((outs["scipy"] / "runs").glob("*.csv")):
            other = outs["compiled"] / "runs" / csv_path.name
            diffs[csv_path.stem] = float(np.max(np.abs(_q_columns(csv_path) - _q_columns(other))))
        worst = max(diffs.values())
        print("  max |q_compiled - q_scipy| per run: " + ", ".join(f"{k} {v:.1e}" for k, v in diffs.items()))
    rows = []
    for state, target in (("cold", 30.0), ("warm", 5.0)):
        rows.append(
            Row(
                f"smarthand reproduce, {state} ({'nothing cached' if state == 'cold' else 'warm cache'}), compiled",
                times["compiled", state],
                "s",
                f"<= {target:g} s",
                met=times["compiled", state] <= target,
                baseline_name=f"reproduce --engine scipy, {state}",
                baseline=times["scipy", state],
                note=f"compiled runs within {worst:.1e} rad of the SciPy runs (all {len(diffs)} runs)",
            )
        )
    rows.append(
        Row(
            "smarthand reproduce, warm, compiled, OPENBLAS_NUM_THREADS=1",
            times["compiled", "warm1"],
            "s",
            "<= 5 s",
            met=times["compiled", "warm1"] <= 5.0,
            baseline_name="reproduce --engine scipy, warm, 1 BLAS thread",
            baseline=times["scipy", "warm1"],
            note="diagnosis: what is left without BLAS thread wake-ups (figures, IK and ANFIS, imports)",
        )
    )
    return rows


def main() -> None:
    for k, v in machine().items():
        print(f"{k}: {v}")
    for row in run():
        print(row.line())


if __name__ == "__main__":
    main()
