"""Inverse kinematics of spatial fingers for 3D fingertip targets: a registry of methods behind one function.

``spatial_inverse_kinematics(finger, targets, method=...)``; `SPATIAL_IK_METHODS` lists the registered methods
(``analytic``, ``newton``, ``ga``, ``anfis``), each a class ``factory(finger, **options)`` whose
``solve(targets, *, initial=None)`` returns a `SpatialIKResult`. The spatial counterpart of
`smarthand.kinematics.ik`, with the same promises.
"""

from smarthand.kinematics.spatial_ik.analytic import SpatialAnalyticIK, decompose
from smarthand.kinematics.spatial_ik.anfis import SpatialANFISIK
from smarthand.kinematics.spatial_ik.base import (
    SPATIAL_IK_METHODS,
    SpatialIKResult,
    SpatialIKSolver,
    make_spatial_ik_solver,
    make_spatial_result,
    register_spatial_ik_method,
    spatial_inverse_kinematics,
)
from smarthand.kinematics.spatial_ik.ga import SpatialGeneticIK
from smarthand.kinematics.spatial_ik.newton import SpatialNewtonIK, spatial_newton_solve

__all__ = [
    "SPATIAL_IK_METHODS",
    "SpatialANFISIK",
    "SpatialAnalyticIK",
    "SpatialGeneticIK",
    "SpatialIKResult",
    "SpatialIKSolver",
    "SpatialNewtonIK",
    "decompose",
    "make_spatial_ik_solver",
    "make_spatial_result",
    "register_spatial_ik_method",
    "spatial_inverse_kinematics",
    "spatial_newton_solve",
]
