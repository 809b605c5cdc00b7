r"""Time grids of a run: the output samples (shared by both routes) and the compiled engine's RK4 steps."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from smarthand._limits import MAX_STEPS  # most RK4 steps of one run (see smarthand._limits)
from smarthand._validation import SmarthandError
from smarthand.models.conditions import Conditions

__all__ = ["MAX_STEPS", "StepGrid", "check_positive", "control_step", "output_times", "step_grid"]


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
    stage_times : ndarray, shape (2N + 1,)
        RK4 stage times ``t_0, t_0 + h_0/2, t_1, t_1 + h_1/2, ...`` [s]; ``stage_times[2k] = ts[k]``.
    step : float
        The step used [s] (of the output intervals of full length).
    """

    t_out: NDArray[np.float64]
    ts: NDArray[np.float64]
    out_steps: NDArray[np.int64]
    stage_times: NDArray[np.float64]
    step: float

    @property
    def n_steps(self) -> int:
        """Number of RK4 steps ``N``."""
        return len(self.ts) - 1


@lru_cache(maxsize=32)
def step_grid(t0: float, tf: float, *, dt: float, dt_out: float) -> StepGrid:
    """The RK4 step grid from `t0` to `tf` with steps of at most `dt` that land on every output time.

    Output times are those of the SciPy route: ``t0 + k dt_out`` and ``tf``.
    Each output interval of length ``l`` is cut into ``ceil(l / dt)`` equal steps.

    Parameters
    ----------
    t0, tf : float
        Time span [s], ``tf > t0``.
    dt : float
        Largest step [s].
    dt_out : float
        Output sampling [s].
    """
    dt = check_positive(dt, "dt", "s")
    dt_out = check_positive(dt_out, "dt_out", "s")
    if not (math.isfinite(t0) and math.isfinite(tf) and tf > t0):
        raise SmarthandError(f"`tf` must be finite and greater than `t0` = {t0}, got {tf}")
    if (tf - t0) / min(dt, dt_out) > MAX_STEPS:
        raise SmarthandError(
            f"`dt` must give at most {MAX_STEPS:.0e} RK4 steps over [t0, tf]: at least "
            f"{(tf - t0) / MAX_STEPS:.3g} s, got {min(dt, dt_out):g}"
        )
    t_out = output_times(t0, tf, dt_out)
    lengths = np.diff(t_out)
    per = np.maximum(1, np.ceil(lengths / dt - 1e-9)).astype(np.int64)
    total = int(per.sum())
    owner = np.repeat(np.arange(len(lengths)), per)
    first = np.concatenate([[0], np.cumsum(per)[:-1]])
    j = np.arange(total) - first[owner]
    ts = np.empty(total + 1)
    ts[:-1] = t_out[owner] + lengths[owner] * (j / per[owner])
    ts[-1] = t_out[-1]
    out_steps = np.concatenate([[0], np.cumsum(per)]).astype(np.int64)
    stage = np.empty(2 * total + 1)
    stage[0::2] = ts
    stage[1::2] = 0.5 * (ts[:-1] + ts[1:])
    for arr in (t_out, ts, out_steps, stage):
        arr.flags.writeable = False
    return StepGrid(t_out=t_out, ts=ts, out_steps=out_steps, stage_times=stage, step=float(np.max(lengths / per)))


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
