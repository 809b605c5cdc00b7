"""Analysis: what is computed from closed loops.

``study`` (the paper's controller comparison), ``tuning`` (GA-tuned PID gains,
a tuned scenario), ``robustness`` (Monte Carlo over perturbed plants, the worst
runs again), ``sweep`` (gain sweeps and their best point), ``tables`` (the tidy
`Table`, summaries over runs), ``batches`` (many runs in chunks, locally or on
Dask) and ``ik_benchmark``. The tracking metrics are those of
`smarthand.simulation.metrics`, re-exported here.
"""

from smarthand.analysis.batches import merge_batches, run_batches
from smarthand.analysis.robustness import (
    PLANT_PARAMETERS,
    Perturbation,
    RobustnessResult,
    WorstRun,
    perturbed_plants,
    perturbed_runs,
    robustness_study,
    time_scaled,
    worst_runs,
)
from smarthand.analysis.study import StudyResult, run_study, weight_checks
from smarthand.analysis.sweep import SWEEP_PARAMETERS, SweepResult, best_points, gain_sweep
from smarthand.analysis.tables import SUMMARY_METRICS, Table, metric_columns, summarize, worst_joint
from smarthand.simulation.metrics import METRIC_NAMES, Metrics, settling_time, tracking_metrics

__all__ = [
    "METRIC_NAMES",
    "PLANT_PARAMETERS",
    "SUMMARY_METRICS",
    "SWEEP_PARAMETERS",
    "Metrics",
    "Perturbation",
    "RobustnessResult",
    "StudyResult",
    "SweepResult",
    "Table",
    "WorstRun",
    "best_points",
    "gain_sweep",
    "merge_batches",
    "metric_columns",
    "perturbed_plants",
    "perturbed_runs",
    "robustness_study",
    "run_batches",
    "run_study",
    "settling_time",
    "summarize",
    "time_scaled",
    "tracking_metrics",
    "weight_checks",
    "worst_joint",
    "worst_runs",
]
