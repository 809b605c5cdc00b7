"""Control: feedback linearization, finite-time LQR, PID and the controller registry (eqs. 24-40)."""

from smarthand.control.controllers import (
    CONTROLLERS,
    Controller,
    FeedbackLinearized,
    GainOuterLoop,
    LQROuterLoop,
    OuterLoop,
    PIDOuterLoop,
    lqr_infinite_gain,
    lqr_riccati,
    make_controller,
    pd_gain,
    register_controller,
)
from smarthand.control.error_response import pid_error_response, pid_overshoot_pct, pid_poles
from smarthand.control.linearization import computed_torque, error_dynamics
from smarthand.control.riccati import RiccatiSolution, definiteness, solve_differential_riccati
from smarthand.control.riccati_fast import FastRiccatiSolution, solve_riccati_fast

__all__ = [
    "CONTROLLERS",
    "Controller",
    "FastRiccatiSolution",
    "FeedbackLinearized",
    "GainOuterLoop",
    "LQROuterLoop",
    "OuterLoop",
    "PIDOuterLoop",
    "RiccatiSolution",
    "computed_torque",
    "definiteness",
    "error_dynamics",
    "lqr_infinite_gain",
    "lqr_riccati",
    "pd_gain",
    "make_controller",
    "pid_error_response",
    "pid_overshoot_pct",
    "pid_poles",
    "register_controller",
    "solve_differential_riccati",
    "solve_riccati_fast",
]
