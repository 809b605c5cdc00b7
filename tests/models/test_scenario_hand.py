"""Scenarios on a hand: the ``[hand]`` table, the packaged five-finger and anatomical presets.

Oracles: forward kinematics of the hand presets' postures (the presets' paths run between their fingertips),
the paper's rule for the model-free PID gains (paper.toml; it reproduces paper.toml's own values on the
paper's thumb and index), the hand's geometry (gravity through the mount poses).
"""

from __future__ import annotations

import numpy as np
import pytest

from smarthand.dynamics.spatial import spatial_mass_matrix
from smarthand.kinematics.spatial import fingertip_position
from smarthand.models import ScenarioError, default_scenario, load_scenario, scenario_from_dict, scenario_from_mapping
from smarthand.models.hand_presets import load_hand_preset
from smarthand.models.urdf import hand_to_urdf

HANDS = ["five-finger", "anatomical"]


@pytest.mark.parametrize("preset", HANDS)
def test_preset_paths_run_between_the_hand_presets_postures(preset):
    sc, hp = load_scenario(None, preset=preset), load_hand_preset(preset)
    assert list(sc.fingers) == list(hp.finger_names) and sc.hand == hp.hand
    for finger, fp in zip(hp.hand.fingers, hp.fingers):
        setup = sc.fingers[finger.name]
        assert setup.spatial and setup.finger == finger
        assert setup.initial_q == fp.initial
        for point, posture in ((setup.path.start, fp.open), (setup.path.end, fp.closed)):
            # written to 1 nm in the file
            assert np.abs(np.array(point) - fingertip_position(finger, posture)).max() <= 0.5e-9 + 1e-15


@pytest.mark.parametrize("preset", HANDS)
def test_preset_pid_torque_gains_follow_the_papers_rule(preset):
    # kp = 3 w^2 M_jj, ki = w^3 M_jj, kd = 3 w M_jj, w = 20 rad/s, M at the open posture, 3 significant digits
    sc, hp, w = load_scenario(None, preset=preset), load_hand_preset(preset), 20.0
    for finger, fp in zip(hp.hand.fingers, hp.fingers):
        d = np.diag(spatial_mass_matrix(finger, fp.open))
        gains = sc.pid_torque[finger.name]
        for got, factor in ((gains.kp, 3 * w * w), (gains.ki, w**3), (gains.kd, 3 * w)):
            np.testing.assert_allclose(got, factor * d, rtol=5e-3)


def test_the_rule_gives_the_papers_own_gains_on_its_thumb_and_index():
    paper, hand = default_scenario(), load_scenario(None, preset="five-finger")
    for name in ("thumb", "index"):
        assert hand.pid_torque[name] == paper.pid_torque[name]


def test_gravity_points_down_the_world_in_each_fingers_frame():
    sc = load_scenario(None, preset="anatomical")
    hand = sc.hand
    for name, setup in sc.fingers.items():
        np.testing.assert_allclose(sc.gravity_vector(name), hand.finger_gravity(name), rtol=0, atol=1e-12)
        assert abs(np.linalg.norm(setup.gravity_direction) - 1.0) < 1e-15


def test_the_hand_carries_the_scenarios_gravity():
    data = _mapping("five-finger")
    data["simulation"] = {"gravity": 0.0}
    sc = scenario_from_mapping(data)
    assert sc.hand.g == 0.0 and not sc.gravity_vector("middle").any()
    assert abs(np.linalg.norm(sc.fingers["middle"].gravity_direction) - 1.0) < 1e-15


def test_orientation_turns_gravity():
    up = load_scenario(None, preset="five-finger")
    down = scenario_from_mapping(
        {**_mapping("five-finger"), "hand": {"preset": "five-finger", "orientation": "palm_down"}}
    )
    for name in up.fingers:
        np.testing.assert_allclose(down.gravity_vector(name), -up.gravity_vector(name), atol=1e-12)


def _mapping(preset: str) -> dict:
    from smarthand.models.scenario_files import preset_mapping

    return preset_mapping(preset)


def test_a_hand_from_a_urdf_file(tmp_path):
    hp = load_hand_preset("five-finger")
    file = tmp_path / "hand.urdf"
    file.write_text(hand_to_urdf(hp.hand))
    config = tmp_path / "s.toml"
    config.write_text('[hand]\npreset = "five-finger"\nurdf = "hand.urdf"\npalm = "palm"\n')
    sc = load_scenario(config, preset="five-finger")  # relative to the file's directory
    assert sc.hand.fingers == hp.hand.fingers and sc == load_scenario(None, preset="five-finger")


def test_a_urdf_with_other_fingers_is_refused(tmp_path):
    hp = load_hand_preset("paper")
    (tmp_path / "hand.urdf").write_text(hand_to_urdf(hp.hand))
    config = tmp_path / "s.toml"
    config.write_text('[hand]\npreset = "five-finger"\nurdf = "hand.urdf"\n')
    with pytest.raises(ScenarioError, match=r"^hand\.urdf: ") as info:
        load_scenario(config, preset="five-finger")
    assert len(info.value.errors) == 1


@pytest.mark.parametrize(
    ("hand", "message"),
    [
        ({"preset": "six-finger"}, "hand.preset: must be one of"),
        ({"preset": "five-finger", "wrist": 1}, "hand.wrist: unknown key"),
        ({"preset": "five-finger", "orientation": "upside"}, "hand.orientation: must be one of"),
        ({"preset": "five-finger", "urdf": "missing.urdf"}, "hand.urdf: cannot read 'missing.urdf'"),
        ("five-finger", "hand: must be a table"),
    ],
)
def test_bad_hand_tables_are_refused_in_one_line(hand, message):
    with pytest.raises(ScenarioError, match=message) as info:
        scenario_from_mapping({**_mapping("five-finger"), "hand": hand})
    assert len(info.value.errors) == 1 and "\n" not in str(info.value)


def test_a_hand_finger_takes_no_planar_geometry_and_needs_its_path():
    data = _mapping("five-finger")
    data["fingers"]["middle"]["lengths"] = [0.04, 0.04, 0.03]
    del data["fingers"]["ring"]["trajectory"]["start"]
    with pytest.raises(ScenarioError) as info:
        scenario_from_mapping(data)
    text = "\n".join(info.value.errors)
    assert "fingers.middle.lengths: unknown key" in text
    assert "fingers.ring.trajectory.start: must be a list of numbers, got None" in text


def test_hybrid_anfis_is_refused_on_a_hand():
    data = _mapping("anatomical")
    data["ik"]["hybrid"] = "anfis"
    with pytest.raises(ScenarioError, match="ik.hybrid: the hybrid"):
        scenario_from_mapping(data)


def test_the_low_level_builder_sends_hands_to_the_front():
    with pytest.raises(ScenarioError, match="scenario_from_mapping"):
        scenario_from_dict(_mapping("five-finger"))


def test_scenario_round_trips_through_its_raw_mapping():
    sc = load_scenario(None, preset="anatomical")
    assert scenario_from_mapping(sc.raw) == sc


def test_a_relative_urdf_is_recorded_where_it_was_found(tmp_path, monkeypatch):
    hp = load_hand_preset("five-finger")
    (tmp_path / "d1").mkdir()
    (tmp_path / "d1" / "hand.urdf").write_text(hand_to_urdf(hp.hand))
    config = tmp_path / "d1" / "s.toml"
    config.write_text('[hand]\npreset = "five-finger"\nurdf = "hand.urdf"\n')
    monkeypatch.chdir(tmp_path)  # elsewhere: the record must still rebuild the scenario
    sc = load_scenario(config, preset="five-finger")
    assert scenario_from_mapping(sc.raw) == sc


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace('<child link="thumb_link2" />', '<child link="nope" />', 1),
         r"^hand\.urdf: joint '.*' names child link 'nope', which the URDF does not have$"),
        (lambda t: t, r"^hand\.palm: link 'wrist' is not a link of the URDF"),
    ],
)  # fmt: skip
def test_urdf_problems_are_one_line_naming_the_key(tmp_path, edit, message):
    text = hand_to_urdf(load_hand_preset("five-finger").hand)
    assert '<child link="thumb_link2" />' in text
    (tmp_path / "hand.urdf").write_text(edit(text))
    palm = "wrist" if "palm" in message else "palm"
    (tmp_path / "s.toml").write_text(f'[hand]\npreset = "five-finger"\nurdf = "hand.urdf"\npalm = "{palm}"\n')
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(tmp_path / "s.toml", preset="five-finger")
    assert len(info.value.errors) == 1


def test_a_urdf_hand_with_the_wrong_fingers_names_them(tmp_path):
    (tmp_path / "hand.urdf").write_text(hand_to_urdf(load_hand_preset("paper").hand))
    (tmp_path / "s.toml").write_text('[hand]\npreset = "five-finger"\nurdf = "hand.urdf"\n')
    with pytest.raises(ScenarioError, match=r"^hand\.urdf: the hand at link 'palm' has fingers \(name, joints\) "
                       r"\[\('thumb', 2\), \('index', 3\)\]; preset 'five-finger' needs \[\('thumb', 2\)"):  # fmt: skip
        load_scenario(tmp_path / "s.toml", preset="five-finger")


def test_the_anfis_is_refused_on_a_hands_finger():
    data = _mapping("five-finger")
    data["fingers"]["ring"]["ik"] = "anfis"
    with pytest.raises(ScenarioError, match=r"^fingers\.ring\.ik: the ANFIS inverse kinematics is not available"):
        scenario_from_mapping(data)
