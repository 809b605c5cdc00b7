r"""Time grids of a run: the output samples (shared by both routes) and the compiled engine's RK4 steps."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from numpy.typing import NDArray

from smarthand._limits import MAX_STEPS  # most RK4 steps of one run (see smarthand._limits)
from smarthand._validation import SmarthandError
from smarthand.models.conditions import Conditions

__all__ = [
    "MAX_STEPS",
    "StepGrid",
    "check_graded",
    "check_positive",
    "control_step",
    "output_times",
    "run_step_grid",
    "step_grid",
]


def check_positive(value: float, name: str, unit: str, *, allow_inf: bool = False) -> float:
    """`value` as a float if it is a positive number (or inf with `allow_inf`), else a one-line error.

    Parameters
    ----------
    value : float
    name : str
        The parameter's name, for the message.
    unit : str
        Its unit, for the message.
    allow_inf : bool
        Whether inf is accepted.
    """
    number = not isinstance(value, bool) and isinstance(value, (int, float, np.floating))
    if not number or not value > 0 or (value == math.inf and not allow_inf):
        what = "a positive number" + (" or inf" if allow_inf else "")
        raise SmarthandError(f"`{name}` must be {what} [{unit}], got {value!r}")
    return float(value)


def output_times(t0: float, tf: float, dt_out: float) -> NDArray[np.float64]:
    """The output samples of a run: ``t0 + k dt_out`` up to `tf`, and `tf` itself [s].

    Parameters
    ----------
    t0, tf : float
        Time span [s], ``tf > t0``.
    dt_out : float
        Sampling [s]; ``tf - t0`` need not be a multiple of it.
    """
    steps = int(np.floor((tf - t0) / dt_out + 1e-9))
    t_out = t0 + dt_out * np.arange(steps + 1)
    if t_out[-1] < tf - 1e-12 * max(1.0, abs(tf)):
        t_out = np.append(t_out, tf)
    t_out[-1] = min(t_out[-1], tf)
    return t_out


@dataclass(frozen=True)
class StepGrid:
    """The fixed-step grid of one run.

    Attributes
    ----------
    t_out : ndarray, shape (m,)
        Output times [s], as the SciPy route samples them.
    ts : ndarray, shape (N + 1,)
        Step times [s]; every output time is one of them.
    out_steps : ndarray of int, shape (m,)
        Index in `ts` of each output time.
    step : float
        The longest step [s] (that of the output intervals of full length, after any initial transient).
    """

    t_out: NDArray[np.float64]
    ts: NDArray[np.float64]
    out_steps: NDArray[np.int64]
    step: float

    @cached_property
    def stage_times(self) -> NDArray[np.float64]:
        """RK4 stage times ``t_0, (t_0 + t_1)/2, t_1, ...`` [s], shape (2N + 1,), read-only; ``[2k]`` is ``ts[k]``.

        Built on first use (the compiled loop computes its midpoints itself; a callable reference is sampled
        here).
        """
        ts = self.ts
        stage = np.empty(2 * len(ts) - 1)
        stage[0::2] = ts
        stage[1::2] = 0.5 * (ts[:-1] + ts[1:])
        stage.flags.writeable = False
        return stage

    @property
    def n_steps(self) -> int:
        """Number of RK4 steps ``N``."""
        return len(self.ts) - 1


@lru_cache(maxsize=32)
def step_grid(
    t0: float, tf: float, *, dt: float, dt_out: float, dt_initial: float | None = None, rate: float = 0.0
) -> StepGrid:
    r"""The RK4 step grid from `t0` to `tf` with steps of at most `dt` that land on every output time.

    Output times are those of the SciPy route: ``t0 + k dt_out`` and ``tf``.
    Each output interval ``[t_j, t_j + l]`` is cut into ``ceil(l / h(t_j))`` equal steps, with
    :math:`h(t) = dt` — or, with `dt_initial`, a grid graded over the initial transient:

    .. math:: h(t) = \min\left(dt,\; dt_{initial}\, e^{\lambda (t - t_0) / 5}\right),

    where :math:`\lambda` is `rate`, the decay rate of the closed loop's fastest mode. The mode's amplitude
    falls as :math:`e^{-\lambda t}` while RK4's local error on it grows as :math:`h^5`, so this keeps that
    error about constant as the step grows: a run whose error is made in its initial transient (the
    initial error exciting a fast mode) gets the accuracy of `dt_initial` at nearly the cost of `dt`.

    Parameters
    ----------
    t0, tf : float
        Time span [s], ``tf > t0``.
    dt : float
        Largest step [s].
    dt_out : float
        Output sampling [s].
    dt_initial : float, optional
        The step at `t0` [s], ``<= dt``; default `dt` (a uniform grid).
    rate : float
        :math:`\lambda` [1/s], >= 0: how fast the step grows from `dt_initial` (0: it stays `dt_initial`).
    """
    dt = check_positive(dt, "dt", "s")
    dt_out = check_positive(dt_out, "dt_out", "s")
    if dt_initial is not None:
        dt_initial = check_positive(dt_initial, "dt_initial", "s")
        if dt_initial > dt:
            raise SmarthandError(f"`dt_initial` must be at most `dt` = {dt:g} s, got {dt_initial:g}")
    if isinstance(rate, bool) or not isinstance(rate, (int, float, np.floating)) or not 0 <= rate < math.inf:
        raise SmarthandError(f"`rate` must be a finite number >= 0 [1/s], got {rate!r}")
    if not (math.isfinite(t0) and math.isfinite(tf) and tf > t0):
        raise SmarthandError(f"`tf` must be finite and greater than `t0` = {t0}, got {tf}")
    smallest = min(dt if dt_initial is None else dt_initial, dt_out)
    if (tf - t0) / smallest > MAX_STEPS:  # bounds the graded grid too, whose steps are all >= dt_initial
        name = "`dt`" if dt_initial is None else "`dt_initial`"
        raise SmarthandError(
            f"{name} must give at most {MAX_STEPS:.0e} RK4 steps over [t0, tf]: at least "
            f"{(tf - t0) / MAX_STEPS:.3g} s, got {smallest:g}"
        )
    t_out = output_times(t0, tf, dt_out)
    lengths = np.diff(t_out)
    h = np.full(len(lengths), dt)
    if dt_initial is not None:
        with np.errstate(over="ignore"):
            h = np.minimum(dt, dt_initial * np.exp(rate * (t_out[:-1] - t0) / 5.0))
    per = np.maximum(1, np.ceil(lengths / h - 1e-9)).astype(np.int64)
    total = int(per.sum())
    ts = np.empty(total + 1)
    if np.all(per == per[0]):  # the same steps in every output interval: its fractions broadcast, in place
        steps = ts[:-1].reshape(len(lengths), per[0])
        np.multiply(lengths[:, None], np.arange(per[0]) / per[0], out=steps)
        steps += t_out[:-1, None]
    else:
        owner = np.repeat(np.arange(len(lengths)), per)
        first = np.concatenate([[0], np.cumsum(per)[:-1]])
        j = np.arange(total) - first[owner]
        ts[:-1] = t_out[owner] + lengths[owner] * (j / per[owner])
    ts[-1] = t_out[-1]
    out_steps = np.concatenate([[0], np.cumsum(per)]).astype(np.int64)
    for arr in (t_out, ts, out_steps):
        arr.flags.writeable = False
    return StepGrid(t_out=t_out, ts=ts, out_steps=out_steps, step=float(np.max(lengths / per)))


def control_step(dt: float, conditions: Conditions, dt_out: float, zoh: bool) -> float:
    """The largest step <= `dt` that divides both the control period and `dt_out` (so that samples fall on steps).

    Parameters
    ----------
    dt : float
        Largest RK4 step [s].
    conditions : Conditions
        Its ``control.period`` (0: continuous control, `dt` itself is returned).
    dt_out : float
        Output sampling [s].
    zoh : bool
        Zero-order-hold sampling every step (cannot be combined with a control rate).

    Raises
    ------
    SmarthandError
        If none of the 1000 largest steps ``period / m <= dt`` divides `dt_out`, or `sampling` "zoh" is
        asked with a control rate.
    """
    dt = check_positive(dt, "dt", "s")
    period = conditions.control.period
    if period <= 0:
        return dt
    if zoh:
        raise SmarthandError(
            f"`sampling` 'zoh' samples every step; it cannot be combined with conditions.control.rate = "
            f"{conditions.control.rate:g} Hz: use sampling='stage' (the default) with the control rate"
        )
    first = math.ceil(period / dt - 1e-9)
    for m in range(first, first + 1000):
        ratio = dt_out * m / period  # output interval in steps of period / m
        if abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio) and round(ratio) >= 1:
            return period / m
    raise SmarthandError(
        f"conditions.control.rate: no RK4 step <= {dt:g} s divides both the control period {period:g} s and the "
        f"output sampling {dt_out:g} s; choose a rate whose period and dt_out share a divisor, got "
        f"{conditions.control.rate:g} Hz"
    )


def run_step_grid(
    t0: float,
    tf: float,
    *,
    step: float,
    dt_out: float,
    conditions: Conditions,
    dt_initial: float | None = None,
    rate: float = 0.0,
    zoh: bool = False,
) -> StepGrid:
    """The step grid of a compiled run: uniform, or graded over the initial transient (`step_grid`).

    Parameters
    ----------
    t0, tf : float
        Time span [s].
    step : float
        The run's largest step [s] (after `control_step`).
    dt_out : float
        Output sampling [s].
    conditions : Conditions
        The run's conditions: with a control rate the steps divide its period and cannot be graded.
    dt_initial : float, optional
        The step at `t0` [s]; default a uniform grid.
    rate : float
        Decay rate of the loop's fastest mode [1/s] (`smarthand.simulation.preparation.transient_rate`).
    zoh : bool
        Zero-order-hold sampling every step.

    Raises
    ------
    SmarthandError
        If `dt_initial` is given with a control rate.
    """
    if dt_initial is None:
        return step_grid(t0, tf, dt=step, dt_out=dt_out)
    check_graded(conditions, zoh=zoh)
    return step_grid(t0, tf, dt=step, dt_out=dt_out, dt_initial=dt_initial, rate=rate)


def check_graded(conditions: Conditions, *, zoh: bool = False) -> None:
    """Refuse a graded grid (`dt_initial`) for a sampled controller: a control rate, or one sample per step.

    Parameters
    ----------
    conditions : Conditions
    zoh : bool
        Zero-order-hold sampling every step (the sampling period would vary with the step).
    """
    if zoh:
        raise SmarthandError(
            "`dt_initial` grades the steps of a continuous-time controller; with sampling 'zoh' the controller "
            "samples every step, so its period would vary: leave `dt_initial` out or use sampling='stage'"
        )
    if conditions.control.period > 0:
        raise SmarthandError(
            "`dt_initial` grades the steps of a continuous-time controller; with conditions.control.rate = "
            f"{conditions.control.rate:g} Hz the steps divide the control period: leave `dt_initial` out"
        )
