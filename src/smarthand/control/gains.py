r"""The gains of the registered controllers, computed from a scenario's weights (eqs. 35-38).

* `lqr_riccati`: :math:`P(t)` of the finite-time LQR, by either solver, memoised on the weights and horizon;
* `lqr_infinite_gain`: :math:`K = R^{-1}B^TP` from the algebraic Riccati equation;
* `pd_gain`: the computed-torque PD as a gain on :math:`[e, \dot e]`;
* `tuned_pid_gains`: the GA-tuned PID gains that `smarthand.analysis.tuning.tune_scenario` stored in the scenario.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.control.linearization import error_dynamics
from smarthand.control.riccati import RiccatiSolution, solve_differential_riccati
from smarthand.control.riccati_fast import FastRiccatiSolution, solve_riccati_fast
from smarthand.models.scenario import LQRWeights, PIDGains, Scenario

__all__ = ["RICCATI_SOLVERS", "lqr_infinite_gain", "lqr_riccati", "pd_gain", "tuned_pid_gains"]

#: Solvers of the differential Riccati equation: adaptive DOP853 (`solve_differential_riccati`, the
#: reference) and the exact-at-nodes Hamiltonian stepper (`solve_riccati_fast`, what the compiled engine uses).
RICCATI_SOLVERS = ("dop853", "fast")


def lqr_riccati(
    scenario: Scenario, finger_name: str, *, solver: str = "dop853"
) -> RiccatiSolution | FastRiccatiSolution:
    """The Riccati solution of one finger's LQR over the scenario's horizon (memoised on weights and horizon).

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    solver : {"dop853", "fast"}
        See `RICCATI_SOLVERS`.

    Returns
    -------
    RiccatiSolution or FastRiccatiSolution
        Check ``success`` before use (the controllers do).

    Examples
    --------
    >>> import smarthand as sh
    >>> ric = lqr_riccati(sh.default_scenario(), "thumb", solver="fast")
    >>> ric.K_at(0.0).shape
    (2, 4)
    """
    if solver not in RICCATI_SOLVERS:
        raise SmarthandError(f"`solver` must be one of {list(RICCATI_SOLVERS)}, got {solver!r}")
    n = scenario.fingers[finger_name].finger.n_joints
    return _riccati(n, scenario.lqr[finger_name], scenario.t0, scenario.tf, solver)


@lru_cache(maxsize=256)
def _riccati(n: int, w: LQRWeights, t0: float, tf: float, solver: str) -> RiccatiSolution | FastRiccatiSolution:
    A, B = error_dynamics(n)
    solve = solve_riccati_fast if solver == "fast" else solve_differential_riccati
    return solve(A, B, w.Q, w.R, w.F, t0, tf)


def lqr_infinite_gain(scenario: Scenario, finger_name: str) -> NDArray[np.float64]:
    """The infinite-time LQR gain :math:`K = R^{-1}B^TP` with :math:`P` from the algebraic Riccati equation.

    Uses the finger's ``Q`` and ``R`` (``F`` plays no part over an infinite horizon).

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.

    Returns
    -------
    ndarray, shape (n, 2n)
        [1/s^2, 1/s].

    Raises
    ------
    SmarthandError
        If the algebraic Riccati equation has no stabilizing solution.
    """
    finger = scenario.fingers[finger_name].finger
    w = scenario.lqr[finger_name]
    from scipy.linalg import solve_continuous_are  # loaded on use

    A, B = error_dynamics(finger.n_joints)
    try:
        P = solve_continuous_are(A, B, w.Q, w.R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SmarthandError(
            f"the algebraic Riccati equation of finger {finger_name!r} has no solution: {exc}"
        ) from None
    return np.linalg.solve(w.R, B.T @ P)


def pd_gain(scenario: Scenario, finger_name: str) -> NDArray[np.float64]:
    """The computed-torque PD as a gain on ``[e, de]``: ``[Kp I, Kd I]``, shape (n, 2n).

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    """
    n = scenario.fingers[finger_name].finger.n_joints
    return np.hstack([scenario.pd.kp * np.eye(n), scenario.pd.kd * np.eye(n)])


def tuned_pid_gains(scenario: Scenario, finger_name: str) -> PIDGains:
    """The GA-tuned PID gains of one finger, as stored in ``scenario.tuned_pid``.

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.

    Raises
    ------
    SmarthandError
        If the scenario carries no tuned gains for that finger: tuning runs closed loops, so it is a step of
        the analysis stage (`smarthand.analysis.tuning.tune_scenario`) that produces a tuned scenario.
    """
    tuned = scenario.tuned_pid
    if finger_name not in tuned:
        raise SmarthandError(
            f"controller 'pid_ga' needs GA-tuned gains for finger {finger_name!r}: tune the scenario first with "
            "smarthand.analysis.tuning.tune_scenario(scenario)"
        )
    return tuned[finger_name]
