"""Analysis: tracking metrics of closed-loop runs and the paper's controller comparison."""

from smarthand.analysis.metrics import METRIC_NAMES, Metrics, settling_time, tracking_metrics
from smarthand.analysis.study import StudyResult, run_study, weight_checks

__all__ = ["METRIC_NAMES", "Metrics", "StudyResult", "run_study", "settling_time", "tracking_metrics", "weight_checks"]
