"""Benchmark ``smarthand reproduce``: cold (nothing cached) and warm wall times, SciPy route and compiled engine.

Six subprocesses, each a fresh Python:

* ``smarthand reproduce --engine scipy`` (adaptive SciPy route: DOP853, rtol 1e-10), cold then warm;
* ``smarthand reproduce`` (the compiled engine, RK4 at 1 ms, the default), cold then warm;
* both again, warm, with one BLAS thread (``OPENBLAS_NUM_THREADS=1``): on a
  busy machine, BLAS thread wake-ups make SciPy's small-matrix calls slow
  (diagnosis row);
* where the warm compiled run's time goes: one more warm run in a fresh Python
  whose stages are timed from inside (`_BREAKDOWN`): the interpreter, the
  imports, reading and validating the scenario, the LQR checks, the study
  (split into the runs themselves, timed again in the same process with every
  memo of their preparation emptied, and what only the first call pays:
  loading the compiled code from the cache and the imports made on first use),
  the CSVs, the figures (drawing, Matplotlib's import included, and PNG
  encoding), the report and the rest.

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
from _common import Row, machine, median_time  # noqa: E402


def _reproduce(out: Path, env: dict[str, str], *, compiled: bool) -> float:
    cmd = [sys.executable, "-m", "smarthand", "reproduce", "--out", str(out), "--force"]
    cmd += ["--engine", "compiled" if compiled else "scipy"]
    start = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:3])} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return elapsed


# A warm `smarthand reproduce --out OUT --force` whose stages are timed from inside (printed as JSON, seconds).
_BREAKDOWN = r"""
import json, sys, time
t0 = time.perf_counter()
import matplotlib.figure
import smarthand.cli.main as main
import smarthand.cli.reproduce as r
from smarthand.control import gains
from smarthand.simulation import grid, preparation
t_imports = time.perf_counter() - t0
spent = {}
first = {}

def timed(name, fn):
    def wrapper(*args, **kwargs):
        first.setdefault(name, (args, kwargs))
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - start
    return wrapper

study = r.run_study
for name, attr in (("scenario: read and validate", "scenario_from_args"), ("scenario: read and validate", "check_ik"),
                   ("LQR checks (warnings)", "lqr_warnings"), ("study", "run_study"), ("runs: CSV text", "csv_text"),
                   ("figures: drawing", "_paper_figures"), ("figures: drawing", "_hand_figures"),
                   ("report.html", "write_report")):
    setattr(r, attr, timed(name, getattr(r, attr)))
matplotlib.figure.Figure.savefig = timed("figures: PNG encoding", matplotlib.figure.Figure.savefig)
start = time.perf_counter()
code = main.main(sys.argv[1:])
t_command = time.perf_counter() - start
for memo in (preparation._reference, gains._riccati, preparation._memo_loop, grid.step_grid):
    memo.cache_clear()
args, kwargs = first["study"]
start = time.perf_counter()
study(*args, **{**kwargs, "progress": None})
runs = time.perf_counter() - start
spent["study: the runs (timed again in the same process, preparation memos emptied)"] = runs
spent["study: first call only (compiled code loaded from the cache, imports on first use)"] = spent.pop("study") - runs
spent["the rest of the command (output directory, printing; by difference)"] = t_command - sum(spent.values())
spent["imports (smarthand's CLI, NumPy, Numba, Matplotlib)"] = t_imports
print(json.dumps({"code": code, "spent": spent}))
"""


def warm_breakdown(out: Path, env: dict[str, str]) -> dict[str, float]:
    """Where a warm compiled `smarthand reproduce` spends its wall time [s], stage by stage (see `_BREAKDOWN`)."""
    import json

    cmd = [sys.executable, "-c", _BREAKDOWN, "reproduce", "--out", str(out), "--force"]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"the reproduce breakdown failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    if result["code"] != 0:
        raise RuntimeError(f"the reproduce breakdown's command exited with {result['code']}")
    blank = [sys.executable, "-c", "pass"]
    interpreter, _ = median_time(lambda: subprocess.run(blank, env=env, check=True), repeats=5)
    return {"interpreter (python -c pass)": interpreter, **result["spent"]}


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
                spent = warm_breakdown(tmp / route / "out2", env)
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
