r"""Gain sweeps: one controller over a grid of two of its gains or weights, and the grid's best point.

A sweep (`gain_sweep`) runs a grid over two parameters of one controller
(``kp``, ``ki``, ``kd`` of a PID or PD; ``kp_scale``, ``ki_scale``, ``kd_scale``
multiplying the per-joint gains of ``pid_torque``; ``q_scale``, ``r_scale``
multiplying the LQR weights Q and R) under the scenario's conditions, in
batches (`smarthand.analysis.batches.run_batches`). Its cost per grid point
and finger is the integral of the squared tracking error,
:math:`\sum_j \int e_j^2\,dt` [rad^2 s]; `best_points` finds, per finger,
the point where it is least.

A point whose gains the control rate or the RK4 step cannot follow
(`smarthand.simulation.preparation.sampling_errors`) is not run: it fails, with that reason as its message,
and `smarthand.analysis.robustness.failure_reasons` groups the failed points by reason.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from smarthand import _limits
from smarthand._validation import SmarthandError
from smarthand.analysis._checks import choice
from smarthand.analysis.batches import merge_batches, run_batches
from smarthand.analysis.robustness import BYTES_PER_RUN, check_study_size
from smarthand.analysis.tables import Table, metric_columns
from smarthand.analysis.tuning import integral_squared_error
from smarthand.models.scenario import JointGains, LQRWeights, PIDGains, Scenario, ScenarioError
from smarthand.simulation import BatchRun
from smarthand.simulation.grid import control_step
from smarthand.simulation.metrics import METRIC_NAMES
from smarthand.simulation.preparation import condition_errors, sampling_errors

__all__ = ["SWEEP_PARAMETERS", "SweepResult", "best_points", "gain_sweep"]

#: Estimated memory of a sweep's run besides its rows [bytes]: each carries a scenario of its own (measured 5 kB).
BYTES_PER_POINT = BYTES_PER_RUN + 4096

#: Parameters a sweep can vary, per controller.
SWEEP_PARAMETERS = {
    "pid": ("kp", "ki", "kd"),
    "pid_torque": ("kp_scale", "ki_scale", "kd_scale"),
    "pd": ("kp", "kd"),
    "lqr": ("q_scale", "r_scale"),
    "lqr_inf": ("q_scale", "r_scale"),
}

_RMS = METRIC_NAMES.index("rms_error_rad")


@dataclass(frozen=True)
class SweepResult:
    """A sweep over two parameters: the tidy table and, per finger, the grid of the chosen cost.

    Attributes
    ----------
    table : Table
        One row per (x, y, finger, joint), with the metrics.
    x, y : tuple of (str, ndarray)
        Parameter names and values.
    cost : dict of str to ndarray, shape (len(y), len(x))
        Integral of the squared tracking error per finger [rad^2 s] (NaN where the run failed).
    controller : str
    elapsed_s : float
    """

    table: Table
    x: tuple[str, NDArray[np.float64]]
    y: tuple[str, NDArray[np.float64]]
    cost: dict[str, NDArray[np.float64]]
    controller: str
    elapsed_s: float


def _with_parameters(scenario: Scenario, controller: str, finger: str, values: dict[str, float]) -> Scenario:
    if controller in ("lqr", "lqr_inf"):
        w = scenario.lqr[finger]
        lqr = {**scenario.lqr, finger: LQRWeights(Q=w.Q * values["q_scale"], R=w.R * values["r_scale"], F=w.F)}
        return replace(scenario, lqr=lqr)
    if controller == "pid_torque":
        g = scenario.pid_torque[finger]
        scaled = JointGains(
            *(tuple(v * values.get(f"{k}_scale", 1.0) for v in getattr(g, k)) for k in ("kp", "ki", "kd"))
        )
        return replace(scenario, pid_torque={**scenario.pid_torque, finger: scaled})
    g = getattr(scenario, controller)
    return replace(scenario, **{controller: PIDGains(**{**g.__dict__, **values})})


def gain_sweep(
    scenario: Scenario,
    controller: str,
    x: tuple[str, Sequence[float]],
    y: tuple[str, Sequence[float]],
    *,
    fingers: Sequence[str] | None = None,
    dt: float = 1e-3,
    scheduler: str | None = None,
    chunk_size: int = 250,
    progress: Callable[[int], None] | None = None,
) -> SweepResult:
    """Run `controller` over the grid ``x x y`` of two of its parameters (`SWEEP_PARAMETERS`).

    Parameters
    ----------
    scenario : Scenario
        Model, motion and conditions of every run; the parameters not swept keep its values.
    controller : str
        A key of `SWEEP_PARAMETERS`.
    x, y : (str, sequence of float)
        Parameter name and values (> 0). A parameter not swept keeps the scenario's value
        (``q_scale`` and ``r_scale`` default to 1).
    fingers : sequence of str, optional
        Default all the scenario's fingers.
    dt : float
        RK4 step [s] (shortened to divide a control period).
    scheduler : str, optional
        Dask scheduler address (see `run_batches`).
    chunk_size : int
        Runs per parallel batch (see `run_batches`).
    progress : callable, optional
        Called with the number of finished runs, chunk by chunk.

    Returns
    -------
    SweepResult
    """
    start = time.perf_counter()
    if controller not in SWEEP_PARAMETERS:
        raise SmarthandError(f"`controller` of a sweep must be one of {sorted(SWEEP_PARAMETERS)}, got {controller!r}")
    allowed = SWEEP_PARAMETERS[controller]
    axes = []
    for label, (name, vals) in (("x", x), ("y", y)):
        if name not in allowed:
            raise SmarthandError(f"`{label}` parameter of {controller!r} must be one of {list(allowed)}, got {name!r}")
        if np.ndim(vals) == 1 and len(vals) > _limits.MAX_AXIS_POINTS:
            raise SmarthandError(
                f"`{label}` must hold at most {_limits.MAX_AXIS_POINTS} values (the limit MAX_AXIS_POINTS), "
                f"got {len(vals)}"
            )
        vals = np.asarray(vals, dtype=float)
        if vals.ndim != 1 or len(vals) < 1 or not np.all(np.isfinite(vals) & (vals > 0)):
            raise SmarthandError(f"`{label}` values must be a list of positive numbers, got {vals.tolist()!r}")
        axes.append((name, vals))
    if axes[0][0] == axes[1][0]:
        raise SmarthandError(f"`x` and `y` must be two different parameters, got {axes[0][0]!r} twice")
    fingers = choice(fingers or list(scenario.fingers), list(scenario.fingers), "fingers")
    (xn, xv), (yn, yv) = axes
    points = len(xv) * len(yv)
    joints = sum(scenario.fingers[f].finger.n_joints for f in fingers)
    check_study_size(
        points * len(fingers),
        points * joints,
        f"`x` x `y` = {len(xv)} x {len(yv)} points x {len(fingers)} fingers",
        per_run=BYTES_PER_POINT,
    )
    step = control_step(dt, scenario.conditions, scenario.dt_out, False)
    shared = condition_errors(scenario, conditions=scenario.conditions, step=step)
    if shared:  # the same for every point: the sweep as a whole is refused
        raise ScenarioError(shared)
    items, meta = [], []
    for name in fingers:
        for iy, vy in enumerate(yv):
            for ix, vx in enumerate(xv):
                values = {"q_scale": 1.0, "r_scale": 1.0} if controller in ("lqr", "lqr_inf") else {}
                values.update({xn: float(vx), yn: float(vy)})
                sc = _with_parameters(scenario, controller, name, values)
                refused = sampling_errors(sc, name, controller, conditions=sc.conditions, step=step)
                # a point the rate or step cannot follow is not run: it fails with the reason
                meta.append((name, ix, iy, None if refused else len(items), "; ".join(refused)))
                if not refused:
                    items.append(BatchRun(sc, name, controller))
    batch = (
        merge_batches(run_batches(items, dt=dt, scheduler=scheduler, chunk_size=chunk_size, progress=progress))
        if items
        else None  # every point refused
    )
    if progress is not None and len(items) < len(meta):
        progress(len(meta) - len(items))  # the points refused count as done
    span = scenario.tf - scenario.t0
    cost = {name: np.full((len(yv), len(xv)), np.nan) for name in fingers}
    tables = []
    for name, ix, iy, r, reason in meta:
        k = scenario.fingers[name].finger.n_joints
        if r is None:
            cols = _refused_columns(reason, k)
        else:
            if batch.success[r]:
                cost[name][iy, ix] = float(integral_squared_error(batch.values[r, _RMS, :k], span))
            cols = metric_columns(batch, slice(r, r + 1), k)
        tables.append(
            Table(
                {
                    xn: np.full(k, xv[ix]),
                    yn: np.full(k, yv[iy]),
                    "finger": np.full(k, name, dtype=object),
                    "joint": cols.pop("joint"),
                    **cols,
                }
            )
        )
    return SweepResult(
        table=Table.concat(tables),
        x=(xn, xv),
        y=(yn, yv),
        cost=cost,
        controller=controller,
        elapsed_s=time.perf_counter() - start,
    )


def _refused_columns(reason: str, k: int) -> dict[str, np.ndarray]:
    """The columns of `metric_columns` for a point that was not run: NaN metrics, failed, with the reason."""
    cols: dict[str, np.ndarray] = {name: np.full(k, np.nan) for name in METRIC_NAMES}
    cols["success"] = np.zeros(k, dtype=bool)
    cols["message"] = np.full(k, reason, dtype=object)
    cols["joint"] = np.arange(1, k + 1)
    return cols


def best_points(result: SweepResult) -> Table:
    """Per finger, the grid point of least cost, and how many points failed.

    Parameters
    ----------
    result : SweepResult

    Returns
    -------
    Table
        One row per finger (in the order of ``result.cost``): ``finger``, the two parameters' values at the
        best point (named as in ``result.x`` and ``result.y``), its cost ``ise_rad2_s`` [rad^2 s] (NaN, as
        the two values, where every point failed) and ``failed_points``.
    """
    (xn, xv), (yn, yv) = result.x, result.y
    best: dict[str, list] = {"finger": [], xn: [], yn: [], "ise_rad2_s": [], "failed_points": []}
    for finger, c in result.cost.items():
        best["finger"].append(finger)
        best["failed_points"].append(int(np.isnan(c).sum()))
        if np.isfinite(c).any():
            iy, ix = np.unravel_index(np.nanargmin(c), c.shape)
            best[xn].append(float(xv[ix]))
            best[yn].append(float(yv[iy]))
            best["ise_rad2_s"].append(float(c[iy, ix]))
        else:
            for k in (xn, yn, "ise_rad2_s"):
                best[k].append(math.nan)
    return Table({k: np.array(v, dtype=object if k == "finger" else None) for k, v in best.items()})
