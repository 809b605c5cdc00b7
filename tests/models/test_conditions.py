"""Realistic conditions: the dataclasses, their validation as scenario options, the perturbed plant."""

import math

import pytest

from smarthand._validation import SmarthandError
from smarthand.models.conditions import (
    Actuator,
    Conditions,
    Disturbance,
    ModelError,
    Sampling,
    SensorNoise,
    plant_finger,
)
from smarthand.models.presets import paper_index
from smarthand.models.scenario import ScenarioError
from smarthand.models.scenario_files import default_scenario
from smarthand.models.scenario_validation import scenario_from_dict


def test_paper_scenario_has_ideal_conditions():
    c = default_scenario().conditions
    assert c.ideal
    assert c.actuator.torque_limit == math.inf and c.control.rate == 0.0 and not c.model.active


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"model": {"mass": -1.0}}, r"conditions.model.mass: must be > -1, got -1.0"),
        ({"model": {"com": "x"}}, r"conditions.model.com: must be a number, got 'x'"),
        ({"sensor": {"q_noise": -0.1}}, r"conditions.sensor.q_noise: must be >= 0, got -0.1"),
        ({"sensor": {"seed": -1}}, r"conditions.sensor.seed: must be an integer in \[0, 2\*\*32\), got -1"),
        ({"sensor": {"seed": 2**32}}, r"conditions.sensor.seed: must be an integer in \[0, 2\*\*32\)"),
        ({"actuator": {"torque_limit": 0.0}}, r"conditions.actuator.torque_limit: must be > 0, got 0.0"),
        ({"actuator": {"rate_limit": -math.inf}}, r"conditions.actuator.rate_limit: must be finite or inf, got -inf"),
        ({"disturbance": {"constant": math.nan}}, r"conditions.disturbance.constant: must be finite, got nan"),
        ({"disturbance": {"frequency": -1}}, r"conditions.disturbance.frequency: must be >= 0, got -1"),
        ({"control": {"rate": -5}}, r"conditions.control.rate: must be >= 0, got -5"),
        ({"control": {"delay": 10**400}}, r"conditions.control.delay: must be a finite number, got an integer of 401"),
        ({"sensor": {"q_noise": 1e-3}}, r"conditions.sensor.q_noise: acts on control samples, so it needs sampled"),
        ({"sensor": {"dq_noise": 1e-3}}, r"conditions.sensor.dq_noise: acts on control samples"),
        ({"actuator": {"rate_limit": 1.0}}, r"conditions.actuator.rate_limit: acts on control samples"),
        ({"control": {"delay": 1e-3}}, r"conditions.control.delay: acts on control samples"),
        ({"control": {"rte": 5}}, r"conditions.control.rte: unknown key; did you mean 'rate'\?"),
        ({"control": {"rate": 2e6}}, r"conditions.control.rate: must be at most 1e\+06 Hz, got 2000000.0"),
        ({"model": {"com": 1.5}}, r"conditions.model: makes the plant of finger 'thumb' invalid: `com\[0\]` must lie"),
    ],
)
def test_bad_conditions_are_refused_with_their_key(data, match):
    with pytest.raises(ScenarioError, match=match):
        scenario_from_dict({"conditions": data})


def test_every_bad_condition_is_reported_together():
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"conditions": {"model": {"mass": -2}, "sensor": {"q_noise": -1, "dq_noise": -1}}})
    assert [e.split(":")[0] for e in info.value.errors] == [
        "conditions.model.mass",
        "conditions.sensor.q_noise",
        "conditions.sensor.dq_noise",
    ]


def test_conditions_dataclasses_validate_for_api_users():
    with pytest.raises(SmarthandError, match="conditions.sensor.q_noise: acts on control samples"):
        Conditions(sensor=SensorNoise(q_noise=1e-3))
    Conditions(sensor=SensorNoise(q_noise=1e-3), control=Sampling(rate=100.0))  # fine with sampling
    with pytest.raises(SmarthandError, match=r"conditions.actuator.torque_limit: must be > 0, got -1"):
        Actuator(torque_limit=-1)
    assert Disturbance(constant=1).constant == 1.0 and isinstance(Disturbance(constant=1).constant, float)
    assert Sampling(rate=0).period == 0.0 and Sampling(rate=250).period == 0.004


def test_plant_finger_scales_every_link_parameter():
    f = paper_index()
    p = plant_finger(f, ModelError(mass=0.2, inertia=-0.1, length=0.05, com=0.05))
    for a, b, k in ((p.masses, f.masses, 1.2), (p.inertias, f.inertias, 0.9), (p.lengths, f.lengths, 1.05)):
        assert a == pytest.approx(tuple(k * v for v in b), rel=1e-15)
    assert p.com == pytest.approx(tuple(1.05 * v for v in f.com), rel=1e-15)
    assert p.coupling == f.coupling and p.joint_limits == f.joint_limits and p.base == f.base
    assert plant_finger(f, ModelError()) == f
