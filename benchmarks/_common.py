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
    coupling and starts, the torque bound, about 0.1 ms per finger the first time: `forget_models` forgets them too).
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
    for memo in (newton._constants, newton._starts, newton._own_arrays, differential._coupling, torque_bound._constants):
        memo.cache_clear()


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
    """The command line of one benchmark file: ``--quick``, then the machine and each row."""
    import argparse

    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=quick_help)
    args = parser.parse_args()
    for k, v in machine().items():
        print(f"{k}: {v}")
    for row in run(args.quick):
        print(row.line())
