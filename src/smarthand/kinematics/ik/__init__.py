"""Inverse kinematics: a registry of methods behind one function.

``inverse_kinematics(finger, targets, method=...)``; `IK_METHODS` lists the
registered methods (``analytic``, ``newton``, ``ga``, ``anfis``).
"""

from smarthand.kinematics.ik import analytic as _analytic  # noqa: F401  (registers "analytic")
from smarthand.kinematics.ik import anfis as _anfis  # noqa: F401  (registers "anfis")
from smarthand.kinematics.ik import ga as _ga  # noqa: F401  (registers "ga")
from smarthand.kinematics.ik import newton as _newton  # noqa: F401  (registers "newton")
from smarthand.kinematics.ik.base import (
    IK_METHODS,
    IKResult,
    IKSolver,
    inverse_kinematics,
    make_ik_solver,
    register_ik_method,
)

__all__ = ["IK_METHODS", "IKResult", "IKSolver", "inverse_kinematics", "make_ik_solver", "register_ik_method"]
