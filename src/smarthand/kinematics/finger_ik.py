"""Inverse kinematics of any finger: the registry and the solver of a planar or a spatial finger, by its kind.

A planar `Finger` has the paper's methods (`smarthand.kinematics.ik.IK_METHODS`), a `SpatialFinger` the spatial
ones (`smarthand.kinematics.spatial_ik.SPATIAL_IK_METHODS`); both registries name their methods alike
(``analytic``, ``newton``, ``ga``, ``anfis``).
"""

from __future__ import annotations

from smarthand._registry import Registry
from smarthand.kinematics.ik.base import IK_METHODS, make_ik_solver
from smarthand.kinematics.spatial_ik import SPATIAL_IK_METHODS, make_spatial_ik_solver
from smarthand.models.finger import Finger
from smarthand.models.spatial import SpatialFinger

__all__ = ["finger_ik_methods", "make_finger_ik_solver"]


def finger_ik_methods(finger: Finger | SpatialFinger) -> Registry:
    """The registry of inverse-kinematics methods for `finger`'s kind.

    Parameters
    ----------
    finger : Finger or SpatialFinger
    """
    return SPATIAL_IK_METHODS if isinstance(finger, SpatialFinger) else IK_METHODS


def make_finger_ik_solver(method: str, finger: Finger | SpatialFinger, **options):
    """Instantiate the registered method `method` for `finger` (planar or spatial).

    Parameters
    ----------
    method : str
        A key of `finger_ik_methods`.
    finger : Finger or SpatialFinger
    **options
        Passed to the method's factory.

    Returns
    -------
    IKSolver or SpatialIKSolver
    """
    make = make_spatial_ik_solver if isinstance(finger, SpatialFinger) else make_ik_solver
    return make(method, finger, **options)
