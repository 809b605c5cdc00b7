"""The evolutionary (GA) inverse kinematics: accuracy, limits, seeding."""

import numpy as np
import pytest

from smarthand.analysis.ik_benchmark import held_out_targets
from smarthand.kinematics import forward_kinematics, inverse_kinematics
from smarthand.models import paper_index, paper_thumb

GA_POSITION_TOL = 1e-7  # m: the paper's GA figure; differential evolution reaches ~1e-16 m here


@pytest.mark.parametrize("finger", [paper_thumb(), paper_index()], ids=["thumb", "index"])
def test_ga_meets_the_paper_figure_within_the_limits(finger):
    q_true, p = held_out_targets(finger, 8, rng=3)
    res = inverse_kinematics(finger, p, method="ga", rng=7)
    assert res.success
    assert np.all(res.position_error < GA_POSITION_TOL)
    assert np.all(finger.within_limits(res.q))
    np.testing.assert_allclose(forward_kinematics(finger, res.q), p, atol=GA_POSITION_TOL)
    np.testing.assert_allclose(res.q, q_true, atol=1e-6)  # unique solution inside the joint limits


def test_ga_is_seeded_and_per_target_independent():
    f = paper_index()
    _, p = held_out_targets(f, 4, rng=11)
    a = inverse_kinematics(f, p, method="ga", rng=5, maxiter=30)
    b = inverse_kinematics(f, p, method="ga", rng=5, maxiter=30)
    np.testing.assert_array_equal(a.q, b.q)
    c = inverse_kinematics(f, p, method="ga", rng=6, maxiter=30)
    assert not np.array_equal(a.q, c.q)


def test_ga_flags_an_unreachable_target():
    res = inverse_kinematics(paper_thumb(), [[0.2, 0.0]], method="ga", rng=0, maxiter=50)
    assert not res.success and not res.reachable[0]
    assert res.position_error[0] > 0.1  # the closest in-limit point is ~0.12 m away
    assert np.all(paper_thumb().within_limits(res.q))  # bounded search: never outside the joint limits
