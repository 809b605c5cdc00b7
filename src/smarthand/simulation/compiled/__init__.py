"""The compiled simulation engine: fixed-step RK4 closed loops in Numba, single runs and parallel batches."""

from smarthand.simulation.compiled.engine import (
    COMPILED_CONTROLLERS,
    SAMPLING_MODES,
    BatchResult,
    BatchRun,
    CompiledOuterLoop,
    StepGrid,
    lqr_riccati_fast,
    perturbed_runs,
    register_compiled_controller,
    simulate_batch,
    simulate_compiled,
    step_grid,
)

__all__ = [
    "COMPILED_CONTROLLERS",
    "SAMPLING_MODES",
    "BatchResult",
    "BatchRun",
    "CompiledOuterLoop",
    "StepGrid",
    "lqr_riccati_fast",
    "perturbed_runs",
    "register_compiled_controller",
    "simulate_batch",
    "simulate_compiled",
    "step_grid",
]
