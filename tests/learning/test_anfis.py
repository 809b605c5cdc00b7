"""Tests of the NumPy ANFIS regressor.

Oracles: functions the network represents exactly (a linear map); optimality of
the least-squares pass; analytic premise gradients against central differences;
the step-size rule on scripted error sequences; the scikit-learn estimator
contract.
"""

from __future__ import annotations

import io
import subprocess
import sys
import warnings

import numpy as np
import pytest

import smarthand.learning
from smarthand import SmarthandError
from smarthand.learning import ANFISRegressor, DataConversionWarning, NotFittedError, anfis, step_size_schedule
from smarthand.learning.anfis import _squared_error_and_gradient

#: A linear map is represented exactly: only rounding of O(1) terms remains.
LINEAR_ATOL = 1e-10
#: Central differences with relative step H: truncation ~H^2 |E'''|, rounding ~eps |E| / H ~ 1e-10 |E|;
#: we allow 1e-6 of the largest gradient component.
H = 1e-6
FD_RTOL = 1e-6


@pytest.fixture
def rng():
    return np.random.default_rng(20240611)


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


# --- the package -----------------------------------------------------------------------------------


def test_not_fitted_error_is_built_lazily_once():
    assert smarthand.learning.NotFittedError is anfis.NotFittedError is NotFittedError
    assert NotFittedError.__module__ == "smarthand.learning.anfis"
    assert "NotFittedError" in smarthand.learning.__all__ and "NotFittedError" in anfis.__all__


def test_importing_the_regressor_does_not_import_scikit_learn():
    code = "import sys, smarthand.learning; print('sklearn' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.stdout.strip() == "False", proc.stderr


@pytest.mark.parametrize("module", [smarthand.learning, anfis], ids=lambda m: m.__name__)
def test_unknown_attribute_of_the_learning_modules(module):
    with pytest.raises(AttributeError, match=rf"^module '{module.__name__}' has no attribute 'NoSuchThing'$"):
        module.NoSuchThing  # noqa: B018


# --- sizes bounded before anything is allocated (smarthand._limits) ----------------------------------------------


def test_a_design_matrix_over_the_limit_is_refused_before_training(monkeypatch):
    from smarthand import _limits

    monkeypatch.setattr(_limits, "MAX_DESIGN_ENTRIES", 1000)
    X = np.random.default_rng(0).uniform(size=(200, 2))  # 200 samples x 4 rules x 3 = 2400 entries
    with pytest.raises(
        SmarthandError,
        match=r"^`X` has 200 samples: with 4 rules on 2 inputs the design matrix would hold 2\.4e\+03 entries, "
        r"more than the 1e\+03 allowed \(the limit MAX_DESIGN_ENTRIES\): at most 83 samples$",
    ):
        ANFISRegressor(n_mfs=2).fit(X, X[:, 0])
    assert ANFISRegressor(n_mfs=2, epochs=1).fit(X[:83], X[:83, 0]).n_iter_ == 1


def test_epochs_are_bounded():
    X, y = np.zeros((4, 2)) + np.arange(4)[:, None], np.arange(4.0)
    with pytest.raises(
        SmarthandError, match=r"^`epochs` must be at most 10000 \(the limit MAX_EPOCHS\), got 10000000$"
    ):
        # were the bound to regress, the callback stops the training after one epoch and the test fails at once
        ANFISRegressor(epochs=10**7).fit(X, y, callback=lambda *args: True)


def test_the_consequents_of_a_network():
    assert anfis.consequent_count((16, 1)) == 48 and anfis.consequent_count((3, 2, 2)) == 48
