"""Models: finger and hand parameters, the paper's presets, scenario files and URDF (first stage)."""

from smarthand.models.finger import Finger
from smarthand.models.hand_presets import HAND_PRESETS, FingerPreset, HandPreset, load_hand_preset
from smarthand.models.presets import paper_index, paper_thumb
from smarthand.models.scenario import (
    FingerSetup,
    LQRWeights,
    PathSpec,
    PIDGains,
    Scenario,
    ScenarioError,
)
from smarthand.models.scenario_files import (
    default_scenario,
    default_scenario_text,
    load_scenario,
    scenario_from_mapping,
)
from smarthand.models.scenario_validation import scenario_from_dict
from smarthand.models.spatial import Hand, Mount, Palm, SpatialFinger, SpatialJoint, SpatialLink, spatial_from_planar
from smarthand.models.urdf import finger_from_urdf, finger_to_urdf, hand_from_urdf, hand_to_urdf

__all__ = [
    "HAND_PRESETS",
    "Finger",
    "FingerPreset",
    "FingerSetup",
    "Hand",
    "HandPreset",
    "LQRWeights",
    "Mount",
    "Palm",
    "PathSpec",
    "PIDGains",
    "Scenario",
    "ScenarioError",
    "SpatialFinger",
    "SpatialJoint",
    "SpatialLink",
    "default_scenario",
    "default_scenario_text",
    "finger_from_urdf",
    "finger_to_urdf",
    "hand_from_urdf",
    "hand_to_urdf",
    "load_hand_preset",
    "load_scenario",
    "paper_index",
    "paper_thumb",
    "scenario_from_dict",
    "scenario_from_mapping",
    "spatial_from_planar",
]
