r"""Tracking metrics of a closed-loop run, per joint, with :math:`e = q_d - q`.

* ``overshoot_pct`` = :math:`100\,\max(0, \max_t(-\mathrm{sign}(e(0))\,e(t)))/|e(0)|`:
  how far the error crosses to the other side of zero;
* ``settling_time_s``: the earliest time after which :math:`|e|` stays within
  2 % of :math:`|e(0)|` (linearly interpolated between samples; ``inf`` if it
  has not settled by the end);
* ``rms_error_rad``: :math:`\sqrt{\frac{1}{t_f - t_0}\int e^2 dt}`;
* ``iae_rad_s``: :math:`\int |e|\,dt`;
* ``final_error_rad``: :math:`e(t_f)`;
* ``peak_torque_Nm``: :math:`\max_t |\tau|`;
* ``effort_N2m2s``: :math:`\int \tau^2 dt`.

Integrals use the trapezoidal rule on the output grid. When
:math:`e(0) = 0` for a joint, the 2 % band and the overshoot are taken relative
to :math:`\max_t |e|` instead (and are 0 if the error is identically zero).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError

__all__ = ["Metrics", "METRIC_NAMES", "tracking_metrics", "settling_time"]

METRIC_NAMES = (
    "overshoot_pct",
    "settling_time_s",
    "rms_error_rad",
    "iae_rad_s",
    "final_error_rad",
    "peak_torque_Nm",
    "effort_N2m2s",
)


@dataclass(frozen=True)
class Metrics:
    """Per-joint metrics of one run; each field is a tuple with one float per joint (see module docs)."""

    overshoot_pct: tuple[float, ...]
    settling_time_s: tuple[float, ...]
    rms_error_rad: tuple[float, ...]
    iae_rad_s: tuple[float, ...]
    final_error_rad: tuple[float, ...]
    peak_torque_Nm: tuple[float, ...]
    effort_N2m2s: tuple[float, ...]

    def as_dict(self) -> dict[str, list[float]]:
        """``{metric: [per joint]}``."""
        return {k: list(v) for k, v in asdict(self).items()}


def settling_time(t: NDArray[np.float64], e: NDArray[np.float64], band: float) -> float:
    """Earliest time after which ``|e| <= band`` holds to the end [s]; ``inf`` if it never settles.

    Parameters
    ----------
    t : ndarray, shape (m,)
    e : ndarray, shape (m,)
    band : float
        Absolute band, >= 0.
    """
    outside = np.abs(e) > band
    if not outside.any():
        return float(t[0])
    last = int(np.flatnonzero(outside)[-1])
    if last == len(t) - 1:
        return float("inf")
    # the band is crossed between samples `last` and `last + 1`
    a, b = abs(e[last]), abs(e[last + 1])
    frac = (a - band) / (a - b) if a != b else 0.0
    return float(t[last] + frac * (t[last + 1] - t[last]))


def tracking_metrics(t: NDArray[np.float64], e: NDArray[np.float64], tau: NDArray[np.float64]) -> Metrics:
    """Metrics per joint from sampled error and torque.

    Parameters
    ----------
    t : ndarray, shape (m,)
        Sample times [s], increasing.
    e : ndarray, shape (m, n)
        Tracking error ``q_d - q`` [rad].
    tau : ndarray, shape (m, n)
        Torques [N m].

    Returns
    -------
    Metrics
        One value per joint of each metric (see the module docs for their definitions).

    Examples
    --------
    An error falling linearly from 1 rad to 0 (joint 1) and one crossing from 0.1 to -0.1 rad
    (joint 2) over 1 s, under a constant 0.01 N m:

    >>> import numpy as np
    >>> from smarthand.analysis import tracking_metrics
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> e = np.column_stack([1.0 - t, 0.1 * (1.0 - 2.0 * t)])
    >>> m = tracking_metrics(t, e, np.full_like(e, 0.01))
    >>> m.overshoot_pct
    (0.0, 100.0)
    >>> np.round(m.settling_time_s, 6)      # within 2 % of |e(0)| from 0.98 s on; joint 2 never settles
    array([0.98,  inf])
    >>> np.round(m.rms_error_rad, 4)        # sqrt(1/3) and 0.1 sqrt(1/3)
    array([0.5774, 0.0577])
    """
    t, e, tau = np.asarray(t, dtype=float), np.asarray(e, dtype=float), np.asarray(tau, dtype=float)
    if t.ndim != 1 or len(t) < 2 or e.shape[:1] != t.shape or tau.shape != e.shape:
        raise SmarthandError(
            f"`t`, `e`, `tau` must hold at least 2 samples with shapes (m,), (m, n), (m, n); "
            f"got {t.shape}, {e.shape}, {tau.shape}"
        )
    out: dict[str, list[float]] = {k: [] for k in METRIC_NAMES}
    span = float(t[-1] - t[0])
    for j in range(e.shape[1]):
        ej, tj = e[:, j], tau[:, j]
        ref = abs(ej[0]) if ej[0] != 0 else float(np.max(np.abs(ej)))
        sign = np.sign(ej[0]) if ej[0] != 0 else np.sign(ej[np.argmax(np.abs(ej))])
        if ref == 0:
            out["overshoot_pct"].append(0.0)
            out["settling_time_s"].append(float(t[0]))
        else:
            out["overshoot_pct"].append(float(100.0 * max(0.0, float(np.max(-sign * ej))) / ref))
            out["settling_time_s"].append(settling_time(t, ej, 0.02 * ref))
        out["rms_error_rad"].append(float(np.sqrt(np.trapezoid(ej**2, t) / span)))
        out["iae_rad_s"].append(float(np.trapezoid(np.abs(ej), t)))
        out["final_error_rad"].append(float(ej[-1]))
        out["peak_torque_Nm"].append(float(np.max(np.abs(tj))))
        out["effort_N2m2s"].append(float(np.trapezoid(tj**2, t)))
    return Metrics(**{k: tuple(v) for k, v in out.items()})
