"""Tests of the ANFIS inverse kinematics (the networks themselves: tests/learning).

Oracles: Newton-Raphson solutions as the ground truth; the coupling of the
index finger (q3 = 0.7 q2); seeded determinism; bit-for-bit file round trips
and the finger a saved solver was trained for.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from archives import metadata_with, rewrite
from smarthand import Finger, SmarthandError, paper_index, paper_thumb
from smarthand.kinematics.forward import forward_kinematics
from smarthand.kinematics.ik import inverse_kinematics, make_ik_solver
from smarthand.kinematics.ik.anfis import ANFISIK, IK_TOLERANCE, fit_ik_anfis
from smarthand.kinematics.ik.newton import NewtonIK
from smarthand.learning import ANFISRegressor

#: Held-out fingertip error of the default ANFIS IK [m]. The acceptance criterion is an RMS of 1e-4 m (the
#: paper's figure), our aim 1e-5 m; measured 1e-12 m (thumb) and 2e-10 m (index), so 1e-8 m leaves margin.
IK_RMS = 1e-8
#: Joint angles of the ANFIS IK against Newton-Raphson on the same targets [rad].
IK_Q_ATOL = 1e-6

SMALL_IK = dict(n_mfs=(4, 1), epochs=3, n_train=300)


def _held_out(finger, n=2000, seed=12345):
    box = finger.independent_limits
    theta = np.random.default_rng(seed).uniform(box[:, 0], box[:, 1], size=(n, finger.n_independent))
    return forward_kinematics(finger, theta @ finger.coupling_matrix.T)


# --- inverse kinematics ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def default_solvers():
    return {f.name: fit_ik_anfis(f) for f in (paper_thumb(), paper_index())}


@pytest.mark.parametrize("finger", [paper_thumb(), paper_index()], ids=lambda f: f.name)
def test_ik_reaches_held_out_targets_within_the_limits(default_solvers, finger):
    solver = default_solvers[finger.name]
    targets = _held_out(finger)
    result = solver.solve(targets)
    assert result.method == "anfis" and result.tolerance == IK_TOLERANCE and result.success
    assert np.sqrt(np.mean(result.position_error**2)) <= IK_RMS
    np.testing.assert_allclose(forward_kinematics(finger, result.q), targets, rtol=0, atol=10 * IK_RMS)
    assert finger.within_limits(result.q).all()
    if finger.n_joints == 3:
        np.testing.assert_array_equal(result.q[:, 2], 0.7 * result.q[:, 1])  # q3 = 0.7 q2 (eq. 18)
    newton = NewtonIK(finger).solve(targets)
    assert newton.success
    np.testing.assert_allclose(result.q, newton.q, rtol=0, atol=IK_Q_ATOL)


def test_ik_flags_targets_out_of_reach(default_solvers):
    finger = paper_thumb()
    result = default_solvers["thumb"].solve(np.array([[0.2, 0.0], [0.05, 0.04]]))
    np.testing.assert_array_equal(result.reachable, [False, True])
    assert result.position_error[0] > 0.1 and not result.success and "1 of 2 targets" in result.message
    assert np.all(np.isfinite(result.q)) and result.q.shape == (2, finger.n_joints)


def test_ik_is_registered_and_seeded():
    finger = paper_index()
    solver = make_ik_solver("anfis", finger, **SMALL_IK, rng=3)
    assert isinstance(solver, ANFISIK)
    same = ANFISIK(finger, **SMALL_IK, rng=np.random.default_rng(3))
    other = ANFISIK(finger, **SMALL_IK, rng=4)
    for a, b, c in zip(solver.models, same.models, other.models, strict=True):
        np.testing.assert_array_equal(a.coef_, b.coef_)
        assert not np.array_equal(a.coef_, c.coef_)
    p = forward_kinematics(finger, [0.3, 0.5, 0.35])
    result = inverse_kinematics(finger, p, method="anfis", **SMALL_IK, rng=3)
    np.testing.assert_array_equal(result.q, solver.solve(p[None]).q)


@pytest.mark.parametrize("inputs", ["cartesian", "polar", "stretch"])
def test_ik_input_transforms(inputs):
    finger = paper_thumb()
    calls = []
    solver = ANFISIK(
        finger, inputs=inputs, n_mfs=(3, 3), epochs=2, n_train=300, callback=lambda *a: calls.append(a[:2])
    )
    assert calls == [(0, 0), (0, 1), (1, 0), (1, 1)]
    result = solver.solve(_held_out(finger, n=200))
    assert np.sqrt(np.mean(result.position_error**2)) < 5e-3


def test_ik_direction_is_unwrapped_past_pi():
    finger = paper_index()
    p = forward_kinematics(finger, finger.coupling_matrix @ [np.pi / 2, 1.9])  # direction about 185 deg
    solver = ANFISIK(finger, **SMALL_IK)
    assert solver.features(p[None])[0, 1] > np.pi


def test_ik_save_load_round_trips_and_checks_the_finger(tmp_path):
    thumb = paper_thumb()
    solver = ANFISIK(thumb, **SMALL_IK)
    path = tmp_path / "thumb.npz"
    solver.save(path)
    targets = _held_out(thumb, n=100)
    for loaded in (ANFISIK.load(path, thumb), ANFISIK.load(path)):
        assert loaded.finger == thumb and loaded.inputs == solver.inputs
        np.testing.assert_array_equal(loaded.solve(targets).q, solver.solve(targets).q)
    with pytest.raises(
        SmarthandError,
        match=r"was trained for finger 'thumb', whose kinematic parameters differ from "
        r"those of `finger` 'index' in \['lengths', 'joint_limits', 'coupling'\]",
    ):
        ANFISIK.load(path, paper_index())
    longer = dataclasses.replace(thumb, lengths=(0.04, 0.041))
    with pytest.raises(SmarthandError, match=r"differ from those of `finger` 'thumb' in \['lengths'\]"):
        ANFISIK.load(path, longer)
    heavier = dataclasses.replace(thumb, name="heavy thumb", masses=(0.05, 0.04))  # dynamics only: accepted
    assert ANFISIK.load(path, heavier).finger is heavier
    with pytest.raises(SmarthandError, match=r"holds format 'smarthand-anfis-ik', expected 'smarthand-anfis'"):
        ANFISRegressor.load(path)
    bad = tmp_path / "bad.npz"
    rewrite(path, bad, metadata=metadata_with(path, inputs="spherical"))
    with pytest.raises(SmarthandError, match=r"is corrupt: unknown input transform 'spherical'"):
        ANFISIK.load(bad)
    rewrite(path, bad, metadata=metadata_with(path, phi0=0.5))
    with pytest.raises(SmarthandError, match=r"is corrupt: reference angle 0.5 differs from the finger's"):
        ANFISIK.load(bad)
    rewrite(path, bad, metadata=metadata_with(path, finger=None))
    with pytest.raises(SmarthandError, match=r"is corrupt: missing or invalid entry 'finger'"):
        ANFISIK.load(bad)
    rewrite(path, bad, **{"model1.coef": None})
    with pytest.raises(SmarthandError, match=r"is corrupt: missing or invalid entry 'model1.coef'"):
        ANFISIK.load(bad)
    with pytest.raises(SmarthandError, match=r"holds format 'smarthand-anfis', expected 'smarthand-anfis-ik'"):
        solver.models[0].save(bad)
        ANFISIK.load(bad)


# --- error messages --------------------------------------------------------------------------------


def _coupled_finger():
    # q2 = theta1 + theta2: theta2 is driven by no joint alone, so its box is unbounded
    return Finger(
        name="coupled",
        lengths=(0.04, 0.04),
        masses=(1.0, 1.0),
        inertias=(1.0, 1.0),
        joint_limits=((0.0, 1.0), (0.0, 1.0)),
        coupling=((1.0, 0.0), (1.0, 1.0)),
    )


def _three_free():
    return Finger(
        name="free", lengths=(0.04, 0.04, 0.03), masses=(1.0,) * 3, inertias=(1.0,) * 3, joint_limits=((0.0, 1.0),) * 3
    )


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (
            lambda: ANFISIK(paper_thumb(), inputs="spherical"),
            r"`inputs` must be one of \['cartesian', 'polar', 'stretch'\], got 'spherical'",
        ),
        (lambda: ANFISIK(paper_thumb(), tolerance=0.0), r"`tolerance` must be a number > 0 \[m\], got 0.0"),
        (lambda: ANFISIK(paper_thumb(), n_train=0), r"`n_train` must be a positive int, got 0"),
        (lambda: ANFISIK(_coupled_finger()), r"finger 'coupled' has an unbounded independent coordinate"),
        (lambda: ANFISIK(_three_free()), r"needs at most 2 independent coordinates .* finger 'free' has 3"),
        (
            lambda: ANFISIK(paper_thumb(), models=[]),
            r"`models` must hold 2 networks \(one per independent coordinate\), got 0",
        ),
        (lambda: ANFISIK(paper_thumb(), models=[1, 2]), r"`models\[0\]` must be an ANFISRegressor, got int"),
        (lambda: ANFISIK(paper_thumb(), models=[ANFISRegressor(), ANFISRegressor()]), r"not fitted yet"),
        (
            lambda: ANFISIK(paper_thumb(), models=[ANFISRegressor(epochs=1).fit(np.eye(3), np.ones(3))] * 2),
            r"`models\[0\]` must take 2 inputs, got 3",
        ),
        (
            lambda: ANFISIK(paper_thumb(), **SMALL_IK).solve(np.ones(3)),
            r"`targets` must have shape \(n, 2\), got \(3,\)",
        ),
    ],
)
def test_ik_error_messages(call, match):
    with pytest.raises(SmarthandError, match=match):
        call()


def test_training_report_says_how_learning_ended():
    solver = ANFISIK(paper_thumb(), epochs=5, n_train=300, rng=1)
    report = solver.training
    assert report.success and report.epochs == (5, 5)
    assert report.message.startswith("training converged: final RMSE")
    assert all(r == m.train_error_[-1] for r, m in zip(report.final_rmse, solver.models))
    solver.models[0].train_error_ = np.array([1.0, np.nan])  # a history as a diverged fit would leave it
    assert not solver.training.success and "non-finite" in solver.training.message
    solver.models[0].train_error_ = np.array([1.0, 2.0])
    assert not solver.training.success and "grew over the epochs for network(s) [0]" in solver.training.message


# --- training sets too small for the networks, or too large for memory (smarthand._limits) -----------------------


@pytest.mark.parametrize(
    ("options", "match"),
    [
        # one sample used to "converge" to RMSE 0 and fail later as a path leaving the workspace at t = 0 s
        (
            {"n_train": 1},
            r"^`n_train` must be at least 96 for networks of 16 rules on 2 inputs \(`n_mfs` = \(16, 1\)\): 2 samples "
            r"per consequent parameter \(the limit MIN_SAMPLES_PER_CONSEQUENT; with fewer, least squares "
            r"interpolates the samples\), got 1$",
        ),
        ({"n_train": 95}, r"at least 96 .*got 95$"),
        ({"n_train": 100, "n_mfs": 6}, r"at least 216 for networks of 36 rules on 2 inputs \(`n_mfs` = \(6, 6\)\)"),
        ({"n_train": 10**24}, r"^`n_train` must be at most 1000000 \(the limit MAX_TRAINING_SAMPLES\), got 10{24}$"),
    ],
)
def test_a_training_set_must_fit_the_networks(options, match):
    with pytest.raises(SmarthandError, match=match):
        ANFISIK(paper_thumb(), **options)


def test_a_training_set_must_fit_in_memory(monkeypatch):
    from smarthand import _limits

    thumb = paper_thumb()  # (read from the paper's scenario, whose 2000 samples the lowered limit would refuse)
    monkeypatch.setattr(_limits, "MAX_DESIGN_ENTRIES", 10_000)  # 208 samples of the default 48 consequents
    with pytest.raises(
        SmarthandError,
        match=r"^`n_train` must be at most 208 for networks of 16 rules on 2 inputs \(`n_mfs` = \(16, 1\)\): the "
        r"design matrix, n_train x 48, may hold 1e\+04 entries \(the limit MAX_DESIGN_ENTRIES\), got 300$",
    ):
        ANFISIK(thumb, n_train=300, epochs=1)


def test_the_smallest_training_set_trains():
    solver = ANFISIK(paper_thumb(), n_mfs=(4, 1), epochs=2, n_train=24)
    assert solver.training.epochs == (2, 2)


def test_a_saved_solver_with_nan_coefficients_is_refused_at_load(tmp_path):
    path = tmp_path / "thumb.npz"
    ANFISIK(paper_thumb(), **SMALL_IK).save(path)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["model1.coef"] = arrays["model1.coef"].copy()
    arrays["model1.coef"][0, 0] = np.nan
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    with pytest.raises(SmarthandError, match=r"is corrupt: `model1\.coef` must be finite, got nan at index \(0, 0\)$"):
        ANFISIK.load(path)
