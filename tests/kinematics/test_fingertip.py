"""`FingertipKinematics` against the kinematics stage: the fingertip and its Jacobian equal `fingertip_position`
and `fingertip_jacobian` to 1e-15 on every preset hand's fingers and on random chains with rotated placements."""

from __future__ import annotations

import numpy as np

from smarthand.kinematics.fingertip import FingertipKinematics
from smarthand.kinematics.spatial import fingertip_jacobian, fingertip_position
from smarthand.models import load_scenario
from smarthand.models.hand_presets import scenario_hand
from spatial_chains import random_finger


def test_fingertip_kinematics_equal_the_kinematics_stage():
    rng = np.random.default_rng(11)
    chains = [
        f for preset in ("paper", "anatomical") for f in scenario_hand(load_scenario(None, preset=preset)).fingers
    ]
    chains += [random_finger(rng, n) for n in (1, 3, 5)]  # rotated placements (the presets' have none), any axes
    for finger in chains:
        fast = FingertipKinematics(finger)
        for _ in range(5):
            q = rng.uniform(-1.5, 1.5, finger.n_joints)
            x, J = fast.evaluate(q)
            assert np.abs(x - fingertip_position(finger, q)).max() <= 1e-15
            assert np.abs(J - fingertip_jacobian(finger, q)).max() <= 1e-15
