"""The scenario's ``[mujoco]`` table and grasped square: the contact plant's options as scenario options.

* The defaults are `MujocoSettings()`'s on every preset (the values each default's docstring argues for).
* An override in a scenario mapping reaches the compiled MuJoCo model (``opt.timestep``, ``opt.impratio``,
  ``opt.noslip_iterations``, the cone), and the scenario differs from the default by value.
* Bad values and unknown keys are refused, each problem a line naming ``mujoco.<key>``.
* The square's mass and friction (``figures.object_mass``, ``object_friction``) are the grasp's default object's.
"""

from __future__ import annotations

import pytest

from smarthand.models import load_scenario
from smarthand.models.mjcf import MujocoSettings
from smarthand.models.scenario import ScenarioError
from smarthand.models.scenario_files import scenario_from_mapping


@pytest.mark.parametrize("preset", ["paper", "realistic", "five-finger", "anatomical"])
def test_the_defaults_are_mujoco_settings_defaults(preset):
    assert load_scenario(None, preset=preset).mujoco == MujocoSettings()


def test_an_override_reaches_the_plant():
    pytest.importorskip("mujoco")
    from smarthand.simulation.contact import MujocoPlant

    table = {"timestep": 0.002, "impratio": 5.0, "noslip_iterations": 3, "cone": "pyramidal"}
    scenario = scenario_from_mapping({"mujoco": table})
    assert scenario.mujoco == MujocoSettings(**table) and scenario != load_scenario(None)
    opt = MujocoPlant(scenario, ["thumb", "index"]).model.opt
    assert (opt.timestep, opt.impratio, opt.noslip_iterations, int(opt.cone)) == (0.002, 5.0, 3, 0)  # 0: pyramidal


@pytest.mark.parametrize(
    "table, lines",
    [
        ({"impratio": -1}, ["mujoco.impratio: must be > 0, got -1"]),
        ({"cone": "round"}, ["mujoco.cone: must be one of ['elliptic', 'pyramidal'], got 'round'"]),
        ({"coupling_solref": [1.0]}, ["mujoco.coupling_solref: must have 2 entries, got 1"]),
        ({"timestep": "a", "margin": -1.0}, ["mujoco.timestep: must be a number, got 'a'",
                                             "mujoco.margin: must be >= 0, got -1.0"]),
        ({"foo": 1}, ["mujoco.foo: unknown key; expected one of"]),
    ],
)  # fmt: skip
def test_bad_mujoco_options_are_refused_by_key(table, lines):
    with pytest.raises(ScenarioError) as info:
        scenario_from_mapping({"mujoco": table})
    text = str(info.value)
    assert all(line in text for line in lines), text


def test_the_square_grasped_is_the_scenarios():
    from smarthand.simulation.contact.grasp import default_grasp_object

    plain = default_grasp_object(load_scenario(None))
    assert (plain.mass, plain.friction, plain.size) == (0.01, 1.0, (0.01, 0.01, 0.01))
    heavy = default_grasp_object(scenario_from_mapping({"figures": {"object_mass": 0.05, "object_friction": 0.4}}))
    assert (heavy.mass, heavy.friction) == (0.05, 0.4)
    with pytest.raises(ScenarioError, match=r"figures\.object_mass: must be > 0, got 0"):
        scenario_from_mapping({"figures": {"object_mass": 0}})
