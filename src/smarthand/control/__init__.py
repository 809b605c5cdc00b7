"""Control: feedback linearization, finite-time LQR, PID and the controller registry (eqs. 24-40)."""

from smarthand.control.controllers import (
    CONTROLLERS,
    ControllerSpec,
    compiled_controllers,
    compiled_outer_loop,
    make_controller,
    register_controller,
)
from smarthand.control.error_response import pid_error_response, pid_overshoot_pct, pid_poles
from smarthand.control.gains import RICCATI_SOLVERS, lqr_infinite_gain, lqr_riccati, pd_gain, tuned_pid_gains
from smarthand.control.laws import (
    CompiledOuterLoop,
    Controller,
    DirectTorque,
    FeedbackLinearized,
    GainOuterLoop,
    LQROuterLoop,
    OuterLoop,
    PIDOuterLoop,
)
from smarthand.control.linearization import computed_torque, error_dynamics
from smarthand.control.riccati import RiccatiSolution, check_riccati_problem, definiteness, solve_differential_riccati
from smarthand.control.riccati_fast import FastRiccatiSolution, solve_riccati_fast

__all__ = [
    "CONTROLLERS",
    "RICCATI_SOLVERS",
    "CompiledOuterLoop",
    "Controller",
    "ControllerSpec",
    "DirectTorque",
    "FastRiccatiSolution",
    "FeedbackLinearized",
    "GainOuterLoop",
    "LQROuterLoop",
    "OuterLoop",
    "PIDOuterLoop",
    "RiccatiSolution",
    "check_riccati_problem",
    "compiled_controllers",
    "compiled_outer_loop",
    "computed_torque",
    "definiteness",
    "error_dynamics",
    "lqr_infinite_gain",
    "lqr_riccati",
    "make_controller",
    "pd_gain",
    "pid_error_response",
    "pid_overshoot_pct",
    "pid_poles",
    "register_controller",
    "solve_differential_riccati",
    "solve_riccati_fast",
    "tuned_pid_gains",
]
