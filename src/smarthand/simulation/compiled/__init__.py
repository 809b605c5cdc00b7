"""The compiled simulation engine: fixed-step RK4 closed loops in Numba, single runs and parallel batches.

``single`` (one run, `simulate_compiled`), ``batch`` (`simulate_batch`),
``kernel_module`` (the kernels with the generated dynamics bound in),
``layout`` (what the kernels receive, by name) and ``kernels.py`` (the
compiled loops themselves, a template copied into the on-disk cache).
"""

from smarthand.simulation.compiled.batch import BatchResult, BatchRun, RunMetric, simulate_batch
from smarthand.simulation.compiled.single import SAMPLING_MODES, PreparedRun, prepare_run, simulate_compiled
from smarthand.simulation.grid import StepGrid, step_grid

__all__ = [
    "SAMPLING_MODES",
    "BatchResult",
    "BatchRun",
    "PreparedRun",
    "RunMetric",
    "StepGrid",
    "prepare_run",
    "simulate_batch",
    "simulate_compiled",
    "step_grid",
]
