r"""Gains of the paper's PID tuned by a genetic algorithm: the ``pid_ga`` controller.

The authors' follow-up work tunes the PID gains with a genetic algorithm that
minimises the squared tracking error. Here the search is SciPy's differential
evolution (the GA of `smarthand.kinematics.ik.ga`) over
:math:`(\log_{10} K_P, \log_{10} K_I, \log_{10} K_D)` within the scenario's
bounds (``[controllers.pid_ga]``), and the cost of a candidate is the
integral of the squared tracking error of one finger, summed over its joints,

.. math:: J = \sum_j \int_{t_0}^{t_f} e_j(t)^2\,dt \quad [\mathrm{rad^2\,s}],

from a closed loop run by the compiled engine under the scenario's own
conditions (model error, noise, actuator limits, sampling). Each generation
is one parallel batch. A candidate whose run diverges costs `DIVERGED_COST`.
On a perfect, unlimited plant faster is always better, so the search then ends
on its upper bounds: the bounds, or realistic conditions, are what make the
optimum finite.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from smarthand._validation import SmarthandError
from smarthand.models.scenario import PIDGains, Scenario
from smarthand.simulation.compiled import BatchRun, simulate_batch

__all__ = ["DIVERGED_COST", "PIDTuningResult", "integral_squared_error", "tune_pid", "tune_scenario"]

#: Cost of a candidate whose closed loop diverged [rad^2 s].
DIVERGED_COST = 1e6


@dataclass(frozen=True)
class PIDTuningResult:
    """The outcome of `tune_pid`.

    Attributes
    ----------
    gains : PIDGains
        The best gains found [1/s^2, 1/s^3, 1/s].
    cost : float
        Their integral of the squared tracking error [rad^2 s].
    nfev : int
        Closed loops run.
    nit : int
        Generations.
    success : bool
    message : str
        The optimizer's message.
    """

    gains: PIDGains
    cost: float
    nfev: int
    nit: int
    success: bool
    message: str


def integral_squared_error(rms, span: float):
    """:math:`\\sum_j \\int e_j^2 dt` from the per-joint RMS errors over `span`.

    Parameters
    ----------
    rms : array_like, shape (..., n)
        RMS tracking error of each joint [rad]; NaN entries are left out of the sum.
    span : float
        Length of the run the RMS errors were taken over [s].

    Returns
    -------
    J : ndarray or float, shape (...)
        :math:`\\sum_j \\mathrm{rms}_j^2 \\cdot \\mathrm{span}` [rad^2 s].
    """
    rms = np.asarray(rms, dtype=float)
    return np.nansum(rms**2, axis=-1) * span


# One tuning at a time per process, so that concurrent callers of the same scenario wait for its result. The
# tuning runs batches (which take the engine's batch lock); no batch ever tunes, so the two locks are always
# taken in this order and cannot deadlock.
_LOCK = threading.Lock()


def tune_pid(scenario: Scenario, finger_name: str, *, dt: float = 1e-3) -> PIDTuningResult:
    """Tune the paper's PID for one finger of `scenario` by differential evolution (memoised per scenario).

    Parameters
    ----------
    scenario : Scenario
        Its ``pid_ga`` holds the bounds, seed and budget; its conditions are those tuned for.
    finger_name : str
        A key of ``scenario.fingers``.
    dt : float
        RK4 step of the closed loops [s].

    Returns
    -------
    PIDTuningResult

    Raises
    ------
    SmarthandError
        If every candidate diverged.
    """
    if finger_name not in scenario.fingers:
        raise SmarthandError(f"`finger` must be one of {sorted(scenario.fingers)}, got {finger_name!r}")
    # what cannot change the PID's closed loops is normalised away, so that e.g. a tuned scenario hits the memo
    key = replace(scenario, tuned_pid={}, compare=(), pid=PIDGains(1.0, 1.0, 1.0))
    with _LOCK:
        return _tune(key, finger_name, float(dt))


def tune_scenario(scenario: Scenario, fingers: Sequence[str] | None = None, *, dt: float = 1e-3) -> Scenario:
    """The scenario with GA-tuned PID gains for `fingers` in ``tuned_pid``: what the ``pid_ga`` controller runs.

    Parameters
    ----------
    scenario : Scenario
    fingers : sequence of str, optional
        Fingers to tune; default all of the scenario's.
    dt : float
        RK4 step of the tuning's closed loops [s].

    Returns
    -------
    Scenario
        Equal to `scenario` but for ``tuned_pid`` (gains already there for other fingers are kept).

    Examples
    --------
    >>> import dataclasses, smarthand as sh
    >>> from smarthand.analysis.tuning import tune_scenario
    >>> short = dataclasses.replace(sh.default_scenario(), tf=2.0)
    >>> tuned = tune_scenario(short, ["thumb"])
    >>> sorted(tuned.tuned_pid)
    ['thumb']
    """
    names = list(scenario.fingers) if fingers is None else list(fingers)
    tuned = dict(scenario.tuned_pid)
    for name in names:
        tuned[name] = tune_pid(scenario, name, dt=dt).gains
    return replace(scenario, tuned_pid=tuned)


@lru_cache(maxsize=64)
def _tune(scenario: Scenario, finger_name: str, dt: float) -> PIDTuningResult:
    spec = scenario.pid_ga
    bounds = [tuple(np.log10(b)) for b in (spec.kp, spec.ki, spec.kd)]
    span = scenario.tf - scenario.t0
    nfev = 0

    def cost(X):  # X: (3, population) log10 gains
        nonlocal nfev
        runs = [BatchRun(replace(scenario, pid=PIDGains(*(10.0**x))), finger_name, "pid") for x in X.T]
        nfev += len(runs)
        batch = simulate_batch(runs, dt=dt)
        J = integral_squared_error(batch.metric("rms_error_rad"), span)
        return np.where(batch.success, J, DIVERGED_COST)

    from scipy.optimize import differential_evolution  # here: 0.2 s to import

    res = differential_evolution(
        cost,
        bounds,
        seed=spec.seed,
        popsize=spec.popsize,
        maxiter=spec.maxiter,
        vectorized=True,
        updating="deferred",
        polish=False,
        tol=1e-6,
    )
    if not res.fun < DIVERGED_COST:
        raise SmarthandError(
            f"the GA-tuned PID of finger {finger_name!r}: every candidate diverged within controllers.pid_ga's bounds"
        )
    return PIDTuningResult(
        gains=PIDGains(*(float(v) for v in 10.0**res.x)),
        cost=float(res.fun),
        nfev=nfev,
        nit=int(res.nit),
        success=bool(res.success),
        message=str(res.message),
    )
