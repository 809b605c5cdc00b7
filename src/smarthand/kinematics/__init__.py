"""Kinematics, planar and spatial: forward maps, Jacobians, joint rates, workspace, inverse kinematics (eqs. 8-19)."""

from smarthand.kinematics.differential import SingularConfigurationError, joint_accelerations, joint_velocities
from smarthand.kinematics.forward import coupled_jacobian, forward_kinematics, jacobian, jacobian_dot, link_points
from smarthand.kinematics.ik import IK_METHODS, IKResult, inverse_kinematics, make_ik_solver, register_ik_method
from smarthand.kinematics.reference import JointReference, PathOutsideWorkspaceError, joint_reference
from smarthand.kinematics.spatial import (
    LinkFrames,
    coupled_fingertip_jacobian,
    coupled_jacobian_dot_times_rate,
    fingertip_jacobian,
    fingertip_position,
    hand_fingertip_position,
    hand_link_points,
    jacobian_dot_times_rate,
    link_frames,
)
from smarthand.kinematics.spatial_ik import (
    SPATIAL_IK_METHODS,
    SpatialIKResult,
    make_spatial_ik_solver,
    register_spatial_ik_method,
    spatial_inverse_kinematics,
)
from smarthand.kinematics.spatial_workspace import (
    SpatialWorkspace,
    TargetOutsideWorkspaceError,
    check_spatial_reachability,
    spatial_workspace_samples,
    unreachable_spatial_targets,
)
from smarthand.kinematics.workspace import unreachable_targets, workspace_boundary, workspace_samples

__all__ = [
    "IK_METHODS",
    "IKResult",
    "JointReference",
    "LinkFrames",
    "PathOutsideWorkspaceError",
    "SPATIAL_IK_METHODS",
    "SingularConfigurationError",
    "SpatialIKResult",
    "SpatialWorkspace",
    "TargetOutsideWorkspaceError",
    "check_spatial_reachability",
    "coupled_fingertip_jacobian",
    "coupled_jacobian",
    "coupled_jacobian_dot_times_rate",
    "fingertip_jacobian",
    "fingertip_position",
    "forward_kinematics",
    "hand_fingertip_position",
    "hand_link_points",
    "inverse_kinematics",
    "jacobian",
    "jacobian_dot",
    "jacobian_dot_times_rate",
    "joint_accelerations",
    "joint_reference",
    "joint_velocities",
    "link_frames",
    "link_points",
    "make_ik_solver",
    "make_spatial_ik_solver",
    "register_ik_method",
    "register_spatial_ik_method",
    "spatial_inverse_kinematics",
    "spatial_workspace_samples",
    "unreachable_spatial_targets",
    "unreachable_targets",
    "workspace_boundary",
    "workspace_samples",
]
