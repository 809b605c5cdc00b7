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
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import differential_evolution

from smarthand._validation import SmarthandError
from smarthand.models.scenario import PIDGains, Scenario

__all__ = ["DIVERGED_COST", "PIDTuningResult", "integral_squared_error", "tune_pid"]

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
    """:math:`\\sum_j \\int e_j^2 dt` from the per-joint RMS errors [rad] over `span` [s], shape (..., n) -> (...)."""
    rms = np.asarray(rms, dtype=float)
    return np.nansum(rms**2, axis=-1) * span


_MEMO: dict[tuple, PIDTuningResult] = {}
_LOCK = threading.Lock()


def tune_pid(scenario: Scenario, finger_name: str, *, dt: float = 1e-3) -> PIDTuningResult:
    """Tune the paper's PID for one finger of `scenario` by differential evolution (memoised per scenario).

    Parameters
    ----------
    scenario : Scenario
        Its ``pid_ga`` holds the bounds, seed and budget; its conditions are those tuned for.
    finger_name : str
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
    # everything the closed loops depend on (fields, not `raw`: a scenario changed with `replace` keeps its key honest)
    sc = scenario
    key = repr((sc.fingers[finger_name], sc.conditions, sc.pid_ga, sc.t0, sc.tf, sc.dt_out, sc.gravity, sc.ik_options))
    key = (key, finger_name, dt)
    with _LOCK:  # one tuning at a time per process: concurrent callers of the same scenario wait for its result
        if key not in _MEMO:
            _MEMO[key] = _tune(scenario, finger_name, dt)
            if len(_MEMO) > 64:
                _MEMO.pop(next(iter(_MEMO)))
        return _MEMO[key]


def _tune(scenario: Scenario, finger_name: str, dt: float) -> PIDTuningResult:
    from smarthand.simulation.compiled import BatchRun, simulate_batch  # the engine sits after the analysis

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
