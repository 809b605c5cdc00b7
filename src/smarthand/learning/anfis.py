r"""A first-order Sugeno ANFIS (Jang 1993) in NumPy: `ANFISRegressor`.

The network maps ``d`` inputs to one output through five layers, with a grid
partition of the input space into :math:`R = n_1 \cdots n_d` rules:

1. membership grades :math:`\mu_{ij}(x_i)`, ``n_i`` per input: the generalized
   bell :math:`1 / (1 + |(x - c)/a|^{2b})` or the Gaussian
   :math:`\exp(-(x - c)^2 / 2\sigma^2)`;
2. firing strengths :math:`w_r = \prod_i \mu_{i, j_i(r)}(x_i)`, one membership
   function per input for each rule;
3. normalisation :math:`\bar w_r = w_r / \sum_s w_s`;
4. first-order consequents :math:`f_r = p_r \cdot x + r_r`;
5. the output :math:`o = \sum_r \bar w_r f_r`.

Jang's hybrid learning alternates, once per epoch, a forward pass in which the
premises (membership parameters) are fixed and the consequents, on which the
output depends linearly, are their exact least-squares optimum, and a backward
pass: one normalised gradient step on the premises,
:math:`\Delta\alpha = -\kappa\, g / \lVert g \rVert`, with the step size
:math:`\kappa` adapted by the rule of MATLAB's ``anfis`` (`step_size_schedule`).

A general-purpose regressor: it knows nothing of fingers (the inverse
kinematics built on it is `smarthand.kinematics.ik.anfis`). Fitted models are
saved as ``.npz`` archives described in `smarthand.learning.anfis_format`.
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand import _limits
from smarthand._validation import SmarthandError, as_array, check_finite
from smarthand.learning import anfis_format

__all__ = [
    "ANFISRegressor",
    "DataConversionWarning",
    "MEMBERSHIP_FUNCTIONS",
    "NotFittedError",  # noqa: F822  (created on first access by the module `__getattr__`)
    "consequent_count",
    "step_size_schedule",
]

#: Membership-function families and the names of their parameters (columns of `ANFISRegressor.premises_`).
MEMBERSHIP_FUNCTIONS: dict[str, tuple[str, ...]] = {"gbell": ("a", "b", "c"), "gauss": ("c", "sigma")}

# The largest rule grid (MAX_ANFIS_RULES) and design matrix (MAX_DESIGN_ENTRIES) live in `smarthand._limits`.


# --------------------------------------------------------------------------- errors and warnings


class DataConversionWarning(UserWarning):
    """Warning issued when a column-vector target ``y``, shape (m, 1), is ravelled to shape (m,)."""


class _NonNumericError(SmarthandError, TypeError):
    """Raised for an input that holds objects which are not numbers."""


_NOT_FITTED_ERROR: type | None = None


def _not_fitted_error() -> type:
    """The `NotFittedError` class, built on first use.

    It derives from `SmarthandError` and `AttributeError`, and also from
    ``sklearn.exceptions.NotFittedError`` when scikit-learn is installed;
    scikit-learn is imported only then (importing it costs most of a second).
    """
    global _NOT_FITTED_ERROR
    if _NOT_FITTED_ERROR is None:
        try:
            from sklearn.exceptions import NotFittedError as _SklearnNotFitted
        except ImportError:
            bases: tuple[type, ...] = (SmarthandError, AttributeError)
        else:
            bases = (SmarthandError, _SklearnNotFitted)
        doc = "Raised when a model is used before `fit` (an `AttributeError` and a `SmarthandError`)."
        _NOT_FITTED_ERROR = type("NotFittedError", bases, {"__doc__": doc, "__module__": __name__})
    return _NOT_FITTED_ERROR


def __getattr__(name: str) -> Any:
    # PEP 562: `NotFittedError` is created lazily so that importing this module never imports scikit-learn.
    if name == "NotFittedError":
        return _not_fitted_error()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --------------------------------------------------------------------------- input validation


def _check_X(X: ArrayLike, name: str = "X") -> NDArray[np.float64]:
    """`X` as a finite float64 array, shape (m, d) with m, d >= 1."""
    if X is None:
        raise SmarthandError(f"`{name}` must be an array of shape (m, d), got None")
    sparse = sys.modules.get("scipy.sparse")  # a sparse matrix implies it is loaded; never import it for this
    if sparse is not None and sparse.issparse(X):
        raise SmarthandError(
            f"`{name}` is a sparse {type(X).__name__}: sparse input is not supported, pass a dense array"
        )
    try:
        arr = np.asarray(X)
    except ValueError as exc:
        raise SmarthandError(f"`{name}` must be a numeric array of shape (m, d): {exc}") from None
    if np.iscomplexobj(arr):
        raise SmarthandError(f"`{name}` must be real: Complex data not supported, got dtype {arr.dtype}")
    try:
        arr = arr.astype(np.float64)
    except TypeError as exc:
        raise _NonNumericError(f"`{name}` must be numeric: {exc}") from None
    except ValueError as exc:
        raise SmarthandError(f"`{name}` must be numeric: {exc}") from None
    if arr.ndim != 2:
        raise SmarthandError(
            f"`{name}` must be a 2-D array of shape (m, d), got shape {arr.shape}: Reshape your data, "
            f"with {name}.reshape(-1, 1) for one input or {name}.reshape(1, -1) for one sample"
        )
    if arr.shape[0] < 1:
        raise SmarthandError(f"`{name}` has 0 sample(s) (shape={arr.shape}) while a minimum of 1 is required.")
    if arr.shape[1] < 1:
        raise SmarthandError(f"`{name}` has 0 feature(s) (shape={arr.shape}) while a minimum of 1 is required.")
    check_finite(arr, name, locate=True)
    return arr


def _check_y(y: ArrayLike, name: str, m: int) -> NDArray[np.float64]:
    """`y` as a finite float64 array, shape (m,); a column vector (m, 1) is ravelled with a warning."""
    if y is None:
        raise SmarthandError(f"`{name}` is None: ANFISRegressor requires y to be passed, but the target y is None")
    arr = np.asarray(y)
    if np.iscomplexobj(arr):
        raise SmarthandError(f"`{name}` must be real: Complex data not supported, got dtype {arr.dtype}")
    try:
        arr = arr.astype(np.float64)
    except TypeError as exc:
        raise _NonNumericError(f"`{name}` must be numeric: {exc}") from None
    except ValueError as exc:
        raise SmarthandError(f"`{name}` must be numeric: {exc}") from None
    if arr.ndim == 2 and arr.shape[1] == 1:
        warnings.warn(
            f"A column-vector y was passed when a 1d array was expected: `{name}` of shape {arr.shape} "
            f"is ravelled to shape ({arr.shape[0]},)",
            DataConversionWarning,
            stacklevel=3,
        )
        arr = arr[:, 0]
    if arr.ndim != 1:
        raise SmarthandError(f"`{name}` must have shape (m,) (one output), got {arr.shape}")
    if len(arr) != m:
        raise SmarthandError(f"`{name}` must have {m} entries, one per row of the inputs, got {len(arr)}")
    check_finite(arr, name, locate=True)
    return arr


# --------------------------------------------------------------------------- layers 1-5


def _initial_premises(kind: str, n: int) -> NDArray[np.float64]:
    """Membership functions evenly spread over the scaled input range [-1, 1] (MATLAB ``genfis1``).

    Neighbouring bells cross at grade 1/2: centres ``linspace(-1, 1, n)``,
    half-widths ``a = 1 / (n - 1)`` (``a = 1`` for one function), ``b = 2``;
    Gaussians with the same half-width at half maximum.
    """
    c = np.linspace(-1.0, 1.0, n) if n > 1 else np.zeros(1)
    a = np.full(n, 1.0 / (n - 1) if n > 1 else 1.0)
    if kind == "gbell":
        return np.column_stack([a, np.full(n, 2.0), c])
    return np.column_stack([c, a / np.sqrt(2.0 * np.log(2.0))])


def _log_membership(
    kind: str, u: NDArray[np.float64], P: NDArray[np.float64], *, gradient: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    r"""Layer 1 in logarithms: :math:`\log\mu`, shape (m, n), and optionally its gradient.

    Parameters
    ----------
    kind : {"gbell", "gauss"}
    u : ndarray, shape (m,)
        One scaled input.
    P : ndarray, shape (n, p)
        Parameters of its ``n`` membership functions, columns as in `MEMBERSHIP_FUNCTIONS`.
    gradient : bool
        Also return :math:`\partial\log\mu/\partial P`, shape (m, n, p).
    """
    if kind == "gbell":
        a, b, c = P.T
        z = (u[:, None] - c) / a
        az = np.abs(z)
        t = az ** (2.0 * b)
        log_mu = -np.log1p(t)
        if not gradient:
            return log_mu, None
        with np.errstate(divide="ignore", invalid="ignore"):
            one_minus_mu = 1.0 / (1.0 + 1.0 / t)  # t / (1 + t), also for t = 0 and t = inf
            # (1 - mu)/z -> 0 and (1 - mu) log|z| -> 0 at the centre (for b > 1/2): take the limits there
            dc = np.where(az > 0, 2.0 * b * one_minus_mu / (a * z), 0.0)
            db = np.where(az > 0, -2.0 * one_minus_mu * np.log(az), 0.0)
        da = 2.0 * b * one_minus_mu / a
        return log_mu, np.stack([da, db, dc], axis=-1)
    c, sigma = P.T
    z = (u[:, None] - c) / sigma
    log_mu = -0.5 * z**2
    if not gradient:
        return log_mu, None
    return log_mu, np.stack([z / sigma, z**2 / sigma], axis=-1)


def _normalized_firing(log_mu: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    r"""Layers 2-3: :math:`\bar w`, shape (m, R), rules in C order over the grid ``(n_1, ..., n_d)``.

    Computed as a softmax of :math:`\sum_i \log\mu_{ij}`, so that it stays finite
    where every grade underflows (far outside the training range).
    """
    m, d = len(log_mu[0]), len(log_mu)
    shape = tuple(lm.shape[1] for lm in log_mu)
    log_w = np.zeros((m, *shape))
    for i, lm in enumerate(log_mu):
        log_w = log_w + lm.reshape((m,) + (1,) * i + (shape[i],) + (1,) * (d - i - 1))
    log_w = log_w.reshape(m, -1)
    w = np.exp(log_w - log_w.max(axis=1, keepdims=True))
    return w / w.sum(axis=1, keepdims=True)


def consequent_count(n_mfs: Sequence[int]) -> int:
    """Consequent parameters of a network with `n_mfs` membership functions per input: ``R (d + 1)``.

    Parameters
    ----------
    n_mfs : sequence of int, shape (d,)
        Membership functions per input; the network has ``R = prod(n_mfs)`` rules, each with ``d + 1``
        consequents (:math:`p_r`, :math:`r_r`), the columns of the design matrix.

    Returns
    -------
    int
    """
    return int(np.prod(n_mfs)) * (len(n_mfs) + 1)


def _rule_grid(n_mfs: tuple[int, ...]) -> NDArray[np.int_]:
    """Membership function of each input used by each rule, shape (R, d), rules in C order over the grid."""
    return np.indices(n_mfs).reshape(len(n_mfs), -1).T.copy()


def _with_ones(U: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.column_stack([U, np.ones(len(U))])


def _design_matrix(wbar: NDArray[np.float64], U1: NDArray[np.float64]) -> NDArray[np.float64]:
    """Regressors of the consequents, shape (m, R (d + 1)): column ``r (d + 1) + j`` is ``wbar_r u_j``."""
    return (wbar[:, :, None] * U1[:, None, :]).reshape(len(U1), -1)


def _forward(kind: str, premises: list[NDArray[np.float64]], coef: NDArray[np.float64], U: NDArray[np.float64]):
    """Layers 1-5 on scaled inputs `U`, shape (m, d): the output, shape (m,)."""
    log_mu = [_log_membership(kind, U[:, i], P)[0] for i, P in enumerate(premises)]
    wbar = _normalized_firing(log_mu)
    return np.einsum("mr,mr->m", wbar, _with_ones(U) @ coef.T)


#: Design matrices with fewer entries than this are solved with one BLAS thread (see `_single_blas_thread`).
_SMALL_DESIGN = 10_000_000


def _single_blas_thread(n_entries: int) -> contextlib.AbstractContextManager:
    """Limit BLAS to one thread while training on a small design matrix, if ``threadpoolctl`` is installed.

    On least-squares problems of a few thousand rows and tens of columns, BLAS
    threads only add synchronisation: with two OpenBLAS threads on a busy
    machine training was measured 6-12 times slower than with one.
    """
    if n_entries >= _SMALL_DESIGN:
        return contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def _least_squares(A: NDArray[np.float64], y: NDArray[np.float64], n_rules: int) -> NDArray[np.float64]:
    """Minimum-norm least-squares consequents, shape (R, d + 1)."""
    import scipy.linalg  # loaded on use (0.3 s): simulating never needs it

    coef = scipy.linalg.lstsq(A, y, lapack_driver="gelsd", check_finite=False)[0]
    return coef.reshape(n_rules, -1)


def _premise_pass(kind: str, premises: list[NDArray[np.float64]], U: NDArray[np.float64]):
    """Layers 1-3 with the membership gradients: ``wbar``, shape (m, R), and ``dlog_mu[i]``, shape (m, n_i, p)."""
    pairs = [_log_membership(kind, U[:, i], P, gradient=True) for i, P in enumerate(premises)]
    return _normalized_firing([lm for lm, _ in pairs]), [dlog for _, dlog in pairs]


def _error_and_gradient(wbar, dlog_mu, coef, U, y):
    r"""Sum of squared errors :math:`E = \sum_m (o_m - y_m)^2` and its gradient in the premises.

    The consequents `coef` are held fixed. With
    :math:`\partial o/\partial\log\mu_{ij} = \sum_{r \ni (i, j)} \bar w_r (f_r - o)`
    (the sum over the rules that use membership function ``j`` of input ``i``),
    the chain rule through :math:`\log\mu` gives the gradient without dividing
    by grades that may vanish.

    Returns
    -------
    E : float
    gradient : list of ndarray, shapes (n_i, p)
    """
    m, d = U.shape
    f = _with_ones(U) @ coef.T
    o = np.einsum("mr,mr->m", wbar, f)
    e = o - y
    H = (wbar * (f - o[:, None])).reshape((m, *(g.shape[1] for g in dlog_mu)))
    grads = []
    for i, dlog in enumerate(dlog_mu):
        dO = H.sum(axis=tuple(1 + k for k in range(d) if k != i))
        grads.append(2.0 * np.einsum("m,mj,mjp->jp", e, dO, dlog))
    return float(e @ e), grads


def _squared_error_and_gradient(kind, premises, coef, U, y):
    """`_error_and_gradient` from the premises: E and its gradient, list of arrays shaped like `premises`."""
    return _error_and_gradient(*_premise_pass(kind, premises, U), coef, U, y)


# --------------------------------------------------------------------------- step-size rule


class _StepSizeRule:
    """Jang's step-size rule as implemented by MATLAB's ``anfis`` (see `step_size_schedule`)."""

    def __init__(self, initial: float, increase: float, decrease: float):
        self.step = float(initial)
        self.increase = float(increase)
        self.decrease = float(decrease)
        self.last_increase = 0
        self.last_decrease = 0

    def update(self, errors: Sequence[float]) -> float:
        """The step size after the error of epoch ``t = len(errors) - 1``."""
        t = len(errors) - 1
        if t >= 4:
            up = np.diff(np.asarray(errors[t - 4 : t + 1], dtype=float)) > 0
            down = np.diff(np.asarray(errors[t - 4 : t + 1], dtype=float)) < 0
            if t - self.last_decrease >= 4 and up[0] and down[1] and up[2] and down[3] and self.decrease != 1.0:
                self.step *= self.decrease
                self.last_decrease = t
            elif t - self.last_increase >= 4 and down.all() and self.increase != 1.0:
                self.step *= self.increase
                self.last_increase = t
        return self.step


def step_size_schedule(
    errors: ArrayLike, *, initial_step: float = 0.01, step_increase: float = 1.1, step_decrease: float = 0.9
) -> NDArray[np.float64]:
    r"""Step sizes :math:`\kappa` chosen by Jang's rule after each epoch's error.

    After epoch ``t`` (its error ``errors[t]`` known), :math:`\kappa` is

    * multiplied by `step_decrease` after two consecutive up-down alternations,
      ``errors[t-4] < errors[t-3] > errors[t-2] < errors[t-1] > errors[t]``;
    * otherwise multiplied by `step_increase` after four consecutive decreases,
      ``errors[t-4] > errors[t-3] > errors[t-2] > errors[t-1] > errors[t]``;

    each change at least four epochs after the previous change of the same kind
    (and not before epoch 4), as in MATLAB's ``anfis``, whose defaults these are.

    Parameters
    ----------
    errors : array_like, shape (T,)
        Training error of each epoch.
    initial_step, step_increase, step_decrease : float
        :math:`\kappa_0` and the two rates.

    Returns
    -------
    kappa : ndarray, shape (T,)
        ``kappa[t]`` is the step size used for the premise update after epoch ``t``.
    """
    e = as_array(errors, "errors", (None,))
    rule = _StepSizeRule(initial_step, step_increase, step_decrease)
    return np.array([rule.update(e[: t + 1]) for t in range(len(e))])


def _check_finite_on_training_range(model: ANFISRegressor, prefix: str, where: str) -> None:
    """Refuse a loaded model whose output is not finite somewhere on its training range (scaled inputs in [-1, 1]).

    Probed along each input's axis and the diagonal, 21 points each: finite parameters can still overflow
    (premises of 1e308 make every membership grade vanish, and the normalisation 0/0).
    """
    d = model.n_features_in_
    t = np.linspace(-1.0, 1.0, 21)
    U = np.zeros((21 * (d + 1), d))
    for i in range(d):
        U[21 * i : 21 * (i + 1), i] = t
    U[21 * d :] = t[:, None]
    with np.errstate(all="ignore"):
        log_mu = [_log_membership(model._mf_kind, U[:, i], P)[0] for i, P in enumerate(model.premises_)]
        wbar = _normalized_firing(log_mu)
        out = np.einsum("mr,mr->m", wbar, _with_ones(U) @ model.coef_.T)
    for field, values in (("premises", wbar), ("coef", out)):
        bad = ~np.all(np.isfinite(values.reshape(len(U), -1)), axis=1)
        if bad.any():
            u = np.round(U[np.flatnonzero(bad)[0]], 3).tolist()
            raise SmarthandError(
                f"{where} is corrupt: `{prefix}{field}` give the network a non-finite output on its training range "
                f"(at the scaled input {u})"
            )


# --------------------------------------------------------------------------- the regressor


class ANFISRegressor:
    r"""First-order Sugeno ANFIS with a grid partition, trained by Jang's hybrid rule.

    A scikit-learn-compatible regressor (duck-typed: ``get_params``,
    ``set_params``, ``fit``, ``predict``, ``score``) with one output.
    Inputs are scaled internally to [-1, 1] from the range of the training
    data, input by input; the membership parameters `premises_` and the
    consequents `coef_` act on the scaled inputs.

    Parameters
    ----------
    n_mfs : int or tuple of int
        Membership functions per input, the same for every input or one entry
        per input; the rule grid has ``prod(n_mfs)`` rules (at most 4096).
    mf : {"gbell", "gauss"}
        Membership family: generalized bell :math:`1/(1 + |(x - c)/a|^{2b})`
        or Gaussian :math:`\exp(-(x - c)^2/2\sigma^2)`.
    epochs : int
        Maximum number of epochs (forward least squares + backward gradient step).
        The defaults of `n_mfs`, `mf`, `epochs` and of the step-size rule are
        those of MATLAB's ``genfis1`` and ``anfis``.
    initial_step : float
        Initial step size :math:`\kappa_0` of the premise update (in scaled input units).
    step_increase, step_decrease : float
        Rates of Jang's step-size rule, see `step_size_schedule`.
    tol : float
        Stop as soon as the training RMSE is at most `tol` (units of ``y``).

    Attributes
    ----------
    n_features_in_ : int
        Number of inputs ``d``.
    n_mfs_ : tuple of int, shape (d,)
        Membership functions per input.
    premises_ : list of ndarray, shapes (n_mfs_[i], p)
        Membership parameters of each input, columns ``(a, b, c)`` for
        ``"gbell"``, ``(c, sigma)`` for ``"gauss"``, in scaled input units.
    coef_ : ndarray, shape (R, d + 1)
        Consequents: row ``r`` is :math:`(p_r, r_r)`, on scaled inputs.
    rules_ : ndarray of int, shape (R, d)
        Membership function of each input used by each rule.
    x_offset_, x_scale_ : ndarray, shape (d,)
        Input scaling ``u = (x - x_offset_) / x_scale_``.
    train_error_ : ndarray, shape (``n_iter_``,)
        Training RMSE after the least-squares pass of each epoch.
    check_error_ : ndarray, shape (``n_iter_``,)
        Checking RMSE of each epoch (NaN without checking data).
    step_size_ : ndarray, shape (``n_iter_``,)
        Step size used after each epoch.
    best_epoch_ : int
        Epoch (index into the histories) whose parameters were kept: the lowest
        checking error if checking data were given, else the lowest training error.
    n_iter_ : int
        Number of epochs run.

    Notes
    -----
    J.-S. R. Jang, "ANFIS: adaptive-network-based fuzzy inference system",
    IEEE Trans. Systems, Man, and Cybernetics 23(3), 665-685, 1993.
    """

    def __init__(
        self,
        *,
        n_mfs: int | tuple[int, ...] = 2,
        mf: str = "gbell",
        epochs: int = 10,
        initial_step: float = 0.01,
        step_increase: float = 1.1,
        step_decrease: float = 0.9,
        tol: float = 0.0,
    ):
        self.n_mfs = n_mfs
        self.mf = mf
        self.epochs = epochs
        self.initial_step = initial_step
        self.step_increase = step_increase
        self.step_decrease = step_decrease
        self.tol = tol

    # ---- scikit-learn protocol

    _PARAMS = ("n_mfs", "mf", "epochs", "initial_step", "step_increase", "step_decrease", "tol")

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """Hyper-parameters by name.

        Parameters
        ----------
        deep : bool
            Accepted for scikit-learn and ignored (the model holds no sub-estimators).

        Returns
        -------
        params : dict of str to object
        """
        return {name: getattr(self, name) for name in self._PARAMS}

    def set_params(self, **params: Any) -> ANFISRegressor:
        """Set hyper-parameters by name; they are validated by `fit`."""
        for name, value in params.items():
            if name not in self._PARAMS:
                raise SmarthandError(f"`{name}` is not a parameter of ANFISRegressor; valid ones: {list(self._PARAMS)}")
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        defaults = ANFISRegressor().get_params()
        changed = [
            f"{k}={v!r}" for k, v in self.get_params().items() if v != defaults[k] or type(v) is not type(defaults[k])
        ]
        return f"ANFISRegressor({', '.join(changed)})"

    def __sklearn_tags__(self):
        # Called by scikit-learn only, so importing it here costs nothing extra.
        from sklearn.utils import RegressorTags, Tags, TargetTags

        return Tags(estimator_type="regressor", target_tags=TargetTags(required=True), regressor_tags=RegressorTags())

    def __sklearn_is_fitted__(self) -> bool:
        return hasattr(self, "coef_")

    # ---- validation of hyper-parameters

    def _validated(self, d: int) -> tuple[tuple[int, ...], str]:
        n = self.n_mfs
        if isinstance(n, (int, np.integer)) and not isinstance(n, bool):
            n_mfs = (int(n),) * d
        elif isinstance(n, (tuple, list)) and all(
            isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in n
        ):
            n_mfs = tuple(int(v) for v in n)
        else:
            n_mfs = ()
        if len(n_mfs) != d or min(n_mfs) < 1:
            raise SmarthandError(
                f"`n_mfs` must be a positive int or a tuple of {d} positive ints (one per input), got {n!r}"
            )
        n_rules = int(np.prod(n_mfs))
        if n_rules > _limits.MAX_ANFIS_RULES:
            raise SmarthandError(
                f"`n_mfs` = {n!r} gives {n_rules} rules for {d} inputs, more than the {_limits.MAX_ANFIS_RULES} allowed"
            )
        if self.mf not in MEMBERSHIP_FUNCTIONS:
            raise SmarthandError(f"`mf` must be one of {sorted(MEMBERSHIP_FUNCTIONS)}, got {self.mf!r}")
        if not isinstance(self.epochs, (int, np.integer)) or isinstance(self.epochs, bool) or self.epochs < 1:
            raise SmarthandError(f"`epochs` must be a positive int, got {self.epochs!r}")
        if self.epochs > _limits.MAX_EPOCHS:
            raise SmarthandError(
                f"`epochs` must be at most {_limits.MAX_EPOCHS} (the limit MAX_EPOCHS), got {self.epochs}"
            )
        checks = (
            ("initial_step", lambda v: v > 0, "> 0"),
            ("step_increase", lambda v: v >= 1, ">= 1"),
            ("step_decrease", lambda v: 0 < v <= 1, "in (0, 1]"),
            ("tol", lambda v: v >= 0, ">= 0"),
        )
        for name, ok, want in checks:
            v = getattr(self, name)
            if (
                not isinstance(v, (int, float, np.integer, np.floating))
                or isinstance(v, bool)
                or not np.isfinite(v)
                or not ok(v)
            ):
                raise SmarthandError(f"`{name}` must be a finite number {want}, got {v!r}")
        return n_mfs, self.mf

    # ---- learning

    def fit(
        self,
        X: ArrayLike,
        y: ArrayLike,
        *,
        X_check: ArrayLike | None = None,
        y_check: ArrayLike | None = None,
        callback: Callable[[int, float, float], bool | None] | None = None,
    ) -> ANFISRegressor:
        """Train by Jang's hybrid rule, starting from evenly spread membership functions.

        Parameters
        ----------
        X : array_like, shape (m, d)
            Training inputs.
        y : array_like, shape (m,)
            Training targets.
        X_check, y_check : array_like, shapes (m_c, d) and (m_c,), optional
            Checking data: the parameters of the epoch with the lowest checking
            RMSE are kept.
        callback : callable, optional
            ``callback(epoch, train_error, check_error)`` after each epoch
            (RMSEs; ``check_error`` is NaN without checking data); returning
            True stops training.

        Returns
        -------
        self : ANFISRegressor

        Notes
        -----
        When ``threadpoolctl`` is installed and the least-squares problem is
        small (fewer than ten million design-matrix entries), BLAS runs on one
        thread during training: at such sizes threads only add overhead.
        """
        X = _check_X(X, "X")
        y = _check_y(y, "y", len(X))
        m, d = X.shape
        n_mfs, kind = self._validated(d)
        entries = m * consequent_count(n_mfs)
        if entries > _limits.MAX_DESIGN_ENTRIES:  # before the firing strengths and the design are allocated
            raise SmarthandError(
                f"`X` has {m} samples: with {int(np.prod(n_mfs))} rules on {d} inputs the design matrix would hold "
                f"{entries:.3g} entries, more than the {_limits.MAX_DESIGN_ENTRIES:.0e} allowed (the limit "
                f"MAX_DESIGN_ENTRIES): at most {_limits.MAX_DESIGN_ENTRIES // consequent_count(n_mfs)} samples"
            )
        if (X_check is None) != (y_check is None):
            raise SmarthandError("`X_check` and `y_check` must be given together")
        lo, hi = X.min(axis=0), X.max(axis=0)
        offset = 0.5 * (lo + hi)
        scale = np.where(hi > lo, 0.5 * (hi - lo), 1.0)
        U = (X - offset) / scale
        Uc = yc = None
        if X_check is not None:
            Xc = _check_X(X_check, "X_check")
            if Xc.shape[1] != d:
                raise SmarthandError(f"`X_check` must have {d} columns like `X`, got shape {Xc.shape}")
            yc = _check_y(y_check, "y_check", len(Xc))
            Uc = (Xc - offset) / scale

        premises = [_initial_premises(kind, n) for n in n_mfs]
        n_rules = int(np.prod(n_mfs))
        with _single_blas_thread(m * n_rules * (d + 1)):
            self._hybrid_learning(kind, premises, U, y, Uc, yc, callback)
        self.n_features_in_ = d
        self.n_mfs_ = n_mfs
        self.rules_ = _rule_grid(n_mfs)
        self.x_offset_, self.x_scale_ = offset, scale
        return self

    def _hybrid_learning(self, kind, premises, U, y, Uc, yc, callback) -> None:
        """The epochs of `fit` on scaled data; sets the learned attributes."""
        m = len(U)
        n_rules = int(np.prod([len(P) for P in premises]))
        U1 = _with_ones(U)
        rule = _StepSizeRule(self.initial_step, self.step_increase, self.step_decrease)
        train_error: list[float] = []
        check_error: list[float] = []
        steps: list[float] = []
        best: tuple[float, int, list[NDArray[np.float64]], NDArray[np.float64]] | None = None
        for epoch in range(self.epochs):
            # forward pass: consequents by least squares with the premises fixed
            wbar, dlog_mu = _premise_pass(kind, premises, U)
            coef = _least_squares(_design_matrix(wbar, U1), y, n_rules)
            sse, grads = _error_and_gradient(wbar, dlog_mu, coef, U, y)
            train_error.append(np.sqrt(sse / m))
            chk = np.nan if Uc is None else float(np.sqrt(np.mean((_forward(kind, premises, coef, Uc) - yc) ** 2)))
            check_error.append(chk)
            score = train_error[-1] if Uc is None else chk
            if best is None or score < best[0]:
                best = (score, epoch, [P.copy() for P in premises], coef)
            steps.append(rule.update(train_error))
            stop = callback is not None and bool(callback(epoch, train_error[-1], chk))
            if stop or train_error[-1] <= self.tol or epoch == self.epochs - 1:
                break
            # backward pass: one normalised gradient step on the premises
            g_norm = np.sqrt(sum(float(np.sum(g**2)) for g in grads))
            if g_norm > 0:
                premises = [P - steps[-1] * g / g_norm for P, g in zip(premises, grads, strict=True)]

        _, self.best_epoch_, self.premises_, self.coef_ = best
        self.train_error_ = np.array(train_error)
        self.check_error_ = np.array(check_error)
        self.step_size_ = np.array(steps)
        self.n_iter_ = len(train_error)

    # ---- prediction

    def _check_fitted(self) -> None:
        if not hasattr(self, "coef_"):
            raise _not_fitted_error()(
                "This ANFISRegressor instance is not fitted yet: call `fit` with training data "
                "(or `load` a saved model) first"
            )

    def _scaled(self, X: ArrayLike) -> NDArray[np.float64]:
        self._check_fitted()
        X = _check_X(X, "X")
        if X.shape[1] != self.n_features_in_:
            raise SmarthandError(
                f"X has {X.shape[1]} features, but ANFISRegressor is expecting {self.n_features_in_} features as input "
                f"(`X` must have shape (m, {self.n_features_in_}), got {X.shape})"
            )
        return (X - self.x_offset_) / self.x_scale_

    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        """Network output.

        Parameters
        ----------
        X : array_like, shape (m, d)

        Returns
        -------
        y : ndarray, shape (m,)
        """
        U = self._scaled(X)
        return _forward(self._mf_kind, self.premises_, self.coef_, U)

    @property
    def _mf_kind(self) -> str:
        # the family the fitted premises belong to (set_params may since have changed `mf`)
        return "gbell" if self.premises_[0].shape[1] == 3 else "gauss"

    def score(self, X: ArrayLike, y: ArrayLike) -> float:
        r"""Coefficient of determination :math:`R^2 = 1 - \sum (y - o)^2 / \sum (y - \bar y)^2`.

        As in scikit-learn, a constant `y` scores 1.0 if predicted exactly and 0.0 otherwise.

        Parameters
        ----------
        X : array_like, shape (m, d)
        y : array_like, shape (m,)
            True outputs.

        Returns
        -------
        float
        """
        o = self.predict(X)
        y = _check_y(y, "y", len(o))
        ss_res = float(np.sum((y - o) ** 2))
        ss_tot = float(np.sum((y - y.mean()) ** 2))
        if ss_tot == 0.0:
            return 1.0 if ss_res == 0.0 else 0.0
        return 1.0 - ss_res / ss_tot

    # ---- persistence

    def _to_arrays(self, prefix: str = "") -> tuple[dict[str, Any], dict[str, NDArray]]:
        """The record of the fitted model (metadata, arrays), see `anfis_format.regressor_record`."""
        self._check_fitted()
        return anfis_format.regressor_record(self, mf=self._mf_kind, prefix=prefix)

    @classmethod
    def _from_arrays(cls, meta: dict[str, Any], data: dict[str, NDArray], prefix: str, where: str) -> ANFISRegressor:
        """The model of a record, see `anfis_format.regressor_from_record`."""
        model = anfis_format.regressor_from_record(
            cls, meta, data, membership_functions=MEMBERSHIP_FUNCTIONS, prefix=prefix, where=where
        )
        model.rules_ = _rule_grid(model.n_mfs_)
        _check_finite_on_training_range(model, prefix, where)
        return model

    def save(self, path: anfis_format.PathLike) -> None:
        """Write the fitted model to an ``.npz`` archive (format ``smarthand-anfis``, see `anfis_format`).

        Parameters
        ----------
        path : str, path-like or binary file
            Written exactly there (no suffix is added).
        """
        meta, arrays = self._to_arrays()
        anfis_format.write_archive(path, anfis_format.REGRESSOR_FORMAT, meta, arrays)

    @classmethod
    def load(cls, path: anfis_format.PathLike) -> ANFISRegressor:
        """Read a model written by `save`; its predictions are bit-for-bit those of the saved model.

        Parameters
        ----------
        path : str, path-like or binary file

        Raises
        ------
        SmarthandError
            If the file is missing, corrupt, truncated, of another format or of another version.
        """
        meta, data, where = anfis_format.read_archive(path, anfis_format.REGRESSOR_FORMAT)
        return cls._from_arrays(meta, data, "", where)
