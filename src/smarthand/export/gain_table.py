r"""The finite-time LQR's gain schedule as a constant table for a device: nodes, thinning, measured error.

The table is the fast Riccati solver's (`smarthand.control.riccati_fast`): at each node :math:`t_k` the gain
:math:`K = R^{-1}B^TP`, shape (n, 2n), and its first two time derivatives, all exact up to round-off (from
the Riccati equation itself), interpolated between nodes by the quintic Hermite (`smarthand._hermite`,
order 5: continuous value, rate and curvature). That is the schedule the compiled engine runs, so the C
controller's gain equals the package's to round-off.

The solver places nodes densely only in the fast transient near :math:`t_f`; far from it :math:`K(t)` is
nearly the infinite-time gain and its nodes are many more than the interpolant needs (their spacing is
capped for the conditioning of the one-step map, not for interpolation). `thin_schedule` keeps a subset
of the nodes, greedily, such that the quintic on the kept nodes stays within a relative tolerance of the
full schedule: a smaller table for a microcontroller's flash, at a stated and measured error.

`schedule_error` measures a table against the exact :math:`K(t)`, computed independently of any
interpolant by the exact one-step map of the Hamiltonian system from the nearest node at or after
:math:`t` (see `smarthand.control.riccati_fast`):
:math:`P(t) = (\Phi_{21} + \Phi_{22}P_k)(\Phi_{11} + \Phi_{12}P_k)^{-1}`, :math:`\Phi = e^{-\mathcal H (t_k - t)}`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError
from smarthand.control.gains import lqr_riccati
from smarthand.control.linearization import error_dynamics
from smarthand.control.riccati_fast import FastRiccatiSolution
from smarthand.models.scenario import Scenario

__all__ = ["ScheduleError", "exact_gain", "gain_schedule_table", "riccati_table", "schedule_error", "thin_schedule"]

#: Sample points per original interval at which `thin_schedule` checks a candidate interval.
_CHECKS_PER_INTERVAL = 4


def gain_schedule_table(scenario: Scenario, finger_name: str, *, tol: float | None = None) -> FastRiccatiSolution:
    """The finite-time LQR schedule of one finger as the C table holds it.

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    tol : float, optional
        Thin the nodes to those needed for the quintic to stay within ``tol`` of the full schedule, relative
        to :math:`\\max_t |K|` (`thin_schedule`), in ``[1e-12, 1e-2]``; None (default): every node of the solver.

    Returns
    -------
    FastRiccatiSolution
        The nodes ``t`` [s], ``P``, ``dP``, ``ddP`` of the table (its ``K_at`` is the table's gain).

    Raises
    ------
    SmarthandError
        If the Riccati equation could not be solved, or `tol` is out of range.
    """
    ric = lqr_riccati(scenario, finger_name, solver="fast")
    if not ric.success:
        raise SmarthandError(f"the Riccati equation of finger {finger_name!r} could not be solved: {ric.message}")
    return ric if tol is None else thin_schedule(ric, tol=tol)


def riccati_table(
    n: int, Q: ArrayLike, R: ArrayLike, F: ArrayLike, t0: float, tf: float, *, tol: float | None = None
) -> FastRiccatiSolution:
    """`gain_schedule_table` from the weights themselves (for a finger that is in no scenario: a hand preset's).

    Parameters
    ----------
    n : int
        Number of joints.
    Q, F : array_like, shape (2n, 2n)
        State and terminal weights.
    R : array_like, shape (n, n)
        Control weight.
    t0, tf : float
        Horizon [s].
    tol : float, optional
        As `gain_schedule_table`.

    Returns
    -------
    FastRiccatiSolution
    """
    from smarthand.control.riccati_fast import solve_riccati_fast

    A, B = error_dynamics(n)
    ric = solve_riccati_fast(A, B, Q, R, F, t0, tf)
    if not ric.success:
        raise SmarthandError(f"the Riccati equation could not be solved: {ric.message}")
    return ric if tol is None else thin_schedule(ric, tol=tol)


def _hermite(ta, tb, Va, dVa, ddVa, Vb, dVb, ddVb, t):
    """The quintic Hermite on one interval at times `t` (shape (k,)), values of shape (w,): shape (k, w)."""
    h = tb - ta
    u = ((np.asarray(t) - ta) / h)[:, None]
    va, aa, vb, ab = h * dVa, h * h * ddVa, h * dVb, h * h * ddVb
    c3 = 10.0 * (Vb - Va) - 6.0 * va - 4.0 * vb - 1.5 * aa + 0.5 * ab
    c4 = 15.0 * (Va - Vb) + 8.0 * va + 7.0 * vb + 1.5 * aa - ab
    c5 = 6.0 * (Vb - Va) - 3.0 * (va + vb) - 0.5 * (aa - ab)
    return Va + u * (va + u * (0.5 * aa + u * (c3 + u * (c4 + u * c5))))


def thin_schedule(solution: FastRiccatiSolution, *, tol: float) -> FastRiccatiSolution:
    """Keep the fewest nodes, greedily from :math:`t_0`, whose quintic stays within `tol` of `solution`.

    A candidate interval between kept nodes is accepted if, at every node of `solution` inside it and at
    points between them, the quintic built from the two end nodes' exact ``K``, ``dK``, ``ddK`` differs from
    `solution`'s own dense output by at most ``tol * max|K|``. Kept nodes keep their exact values.

    Parameters
    ----------
    solution : FastRiccatiSolution
        The full schedule.
    tol : float
        Relative tolerance (to the largest gain entry over the nodes), in ``[1e-12, 1e-2]``.

    Returns
    -------
    FastRiccatiSolution
        The same solution with only the kept nodes (``message`` says how many were kept).
    """
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 1e-12 <= tol <= 1e-2:
        raise SmarthandError(f"`tol` must be a number in [1e-12, 1e-2], got {tol!r}")
    t = solution.t
    m = len(t)
    G = solution.R_inv_Bt
    K, dK, ddK = (np.einsum("ij,kjl->kil", G, X).reshape(m, -1) for X in (solution.P, solution.dP, solution.ddP))
    limit = tol * float(np.max(np.abs(K)))
    frac = np.arange(1, _CHECKS_PER_INTERVAL) / _CHECKS_PER_INTERVAL
    keep = [0]
    i = 0
    while i < m - 1:
        j = i + 1
        while j + 1 < m:
            cand = j + 1
            # the full schedule at the original nodes inside and at points between them
            inner = t[i + 1 : cand]
            between = (t[i:cand, None] + frac[None, :] * np.diff(t[i : cand + 1])[:, None]).ravel()
            probe = np.concatenate([inner, between])
            want = solution.K_at(probe).reshape(len(probe), -1)
            got = _hermite(t[i], t[cand], K[i], dK[i], ddK[i], K[cand], dK[cand], ddK[cand], probe)
            if float(np.max(np.abs(got - want))) > limit:
                break
            j = cand
        keep.append(j)
        i = j
    idx = np.asarray(keep)
    return replace(
        solution,
        t=t[idx].copy(),
        P=solution.P[idx].copy(),
        dP=solution.dP[idx].copy(),
        ddP=solution.ddP[idx].copy(),
        message=f"{len(idx)} of {m} nodes kept for a quintic within {tol:g} (relative) of the full schedule",
    )


def exact_gain(scenario: Scenario, finger_name: str, t: ArrayLike) -> NDArray[np.float64]:
    """The exact finite-time LQR gain :math:`K(t)` by the one-step Hamiltonian map from the nearest later node.

    Independent of every interpolant: from the full schedule's node :math:`t_k \\ge t` (exact up to
    round-off), :math:`P(t) = (\\Phi_{21} + \\Phi_{22}P_k)(\\Phi_{11} + \\Phi_{12}P_k)^{-1}` with
    :math:`\\Phi = e^{-\\mathcal H (t_k - t)}` (`scipy.linalg.expm`).

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    t : array_like, shape (k,)
        Times in ``[t0, tf]`` [s].

    Returns
    -------
    K : ndarray, shape (k, n, 2n)
        [1/s^2, 1/s].
    """
    from scipy.linalg import expm  # loaded on use

    n = scenario.fingers[finger_name].finger.n_joints
    w = scenario.lqr[finger_name]
    A, B = error_dynamics(n)
    R_inv_Bt = np.linalg.solve(w.R, B.T)
    S = B @ R_inv_Bt
    Q = 0.5 * (w.Q + w.Q.T)
    H = np.block([[A, -S], [-Q, -A.T]])
    full = gain_schedule_table(scenario, finger_name)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    s = 2 * n
    out = np.empty((len(t), n, s))
    for r, tr in enumerate(t):
        k = min(int(np.searchsorted(full.t, tr, side="left")), len(full.t) - 1)
        Pk = full.P[k]
        Phi = expm(-H * (full.t[k] - tr))
        P = (Phi[s:, :s] + Phi[s:, s:] @ Pk) @ np.linalg.inv(Phi[:s, :s] + Phi[:s, s:] @ Pk)
        out[r] = R_inv_Bt @ (0.5 * (P + P.T))
    return out


@dataclass(frozen=True)
class ScheduleError:
    """How far a gain table is from the exact :math:`K(t)` over the horizon.

    Attributes
    ----------
    nodes : int
        Nodes of the table.
    samples : int
        Times at which it was measured (uniform over ``[t0, tf]``).
    max_abs : float
        Largest :math:`|K_{table}(t) - K(t)|` over the entries and times [1/s^2 or 1/s].
    max_rel : float
        `max_abs` divided by :math:`\\max_t |K(t)|`.
    worst_time : float
        Where it occurs [s].
    """

    nodes: int
    samples: int
    max_abs: float
    max_rel: float
    worst_time: float


def schedule_error(
    scenario: Scenario, finger_name: str, table: FastRiccatiSolution, *, samples: int = 4001
) -> ScheduleError:
    """Measure `table` against `exact_gain` at `samples` uniform times over ``[t0, tf]``.

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    table : FastRiccatiSolution
        A schedule (`gain_schedule_table`).
    samples : int
        Number of uniform times, >= 2.

    Returns
    -------
    ScheduleError
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise SmarthandError(f"`samples` must be an integer >= 2, got {samples!r}")
    t = np.linspace(scenario.t0, scenario.tf, samples)
    exact = exact_gain(scenario, finger_name, t)
    got = table.K_at(t)
    diff = np.abs(got - exact).reshape(samples, -1).max(axis=1)
    worst = int(np.argmax(diff))
    top = float(np.max(np.abs(exact)))
    return ScheduleError(
        nodes=len(table.t),
        samples=samples,
        max_abs=float(diff[worst]),
        max_rel=float(diff[worst]) / top,
        worst_time=float(t[worst]),
    )
