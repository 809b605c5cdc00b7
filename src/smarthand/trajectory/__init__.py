"""Trajectory planning in fingertip (Cartesian) space (eqs. 1-7)."""

from smarthand.trajectory.cubic import CubicTrajectory, cubic_coefficients, cubic_trajectory

__all__ = ["CubicTrajectory", "cubic_coefficients", "cubic_trajectory"]
