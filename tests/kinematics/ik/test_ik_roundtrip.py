"""Random reachable targets round-trip through every registered inverse-kinematics method.

Oracle: forward kinematics. A target is made reachable by construction, ``p = FK(q)`` with ``q`` drawn inside
the joint-limited box of a paper finger; every method that applies must return joint angles inside the limits
whose fingertip lands on ``p``, and say so in its result (``reachable``, ``success``).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarthand.kinematics import IK_METHODS, forward_kinematics, make_ik_solver
from smarthand.models import paper_index, paper_thumb

FINGERS = {"thumb": paper_thumb(), "index": paper_index()}

#: Fingertip tolerance [m] per method: the exact methods to 1e-9 m (their `reachable` tolerance); the GA on a
#: small budget to 1e-7 m; the ANFIS (an approximator, default tolerance 1e-4 m) to 1e-6 m.
POSITION_ATOL = {"analytic": 1e-9, "newton": 1e-9, "ga": 1e-7, "anfis": 1e-6}
#: Joint-limit slack [rad] for the approximator: an ANFIS answer on the boundary of the box may fall outside
#: it by its own approximation error (1e-8 rad was seen at the corners of the index finger's box).
LIMIT_SLACK = {"anfis": 1e-6}
GA_OPTIONS = {"maxiter": 100, "popsize": 10, "rng": 0}


def _applies(method: str, finger) -> bool:
    return method != "analytic" or (finger.n_joints == 2 and finger.n_independent == 2)


CASES = [(m, name) for m in sorted(IK_METHODS) for name, f in FINGERS.items() if _applies(m, f)]


def test_every_registered_method_is_covered():
    # a method registered later must be added to POSITION_ATOL, so that it gets a tolerance and a run here
    assert set(IK_METHODS) <= set(POSITION_ATOL)


@pytest.fixture(scope="module")
def solvers():
    """One solver per (method, finger), the ANFIS trained once per finger (about 0.3 s each)."""
    out = {}
    for method, name in CASES:
        opts = GA_OPTIONS if method == "ga" else {}
        out[method, name] = make_ik_solver(method, FINGERS[name], **opts)
    return out


#: Margin [rad] that keeps "interior" configurations off the joint limits (where the straight finger is singular).
INTERIOR = 1e-6


def reachable_configurations(finger, max_size: int, *, where: str = "anywhere"):
    """Batches of joint angles in the joint-limited box: ``"interior"``, on an ``"edge"``, or ``"anywhere"``."""
    box = finger.independent_limits
    if where == "interior":
        coord = [st.floats(lo + INTERIOR, hi - INTERIOR) for lo, hi in box]
    else:
        coord = [st.one_of(st.sampled_from([lo, hi, 0.5 * (lo + hi)]), st.floats(lo, hi)) for lo, hi in box]
    theta = st.tuples(*coord).map(np.array)
    if where == "edge":  # one coordinate on a bound, the other anywhere along it
        theta = st.tuples(theta, st.integers(0, len(box) - 1), st.integers(0, 1)).map(
            lambda t: np.where(np.arange(len(box)) == t[1], box[t[1], t[2]], t[0])
        )
    S = finger.coupling_matrix
    return st.lists(theta, min_size=1, max_size=max_size).map(lambda rows: np.array(rows) @ S.T)


def _check_round_trip(solver, finger, method, q_true):
    targets = forward_kinematics(finger, q_true)
    res = solver.solve(targets)
    assert res.q.shape == q_true.shape and res.method == method
    assert np.all(np.isfinite(res.q))
    miss = np.linalg.norm(forward_kinematics(finger, res.q) - targets, axis=-1)
    np.testing.assert_allclose(res.position_error, miss, rtol=1e-9, atol=1e-15)  # the result measures itself
    assert miss.max() <= POSITION_ATOL[method], f"{method}: missed by {miss.max():.3g} m at q = {q_true.tolist()}"
    slack = LIMIT_SLACK.get(method, 0.0)
    lim = finger.limits_array
    assert np.all(res.q >= lim[:, 0] - slack - 1e-9) and np.all(res.q <= lim[:, 1] + slack + 1e-9), res.q.tolist()
    np.testing.assert_allclose(res.q, res.q @ np.linalg.pinv(finger.coupling_matrix).T @ finger.coupling_matrix.T)
    if method in ("analytic", "newton"):
        assert res.reachable.all() and res.success, res.message


EXACT = [c for c in CASES if c[0] in ("analytic", "newton")]


@pytest.mark.parametrize(("method", "name"), EXACT)
@settings(derandomize=True, deadline=None, max_examples=100)
@given(data=st.data())
def test_exact_methods_round_trip_inside_the_box(solvers, method, name, data):
    finger = FINGERS[name]
    q = data.draw(reachable_configurations(finger, max_size=8, where="interior"), label="q")
    _check_round_trip(solvers[method, name], finger, method, q)


@pytest.mark.parametrize(("method", "name"), EXACT)
@settings(derandomize=True, deadline=None, max_examples=40)
@given(data=st.data())
def test_exact_methods_round_trip_on_the_joint_limits(solvers, method, name, data):
    # on an edge of the box a joint sits on its limit; on the q2 = 0 edge the finger is straight (singular J)
    finger = FINGERS[name]
    q = data.draw(reachable_configurations(finger, max_size=4, where="edge"), label="q")
    _check_round_trip(solvers[method, name], finger, method, q)


@pytest.mark.parametrize("name", sorted(FINGERS))
@settings(derandomize=True, deadline=None, max_examples=100)
@given(data=st.data())
def test_anfis_round_trips(solvers, name, data):
    finger = FINGERS[name]
    q = data.draw(reachable_configurations(finger, max_size=8), label="q")
    _check_round_trip(solvers["anfis", name], finger, "anfis", q)


@pytest.mark.parametrize("name", sorted(FINGERS))
@settings(derandomize=True, deadline=None, max_examples=10)
@given(data=st.data())
def test_ga_round_trips_on_a_small_budget(solvers, name, data):
    finger = FINGERS[name]
    q = data.draw(reachable_configurations(finger, max_size=1), label="q")
    _check_round_trip(solvers["ga", name], finger, "ga", q)


@pytest.mark.parametrize(("method", "name"), CASES)
def test_the_joint_box_corners_round_trip(solvers, method, name):
    # the corners are where solvers meet the joint limits and, for a straight finger, a singular Jacobian
    finger = FINGERS[name]
    (a0, a1), (b0, b1) = finger.independent_limits
    theta = np.array([[a0, b0], [a0, b1], [a1, b0], [a1, b1]])
    _check_round_trip(solvers[method, name], finger, method, theta @ finger.coupling_matrix.T)
