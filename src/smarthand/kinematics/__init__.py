"""Kinematics: forward maps, Jacobians, joint rates, workspace and inverse kinematics (eqs. 8-19)."""

from smarthand.kinematics.differential import SingularConfigurationError, joint_accelerations, joint_velocities
from smarthand.kinematics.forward import coupled_jacobian, forward_kinematics, jacobian, jacobian_dot, link_points
from smarthand.kinematics.ik import IK_METHODS, IKResult, inverse_kinematics, make_ik_solver, register_ik_method
from smarthand.kinematics.reference import JointReference, PathOutsideWorkspaceError, joint_reference
from smarthand.kinematics.workspace import unreachable_targets, workspace_boundary, workspace_samples

__all__ = [
    "IK_METHODS",
    "IKResult",
    "JointReference",
    "PathOutsideWorkspaceError",
    "SingularConfigurationError",
    "coupled_jacobian",
    "forward_kinematics",
    "inverse_kinematics",
    "jacobian",
    "jacobian_dot",
    "joint_accelerations",
    "joint_reference",
    "joint_velocities",
    "link_points",
    "make_ik_solver",
    "register_ik_method",
    "unreachable_targets",
    "workspace_boundary",
    "workspace_samples",
]
