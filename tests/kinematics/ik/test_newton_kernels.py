"""Tests of the compiled Newton path solve (`newton_kernels.newton_nodes`, behind `NewtonIK.solve_path`).

Oracles: the NumPy route of `solve_path` (the compiled call switched off), forward kinematics at the solutions,
and the error of a path leaving the workspace.
"""

from __future__ import annotations

import numpy as np
import pytest

from smarthand import default_scenario, paper_index, paper_thumb
from smarthand.kinematics import forward_kinematics
from smarthand.kinematics.ik.newton import NewtonIK
from smarthand.kinematics.reference import PathOutsideWorkspaceError, joint_reference
from smarthand.trajectory import cubic_trajectory

FINGERS = [pytest.param(paper_thumb(), id="thumb"), pytest.param(paper_index(), id="index")]


def _paper_path(name):
    sc = default_scenario()
    p = sc.fingers[name].path
    path = cubic_trajectory(sc.t0, p.start, p.start_velocity, sc.tf, p.end, p.end_velocity)
    return path.evaluate(np.linspace(sc.t0, sc.tf, 401))[0]


def _numpy_route(solver, targets, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(NewtonIK, "_compiled_path", lambda self, targets: None)
        return solver.solve_path(targets)


@pytest.mark.parametrize("f", FINGERS)
def test_compiled_path_equals_the_numpy_route_and_reaches_every_node(f, monkeypatch):
    targets = _paper_path(f.name)
    solver = NewtonIK(f)
    fast = solver._compiled_path(np.ascontiguousarray(targets))
    assert fast is not None  # the paper's paths need no re-convergence
    slow = _numpy_route(solver, targets, monkeypatch)
    # the round trip through pinv(S) may differ by an ulp (a BLAS product against a loop)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(fast.position_error, slow.position_error, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(fast.reachable, slow.reachable)
    np.testing.assert_array_equal(fast.within_limits, slow.within_limits)
    assert (fast.success, fast.message, fast.method, fast.tolerance) == (
        slow.success, slow.message, slow.method, slow.tolerance,
    )  # fmt: skip
    # FK o IK = id at the nodes, within the limits
    np.testing.assert_allclose(forward_kinematics(f, fast.q), targets, rtol=0, atol=1e-12)
    assert np.all(f.within_limits(fast.q))
    assert solver.solve_path(targets).q.tobytes() == fast.q.tobytes()


@pytest.mark.parametrize("f", FINGERS)
def test_a_single_target_path(f, monkeypatch):
    targets = _paper_path(f.name)[200:201]
    solver = NewtonIK(f)
    fast = solver.solve_path(targets)
    slow = _numpy_route(solver, targets, monkeypatch)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-15)
    assert fast.success and slow.success


def test_a_path_through_a_joint_limit_corner_takes_the_numpy_route(monkeypatch):
    # the straight thumb (q = 0, a corner of its box): Newton stops nominally outside and `_wrapped` clips it
    f = paper_thumb()
    q = np.stack([np.zeros(5), np.linspace(-0.4, 0.0, 5)], axis=-1)
    targets = forward_kinematics(f, q)
    solver = NewtonIK(f)
    assert solver._compiled_path(np.ascontiguousarray(targets)) is None
    r = solver.solve_path(targets)
    slow = _numpy_route(solver, targets, monkeypatch)
    np.testing.assert_array_equal(r.q, slow.q)
    np.testing.assert_array_equal(r.reachable, slow.reachable)


def test_a_path_leaving_the_workspace_is_reported_with_its_first_point_outside():
    f = paper_index()
    start = _paper_path("index")[0]
    base = np.asarray(f.base)
    far = base + 3.0 * (start - base)  # beyond the reach
    path = cubic_trajectory(0.0, start, (0.0, 0.0), 1.0, far, (0.0, 0.0))
    r = NewtonIK(f).solve_path(path.evaluate(np.linspace(0.0, 1.0, 51))[0])
    assert not r.success and r.reachable[0] and not r.reachable[-1]
    with pytest.raises(PathOutsideWorkspaceError, match=r"leaves the joint-limited workspace at t = [0-9.]+ s, p = \["):
        joint_reference(f, path, method="newton", grid=51)


def test_the_compiled_reference_nodes_equal_the_numpy_route(monkeypatch):
    f = paper_index()
    sc = default_scenario()
    p = sc.fingers["index"].path
    path = cubic_trajectory(sc.t0, p.start, p.start_velocity, sc.tf, p.end, p.end_velocity)
    fast = joint_reference(f, path)
    with monkeypatch.context() as m:
        m.setattr(NewtonIK, "_compiled_path", lambda self, targets: None)
        slow = joint_reference(f, path)
    for name in ("q_nodes", "dq_nodes", "ddq_nodes"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-14)
