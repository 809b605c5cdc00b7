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


@pytest.mark.parametrize("finger", [paper_thumb(), paper_index()], ids=["thumb", "index"])
def test_ga_answer_does_not_depend_on_the_neighbours(finger):
    # a small budget leaves each answer short of convergence, where it still shows which seed produced it
    _, p = held_out_targets(finger, 4, rng=11)
    alone = np.vstack([inverse_kinematics(finger, t, method="ga", rng=5, maxiter=30).q for t in p])
    for order in ([0, 1, 2, 3], [3, 2, 1, 0], [2, 0, 3, 1], [1, 1, 0]):
        batch = inverse_kinematics(finger, p[order], method="ga", rng=5, maxiter=30)
        np.testing.assert_array_equal(batch.q, alone[order], err_msg=f"order {order}")


def test_ga_message_names_the_target_that_did_not_converge():
    # with 100 generations the search for the out-of-reach target settles on the boundary, the other does not
    finger = paper_thumb()
    _, p = held_out_targets(finger, 1, rng=3)
    res = inverse_kinematics(finger, [[0.2, 0.0], p[0]], method="ga", rng=0, maxiter=100)
    x, y = p[0]
    assert res.message.endswith(
        f"differential evolution did not converge for 1 target(s) (first: #1, at ({x:.6g}, {y:.6g}) m): "
        "Maximum number of iterations has been exceeded."
    )


def test_ga_flags_an_unreachable_target():
    res = inverse_kinematics(paper_thumb(), [[0.2, 0.0]], method="ga", rng=0, maxiter=50)
    assert not res.success and not res.reachable[0]
    assert res.position_error[0] > 0.1  # the closest in-limit point is ~0.12 m away
    assert np.all(paper_thumb().within_limits(res.q))  # bounded search: never outside the joint limits
