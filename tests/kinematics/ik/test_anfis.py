"""Tests of the NumPy ANFIS and the ANFIS inverse kinematics.

Oracles: functions the network represents exactly (a linear map); optimality of
the least-squares pass; analytic premise gradients against central differences;
the step-size rule on scripted error sequences; bit-for-bit file round trips;
Newton-Raphson solutions as the ground truth of inverse kinematics; the
scikit-learn estimator contract.
"""

from __future__ import annotations

import dataclasses
import io
import json
import warnings

import numpy as np
import pytest

from smarthand import Finger, SmarthandError, paper_index, paper_thumb
from smarthand.kinematics.forward import forward_kinematics
from smarthand.kinematics.ik import inverse_kinematics, make_ik_solver
from smarthand.kinematics.ik.anfis import (
    ANFISIK,
    IK_TOLERANCE,
    ANFISRegressor,
    DataConversionWarning,
    NotFittedError,
    _squared_error_and_gradient,
    fit_ik_anfis,
    step_size_schedule,
)
from smarthand.kinematics.ik.newton import NewtonIK

#: A linear map is represented exactly: only rounding of O(1) terms remains.
LINEAR_ATOL = 1e-10
#: Central differences with relative step H: truncation ~H^2 |E'''|, rounding ~eps |E| / H ~ 1e-10 |E|;
#: we allow 1e-6 of the largest gradient component.
H = 1e-6
FD_RTOL = 1e-6
#: Held-out fingertip error of the default ANFIS IK [m]. The acceptance criterion is an RMS of 1e-4 m (the
#: paper's figure), our aim 1e-5 m; measured 1e-12 m (thumb) and 2e-10 m (index), so 1e-8 m leaves margin.
IK_RMS = 1e-8
#: Joint angles of the ANFIS IK against Newton-Raphson on the same targets [rad].
IK_Q_ATOL = 1e-6

SMALL_IK = dict(n_mfs=(4, 1), epochs=3, n_train=300)


@pytest.fixture
def rng():
    return np.random.default_rng(20240611)


@pytest.fixture(scope="module")
def fitted():
    """A small fitted regressor on a smooth 2-input function."""
    r = np.random.default_rng(7)
    X = r.uniform(-2, 3, (150, 2))
    y = np.sin(X[:, 0]) * np.cos(0.5 * X[:, 1])
    return ANFISRegressor(n_mfs=(3, 2), epochs=5).fit(X, y), X, y


def _held_out(finger, n=2000, seed=12345):
    box = finger.independent_limits
    theta = np.random.default_rng(seed).uniform(box[:, 0], box[:, 1], size=(n, finger.n_independent))
    return forward_kinematics(finger, theta @ finger.coupling_matrix.T)


# --- functions represented exactly ----------------------------------------------------------------


@pytest.mark.parametrize("mf", ["gbell", "gauss"])
def test_recovers_a_linear_map_to_machine_precision(rng, mf):
    a, b = np.array([0.7, -1.3, 2.0]), 0.25
    X = rng.uniform(-5, 5, (200, 3))
    model = ANFISRegressor(n_mfs=(3, 2, 2), mf=mf, epochs=4).fit(X, X @ a + b)
    Xt = rng.uniform(-5, 5, (100, 3))
    np.testing.assert_allclose(model.predict(Xt), Xt @ a + b, rtol=0, atol=LINEAR_ATOL)
    assert model.train_error_.max() < LINEAR_ATOL
    assert model.score(Xt, Xt @ a + b) == pytest.approx(1.0, abs=1e-15)


def test_error_goal_stops_training(rng):
    X = rng.uniform(-1, 1, (50, 2))
    model = ANFISRegressor(n_mfs=2, epochs=20, tol=1e-8).fit(X, 3 * X[:, 0] - X[:, 1])
    assert model.n_iter_ == 1 and model.train_error_[0] <= 1e-8


# --- the hybrid learning rule ----------------------------------------------------------------------


def test_least_squares_pass_is_the_optimum_for_fixed_premises(fitted, rng):
    model, X, y = fitted
    U = (X - model.x_offset_) / model.x_scale_
    E0, _ = _squared_error_and_gradient(model.mf, model.premises_, model.coef_, U, y)
    assert E0 == pytest.approx(len(y) * model.train_error_[model.best_epoch_] ** 2, rel=1e-12)
    for scale in (1e-6, 1e-3, 1e-1):
        for _ in range(20):
            coef = model.coef_ + scale * rng.standard_normal(model.coef_.shape)
            E, _ = _squared_error_and_gradient(model.mf, model.premises_, coef, U, y)
            assert E >= E0 * (1 - 1e-12)


@pytest.mark.parametrize("mf", ["gbell", "gauss"])
def test_premise_gradient_matches_central_differences(rng, mf):
    model = ANFISRegressor(n_mfs=(3, 2), mf=mf, epochs=1).fit(rng.uniform(-1, 1, (60, 2)), rng.standard_normal(60))
    U = rng.uniform(-1, 1, (60, 2))
    y = rng.standard_normal(60)
    premises = [P * (1 + 0.2 * rng.uniform(-1, 1, P.shape)) for P in model.premises_]
    coef = rng.standard_normal(model.coef_.shape)
    _, grads = _squared_error_and_gradient(mf, premises, coef, U, y)
    scale = max(np.abs(g).max() for g in grads)
    for i, P in enumerate(premises):
        for idx in np.ndindex(P.shape):
            h = H * max(1.0, abs(P[idx]))
            plus = [Q.copy() for Q in premises]
            minus = [Q.copy() for Q in premises]
            plus[i][idx] += h
            minus[i][idx] -= h
            Ep, _ = _squared_error_and_gradient(mf, plus, coef, U, y)
            Em, _ = _squared_error_and_gradient(mf, minus, coef, U, y)
            assert abs((Ep - Em) / (2 * h) - grads[i][idx]) <= FD_RTOL * scale, (i, idx)


def test_gbell_gradient_is_finite_at_a_centre():
    U = np.array([[0.0], [0.5]])  # the first sample sits on the centre c = 0 of the middle bell
    premises = [np.array([[1.0, 2.0, -1.0], [1.0, 2.0, 0.0], [1.0, 2.0, 1.0]])]
    _, grads = _squared_error_and_gradient("gbell", premises, np.ones((3, 2)), U, np.array([0.3, -0.2]))
    assert np.all(np.isfinite(grads[0]))


def test_step_size_grows_after_four_decreases():
    errors = [10, 9, 8, 7, 6, 5, 4, 3, 2]
    kappa = step_size_schedule(errors)
    # t = 4: four decreases; t = 5..7: too soon after the change; t = 8: four more
    np.testing.assert_allclose(kappa, [0.01] * 4 + [0.011] * 4 + [0.0121], rtol=1e-15)


def test_step_size_shrinks_after_two_up_down_alternations():
    errors = [1, 2, 1, 2, 1, 2, 1, 2, 1]
    kappa = step_size_schedule(errors, initial_step=0.1, step_increase=1.5, step_decrease=0.5)
    # t = 4 and t = 8 end up-down-up-down; t = 6 too, but only two epochs after the change
    np.testing.assert_allclose(kappa, [0.1] * 4 + [0.05] * 4 + [0.025], rtol=1e-15)


def test_step_size_holds_for_mixed_errors():
    errors = [5, 4, 4, 3, 2, 3, 3, 2, 1]
    np.testing.assert_array_equal(step_size_schedule(errors), np.full(9, 0.01))


def test_fit_follows_the_step_size_rule(fitted):
    model, _, _ = fitted
    assert model.n_iter_ == 5
    np.testing.assert_array_equal(model.step_size_, step_size_schedule(model.train_error_))


def test_checking_data_keep_the_best_on_checking_epoch():
    r = np.random.default_rng(2)
    X = r.uniform(-1, 1, (30, 1))
    y = np.sin(3 * X[:, 0]) + 0.3 * r.standard_normal(30)
    Xc = r.uniform(-1, 1, (200, 1))
    yc = np.sin(3 * Xc[:, 0]) + 0.3 * r.standard_normal(200)
    opts = dict(n_mfs=8, epochs=40, initial_step=0.05)
    model = ANFISRegressor(**opts).fit(X, y, X_check=Xc, y_check=yc)
    best = model.best_epoch_
    # the checking error first falls, then rises while the training error keeps falling (over-fitting)
    assert 0 < best < model.n_iter_ - 1
    assert best == np.argmin(model.check_error_)
    assert model.check_error_[-1] > model.check_error_[best] and model.train_error_[-1] < model.train_error_[best]
    rmse = np.sqrt(np.mean((model.predict(Xc) - yc) ** 2))
    assert rmse == pytest.approx(model.check_error_[best], rel=1e-12)
    plain = ANFISRegressor(**opts).fit(X, y)
    assert np.all(np.isnan(plain.check_error_)) and plain.best_epoch_ == np.argmin(plain.train_error_)
    assert np.sqrt(np.mean((plain.predict(X) - y) ** 2)) == pytest.approx(plain.train_error_.min(), rel=1e-12)


def test_callback_sees_every_epoch_and_can_stop(fitted):
    _, X, y = fitted
    seen = []
    model = ANFISRegressor(epochs=10).fit(X, y, callback=lambda *a: seen.append(a) or len(seen) == 3)
    assert model.n_iter_ == 3 and [s[0] for s in seen] == [0, 1, 2]
    np.testing.assert_array_equal([s[1] for s in seen], model.train_error_)
    assert all(np.isnan(s[2]) for s in seen)


# --- estimator protocol ----------------------------------------------------------------------------


def test_fits_are_deterministic(fitted):
    model, X, y = fitted
    again = ANFISRegressor(**model.get_params()).fit(X, y)
    for name in ("coef_", "train_error_", "step_size_", "x_offset_", "x_scale_"):
        np.testing.assert_array_equal(getattr(again, name), getattr(model, name))
    for P, Q in zip(again.premises_, model.premises_, strict=True):
        np.testing.assert_array_equal(P, Q)


def test_unfitted_predict_raises():
    assert issubclass(NotFittedError, SmarthandError) and issubclass(NotFittedError, AttributeError)
    with pytest.raises(NotFittedError, match="not fitted yet: call `fit`"):
        ANFISRegressor().predict(np.zeros((2, 2)))
    with pytest.raises(NotFittedError, match="not fitted yet"):
        ANFISRegressor().save(io.BytesIO())


def test_params_round_trip_and_repr():
    model = ANFISRegressor(n_mfs=(3, 2), epochs=7)
    assert model.get_params()["n_mfs"] == (3, 2)
    assert model.set_params(mf="gauss") is model and model.mf == "gauss"
    assert repr(model) == "ANFISRegressor(n_mfs=(3, 2), mf='gauss', epochs=7)"


def test_column_vector_y_is_ravelled_with_a_warning(fitted):
    model, X, y = fitted
    with pytest.warns(DataConversionWarning, match=r"A column-vector y was passed .* ravelled to shape \(150,\)"):
        col = ANFISRegressor(**model.get_params()).fit(X, y[:, None])
    np.testing.assert_array_equal(col.predict(X), model.predict(X))


def test_scikit_learn_estimator_checks():
    pytest.importorskip("sklearn")
    from sklearn.exceptions import NotFittedError as SklearnNotFittedError
    from sklearn.exceptions import SkipTestWarning
    from sklearn.utils.estimator_checks import check_estimator

    assert issubclass(NotFittedError, SklearnNotFittedError)
    with warnings.catch_warnings():
        # by design ANFISRegressor does not inherit from BaseEstimator; pandas and array-API checks may be skipped
        warnings.filterwarnings("ignore", message=".*does not inherit from `sklearn.base.BaseEstimator`")
        warnings.filterwarnings("ignore", category=SkipTestWarning)
        check_estimator(ANFISRegressor(n_mfs=2, epochs=3))


# --- files -----------------------------------------------------------------------------------------


def test_save_load_round_trips_bit_for_bit(fitted, tmp_path):
    model, X, _ = fitted
    path = tmp_path / "model.anfis"
    model.save(path)
    assert path.exists()  # written where asked, no suffix added
    loaded = ANFISRegressor.load(path)
    np.testing.assert_array_equal(loaded.predict(X), model.predict(X))
    assert loaded.get_params() == model.get_params() and loaded.best_epoch_ == model.best_epoch_
    for name in ("coef_", "rules_", "train_error_", "check_error_", "step_size_", "x_offset_", "x_scale_"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(model, name))
    buffer = io.BytesIO()
    model.save(buffer)
    buffer.seek(0)
    np.testing.assert_array_equal(ANFISRegressor.load(buffer).predict(X), model.predict(X))


def _rewrite(src, dst, **changes):
    """Copy the archive `src` to `dst`, replacing fields (None drops one)."""
    with np.load(src) as data:
        fields = {k: data[k] for k in data.files}
    for k, v in changes.items():
        if v is None:
            fields.pop(k)
        else:
            fields[k] = v
    with open(dst, "wb") as fh:
        np.savez(fh, **fields)


def _metadata(src, **changes):
    with np.load(src) as data:
        meta = json.loads(str(data["metadata"]))
    for k, v in changes.items():
        if v is None:
            meta.pop(k)
        else:
            meta[k] = v
    return np.array(json.dumps(meta))


@pytest.fixture
def saved(fitted, tmp_path):
    path = tmp_path / "good.npz"
    fitted[0].save(path)
    return path


def test_bad_files_raise_a_clear_error(saved, tmp_path):
    bad = tmp_path / "bad.npz"
    data = saved.read_bytes()
    cases = []

    def case(match, write):
        write()
        with pytest.raises(SmarthandError, match=match) as info:
            ANFISRegressor.load(bad)
        assert "\n" not in str(info.value)
        cases.append(match)

    case(r"is not a readable smarthand-anfis file \(BadZipFile", lambda: bad.write_bytes(data[: len(data) // 2]))
    case(r"is not a readable smarthand-anfis file", lambda: bad.write_bytes(b"this is not an archive"))
    case(r"not an \.npz archive", lambda: np.save(open(bad, "wb"), np.zeros(3)))
    case(r"is not a readable .*allow_pickle", lambda: _rewrite(saved, bad, coef=np.array([{"a": 1}], dtype=object)))
    case(r"lacks the 'format', 'version' or 'metadata' field", lambda: _rewrite(saved, bad, version=None))
    case(r"holds format 'other', expected 'smarthand-anfis'", lambda: _rewrite(saved, bad, format=np.array("other")))
    case(r"format version 2; this smarthand reads version 1", lambda: _rewrite(saved, bad, version=np.array(2)))
    case(r"is corrupt: unreadable version or metadata", lambda: _rewrite(saved, bad, metadata=np.array("{oops")))
    case(r"is corrupt: its metadata is not a JSON object", lambda: _rewrite(saved, bad, metadata=np.array("[1]")))
    case(
        r"is corrupt: missing or invalid entry 'params'",
        lambda: _rewrite(saved, bad, metadata=_metadata(saved, params=None)),
    )
    case(r"is corrupt: missing or invalid entry 'coef'", lambda: _rewrite(saved, bad, coef=None))
    case(
        r"is corrupt: invalid membership description mf='tri'",
        lambda: _rewrite(saved, bad, metadata=_metadata(saved, mf="tri")),
    )
    case(
        r"is corrupt: `coef` has shape \(5, 3\), expected \(6, 3\)", lambda: _rewrite(saved, bad, coef=np.zeros((5, 3)))
    )
    case(
        r"is corrupt: best epoch 9 outside 0\.\.4",
        lambda: _rewrite(saved, bad, metadata=_metadata(saved, best_epoch=9)),
    )
    assert len(cases) == 14
    with pytest.raises(SmarthandError, match=r"`path` '.*missing\.npz' is not a file"):
        ANFISRegressor.load(tmp_path / "missing.npz")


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
    _rewrite(path, bad, metadata=_metadata(path, inputs="spherical"))
    with pytest.raises(SmarthandError, match=r"is corrupt: unknown input transform 'spherical'"):
        ANFISIK.load(bad)
    _rewrite(path, bad, metadata=_metadata(path, phi0=0.5))
    with pytest.raises(SmarthandError, match=r"is corrupt: reference angle 0.5 differs from the finger's"):
        ANFISIK.load(bad)
    _rewrite(path, bad, metadata=_metadata(path, finger=None))
    with pytest.raises(SmarthandError, match=r"is corrupt: missing or invalid entry 'finger'"):
        ANFISIK.load(bad)
    _rewrite(path, bad, **{"model1.coef": None})
    with pytest.raises(SmarthandError, match=r"is corrupt: missing or invalid entry 'model1.coef'"):
        ANFISIK.load(bad)
    with pytest.raises(SmarthandError, match=r"holds format 'smarthand-anfis', expected 'smarthand-anfis-ik'"):
        solver.models[0].save(bad)
        ANFISIK.load(bad)


# --- error messages --------------------------------------------------------------------------------


def _fit(X=None, y=None, **params):
    X = np.zeros((4, 2)) + np.arange(4)[:, None] if X is None else X
    y = np.arange(len(X), dtype=float) if y is None else y
    return lambda: ANFISRegressor(**params).fit(X, y)


def _sparse():
    import scipy.sparse

    return scipy.sparse.csr_array(np.eye(3))


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (
            lambda: ANFISRegressor().fit(None, [1.0]),
            SmarthandError,
            r"`X` must be an array of shape \(m, d\), got None",
        ),
        (
            lambda: ANFISRegressor().fit(_sparse(), np.ones(3)),
            SmarthandError,
            r"`X` is a sparse csr_array: sparse input is not supported",
        ),
        (_fit(X=[[1, 2], [3]]), SmarthandError, r"`X` must be a numeric array of shape \(m, d\): "),
        (
            _fit(X=np.ones((3, 2)) * 1j),
            SmarthandError,
            r"`X` must be real: Complex data not supported, got dtype complex128",
        ),
        (_fit(X=np.array([[1.0, {}]], dtype=object)), TypeError, r"`X` must be numeric: float\(\) argument must be"),
        (_fit(X=np.array([["a", "b"]])), SmarthandError, r"`X` must be numeric: could not convert string to float"),
        (
            _fit(X=np.ones(3)),
            SmarthandError,
            r"`X` must be a 2-D array of shape \(m, d\), got shape \(3,\): Reshape your data",
        ),
        (
            _fit(X=np.ones((0, 2)), y=np.ones(0)),
            SmarthandError,
            r"`X` has 0 sample\(s\) \(shape=\(0, 2\)\) while a minimum of 1",
        ),
        (_fit(X=np.ones((3, 0))), SmarthandError, r"`X` has 0 feature\(s\) \(shape=\(3, 0\)\) while a minimum of 1"),
        (
            _fit(X=np.array([[0.0, 1.0], [np.nan, 2.0]])),
            SmarthandError,
            r"`X` must be finite \(no NaN or inf\), got nan at index \(1, 0\)",
        ),
        (
            lambda: ANFISRegressor().fit(np.ones((3, 1)), None),
            SmarthandError,
            r"`y` is None: ANFISRegressor requires y to be passed",
        ),
        (_fit(y=np.ones(4) * 1j), SmarthandError, r"`y` must be real: Complex data not supported"),
        (_fit(y=np.array([1.0, {}, 2.0, 3.0], dtype=object)), TypeError, r"`y` must be numeric: float\(\) argument"),
        (_fit(y=np.array(["a", "b", "c", "d"])), SmarthandError, r"`y` must be numeric: could not convert string"),
        (_fit(y=np.ones((4, 2))), SmarthandError, r"`y` must have shape \(m,\) \(one output\), got \(4, 2\)"),
        (_fit(y=np.ones(3)), SmarthandError, r"`y` must have 4 entries, one per row of the inputs, got 3"),
        (
            _fit(y=[0.0, 1.0, np.inf, 2.0]),
            SmarthandError,
            r"`y` must be finite \(no NaN or inf\), got inf at index \(2,\)",
        ),
        (
            _fit(n_mfs=(2, 2, 2)),
            SmarthandError,
            r"`n_mfs` must be a positive int or a tuple of 2 positive ints \(one per input\), got \(2, 2, 2\)",
        ),
        (_fit(n_mfs=0), SmarthandError, r"`n_mfs` must be a positive int or a tuple of 2 positive ints"),
        (_fit(n_mfs=2.5), SmarthandError, r"`n_mfs` must be a positive int .* got 2.5"),
        (_fit(n_mfs=65), SmarthandError, r"`n_mfs` = 65 gives 4225 rules for 2 inputs, more than the 4096 allowed"),
        (_fit(mf="tri"), SmarthandError, r"`mf` must be one of \['gauss', 'gbell'\], got 'tri'"),
        (_fit(epochs=0), SmarthandError, r"`epochs` must be a positive int, got 0"),
        (_fit(initial_step=0.0), SmarthandError, r"`initial_step` must be a finite number > 0, got 0.0"),
        (_fit(step_increase=0.5), SmarthandError, r"`step_increase` must be a finite number >= 1, got 0.5"),
        (_fit(step_decrease=1.5), SmarthandError, r"`step_decrease` must be a finite number in \(0, 1\], got 1.5"),
        (_fit(tol=float("nan")), SmarthandError, r"`tol` must be a finite number >= 0, got nan"),
        (
            lambda: ANFISRegressor().set_params(n_rules=3),
            SmarthandError,
            r"`n_rules` is not a parameter of ANFISRegressor; valid ones: \['n_mfs'",
        ),
        (
            lambda: ANFISRegressor().fit(np.ones((3, 1)), np.ones(3), X_check=np.ones((3, 1))),
            SmarthandError,
            r"`X_check` and `y_check` must be given together",
        ),
        (
            lambda: ANFISRegressor().fit(np.ones((3, 1)), np.ones(3), X_check=np.ones((3, 2)), y_check=np.ones(3)),
            SmarthandError,
            r"`X_check` must have 1 columns like `X`, got shape \(3, 2\)",
        ),
        (
            lambda: ANFISRegressor().fit(np.ones((3, 1)), np.ones(3), X_check=np.ones((3, 1)), y_check=np.ones(2)),
            SmarthandError,
            r"`y_check` must have 3 entries",
        ),
        (lambda: step_size_schedule([[1.0, 2.0]]), SmarthandError, r"`errors` must have shape \(n,\), got \(1, 2\)"),
    ],
)
def test_fit_error_messages(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_predict_error_messages(fitted):
    model = fitted[0]
    with pytest.raises(
        SmarthandError,
        match=r"X has 1 features, but ANFISRegressor is expecting 2 features as input "
        r"\(`X` must have shape \(m, 2\), got \(3, 1\)\)",
    ):
        model.predict(np.ones((3, 1)))
    with pytest.raises(SmarthandError, match=r"`y` must have 3 entries"):
        model.score(np.ones((3, 2)), np.ones(2))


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
    from smarthand.kinematics.ik.anfis import ANFISIK
    from smarthand.models import paper_thumb

    solver = ANFISIK(paper_thumb(), epochs=5, n_train=300, rng=1)
    report = solver.training
    assert report.success and report.epochs == (5, 5)
    assert report.message.startswith("training converged: final RMSE")
    assert all(r == m.train_error_[-1] for r, m in zip(report.final_rmse, solver.models))
    solver.models[0].train_error_ = np.array([1.0, np.nan])  # a history as a diverged fit would leave it
    assert not solver.training.success and "non-finite" in solver.training.message
    solver.models[0].train_error_ = np.array([1.0, 2.0])
    assert not solver.training.success and "grew over the epochs for network(s) [0]" in solver.training.message
