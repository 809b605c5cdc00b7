"""Models: finger parameters, the paper's presets and scenario files (first stage)."""

from smarthand.models.finger import Finger
from smarthand.models.presets import paper_index, paper_thumb
from smarthand.models.scenario import (
    FingerSetup,
    LQRWeights,
    PathSpec,
    PIDGains,
    Scenario,
    ScenarioError,
)
from smarthand.models.scenario_files import default_scenario, default_scenario_text, load_scenario
from smarthand.models.scenario_validation import scenario_from_dict

__all__ = [
    "Finger",
    "FingerSetup",
    "LQRWeights",
    "PathSpec",
    "PIDGains",
    "Scenario",
    "ScenarioError",
    "default_scenario",
    "default_scenario_text",
    "load_scenario",
    "paper_index",
    "paper_thumb",
    "scenario_from_dict",
]
