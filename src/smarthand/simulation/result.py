"""The result of a closed-loop run, and how a run that diverged is reported (both routes)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError

__all__ = ["RUNAWAY_TORQUE", "SimulationDivergedError", "SimulationResult", "divergence_message"]


#: Torques above this magnitude [N m] mean the closed loop has run away (a finger's are ~1e-2 N m).
RUNAWAY_TORQUE = 1e3


class SimulationDivergedError(SmarthandError):
    """The closed loop produced a non-finite state or a runaway torque."""


def divergence_message(t: float, name: str, joint: int, value: float, unit: str, limit: float) -> str:
    """The one-line report of a run that diverged: when, which quantity of which joint, and why.

    Parameters
    ----------
    t : float
        Time [s].
    name : str
        ``"q"``, ``"dq"`` or ``"tau"``.
    joint : int
        Joint index, from 0.
    value : float
        The offending value.
    unit : str
        Its unit.
    limit : float
        The torque magnitude treated as divergence [N m].
    """
    what = "non-finite" if not np.isfinite(value) else f"above {limit:g} {unit} in magnitude"
    return f"the simulation diverged at t = {t:.6g} s: {name}_{joint + 1} = {value:.6g} {unit} is {what}"


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run, sampled on a uniform grid.

    Attributes
    ----------
    finger : str
        Finger name.
    controller : str
        Controller name.
    t : ndarray, shape (m,)
        Sample times [s].
    q_des, dq_des : ndarray, shape (m, n)
        Desired joint angles [rad] and rates [rad/s].
    q, dq : ndarray, shape (m, n)
        Actual joint angles [rad] and rates [rad/s].
    tau : ndarray, shape (m, n)
        Applied torques [N m].
    success : bool
        Whether the integrator reached the end time.
    message : str
        The integrator's message.
    nfev : int
        Number of right-hand-side evaluations.
    """

    finger: str
    controller: str
    t: NDArray[np.float64]
    q_des: NDArray[np.float64]
    dq_des: NDArray[np.float64]
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    tau: NDArray[np.float64]
    success: bool
    message: str
    nfev: int
    info: dict = field(default_factory=dict)

    @property
    def e(self) -> NDArray[np.float64]:
        """Tracking error ``q_des - q`` [rad], shape (m, n) (eq. 28)."""
        return self.q_des - self.q

    @property
    def de(self) -> NDArray[np.float64]:
        """Error rate ``dq_des - dq`` [rad/s], shape (m, n)."""
        return self.dq_des - self.dq
