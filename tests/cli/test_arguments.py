"""From the command line to the library's inputs: one scenario loader for every command, ``--preset`` honoured."""

import argparse

import pytest

from smarthand import SmarthandError
from smarthand.cli.arguments import check_finger, scenario_from_args
from smarthand.models import load_scenario


def test_the_scenario_is_config_over_preset_where_the_command_has_a_preset(tmp_path):
    cfg = tmp_path / "short.toml"
    cfg.write_text("[simulation]\ntf = 1.5\n")
    realistic = scenario_from_args(argparse.Namespace(config=str(cfg), preset="realistic"))
    assert realistic == load_scenario(cfg, preset="realistic") and realistic.tf == 1.5
    assert (
        realistic.conditions.actuator.torque_limit
        == load_scenario(None, preset="realistic").conditions.actuator.torque_limit
    )
    # a command without --preset runs the paper's scenario under its --config
    paper = scenario_from_args(argparse.Namespace(config=str(cfg)))
    assert paper == load_scenario(cfg) and paper != realistic
    assert scenario_from_args(argparse.Namespace(config=None)) == load_scenario(None)


def test_a_finger_the_scenario_lacks_is_refused():
    scenario = load_scenario(None)
    check_finger(scenario, "thumb")
    with pytest.raises(SmarthandError, match=r"--finger must be one of \['index', 'thumb'\], got 'pinky'"):
        check_finger(scenario, "pinky")
