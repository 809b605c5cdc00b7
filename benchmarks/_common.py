"""Shared helpers of the benchmarks: timing by medians of repeats, the machine, the result rows."""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.metadata import version


@dataclass
class Row:
    """One benchmark figure with its target and its baseline measured in the same run."""

    name: str
    figure: float
    unit: str
    target: str = ""
    met: bool | None = None
    baseline_name: str = ""
    baseline: float | None = None
    higher_is_better: bool = False
    note: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def ratio(self) -> float | None:
        """How many times better than the baseline (> 1 is better)."""
        if self.baseline is None or self.figure == 0 or self.baseline == 0:
            return None
        return self.figure / self.baseline if self.higher_is_better else self.baseline / self.figure

    def line(self) -> str:
        status = {True: "met", False: "NOT met", None: "-"}[self.met]
        base = ""
        if self.baseline is not None:
            base = f" | baseline {self.baseline_name}: {fmt(self.baseline)} {self.unit} -> {self.ratio:.3g}x"
        return f"{self.name}: {fmt(self.figure)} {self.unit} [target {self.target or '-'}: {status}]{base}"


def fmt(v: float) -> str:
    if v == 0 or 1e-3 <= abs(v) < 1e5:
        return f"{v:.4g}"
    return f"{v:.3g}"


def forget_preparation() -> None:
    """Forget every memo of a run's preparation, so that the next call pays for all of it, as on a new scenario.

    What depends on the scenario's motion, horizon and weights: the references, the Riccati solutions, the
    linearized loops (the step check) and the step grids. What stays is what belongs to the model, as the
    compiled code does: the kernels loaded once per process and each finger's constant arrays (the Newton IK's
    coupling and starts, the torque bound: about 0.25 ms for the index the first time; `forget_models` forgets them).
    """
    from smarthand.control import gains
    from smarthand.simulation import grid, preparation

    for memo in (preparation._reference, gains._riccati, preparation._memo_loop, grid.step_grid):
        memo.cache_clear()


def forget_models() -> None:
    """`forget_preparation`, and each finger's constant arrays (a first call on a finger never seen)."""
    from smarthand.dynamics import torque_bound
    from smarthand.kinematics import differential
    from smarthand.kinematics.ik import newton

    forget_preparation()
    memos = (newton._constants, newton._starts, newton._own_arrays, differential._coupling, torque_bound._constants)
    for memo in memos:
        memo.cache_clear()


# A command of the `smarthand` program in a fresh Python, its stages timed from inside (JSON on the last line).
_STAGES = r"""
import importlib, json, sys, time
t0 = time.perf_counter()
spec = json.loads(sys.argv[1])
sys.path.insert(0, spec["here"])
import smarthand.cli.main as main
from _common import forget_preparation
modules = {name: importlib.import_module(name) for name in spec["modules"]}
t_imports = time.perf_counter() - t0
spent, first, originals = {}, {}, {}

def timed(label, fn):
    def wrapper(*args, **kwargs):
        first.setdefault(label, (args, kwargs))
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[label] = spent.get(label, 0.0) + time.perf_counter() - start
    return wrapper

for label, module, path in spec["stages"]:
    *owner, attr = path.split(".")
    holder = modules[module]
    for part in owner:
        holder = getattr(holder, part)
    originals.setdefault(label, getattr(holder, attr))
    setattr(holder, attr, timed(label, getattr(holder, attr)))
start = time.perf_counter()
code = main.main(spec["argv"])
t_command = time.perf_counter() - start
label = spec["repeat"]
args, kwargs = first[label]
forget_preparation()
start = time.perf_counter()
originals[label](*args, **({**kwargs, "progress": None} if "progress" in kwargs else kwargs))
again = time.perf_counter() - start
once = spent.pop(label) - again
rest = t_command - once - again - sum(spent.values())
print(json.dumps({"code": code, "imports": t_imports, "spent": spent, "again": again, "once": once, "rest": rest}))
"""


def command_stages(
    argv: list[str], stages: list[tuple[str, str, str]], *, repeat: str, env: dict[str, str]
) -> dict[str, float]:
    """Where a `smarthand` command spends its wall time [s]: its stages timed from inside a fresh Python.

    `stages` are ``(label, module, attribute)``: each function is wrapped to add its time to its label (the
    module is imported first: its import counts as the command's). The stage labelled `repeat` (the runs) is
    called again in the same process with every preparation memo emptied: that time is "the work", the
    difference is what only its first call pays (loading the compiled code from the cache, imports on first
    use, and each finger's constant arrays). The repeat also pays what an earlier stage had memoised for it
    (the LQR checks' Riccati solve, about 0.5 ms a finger), so "the work" is that much larger and "first call
    only" that much smaller than in the command. Also: the interpreter's start and exit, the imports, and the
    rest of the command by difference. The values add up to the command's wall time in that process, the
    repeat left out.
    """
    import json
    import sys

    spec = {
        "here": os.path.dirname(os.path.abspath(__file__)),
        "argv": argv,
        "modules": sorted({m for _, m, _ in stages}),
        "stages": stages,
        "repeat": repeat,
    }
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _STAGES, json.dumps(spec)], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"smarthand {argv[0]} with timed stages failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    if result["code"] != 0:
        raise RuntimeError(f"smarthand {argv[0]} with timed stages exited with {result['code']}")
    timed = result["imports"] + result["once"] + 2 * result["again"] + result["rest"] + sum(result["spent"].values())
    return {
        "interpreter start and exit (the wall time less what was timed inside)": wall - timed,
        "imports (the command's modules and those of its timed stages)": result["imports"],
        **result["spent"],
        f"{repeat}: the work (timed again in the same process, preparation memos emptied)": result["again"],
        f"{repeat}: first call only (compiled code loaded from the cache, imports on first use)": result["once"],
        "the rest of the command (by difference)": result["rest"],
    }


def median_time(fn: Callable[[], object], *, repeats: int, warmup: int = 1) -> tuple[float, list[float]]:
    """Median wall time [s] of `repeats` calls of `fn` after `warmup` untimed calls, and all the times."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), times


def machine() -> dict[str, str]:
    """CPU model, core count, load, and the versions that matter."""
    model = platform.processor() or "unknown"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    info = {
        "cpu": model,
        "cores": str(os.cpu_count()),
        "load average (1, 5, 15 min)": ", ".join(f"{x:.2f}" for x in load),
        "python": platform.python_version(),
    }
    for dist in ("numpy", "scipy", "sympy", "numba", "llvmlite"):
        info[dist] = version(dist)
    return info


def steal_fraction(seconds: float = 2.0) -> float:
    """Fraction of the machine's CPU time used by others while this process sleeps `seconds` (Linux)."""
    try:

        def busy() -> tuple[int, int]:
            with open("/proc/stat") as fh:
                vals = [int(v) for v in fh.readline().split()[1:]]
            idle = vals[3] + vals[4]
            return sum(vals) - idle, sum(vals)

        b0, t0 = busy()
        time.sleep(seconds)
        b1, t1 = busy()
        return (b1 - b0) / max(1, t1 - t0)
    except OSError:
        return float("nan")


def markdown_table(rows: list[Row]) -> str:
    lines = [
        "| benchmark | figure | target | met | baseline (same run) | ratio | note |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        status = {True: "yes", False: "**no**", None: "-"}[r.met]
        base = f"{r.baseline_name}: {fmt(r.baseline)} {r.unit}" if r.baseline is not None else "-"
        ratio = f"{r.ratio:.3g}x" if r.ratio is not None else "-"
        lines.append(f"| {r.name} | {fmt(r.figure)} {r.unit} | {r.target} | {status} | {base} | {ratio} | {r.note} |")
    return "\n".join(lines)


def standalone(doc: str, run: Callable[[bool], list[Row]], *, quick_help: str = "fewer repeats") -> None:
    """The command line of one benchmark file: ``--quick``, then the machine and each row with its note."""
    import argparse

    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=quick_help)
    args = parser.parse_args()
    for k, v in machine().items():
        print(f"{k}: {v}")
    for row in run(args.quick):
        print(row.line())
        if row.note:
            print(f"    {row.note}")
