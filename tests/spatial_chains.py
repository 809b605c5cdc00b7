"""Seeded random spatial fingers and the Pinocchio models of them, shared by the spatial tests.

``random_finger(rng, n)``: random unit axes, joint offsets within 5 cm, rpy anywhere in [-pi, pi], centres of
mass within 3 cm, and inertias of solid boxes (5-30 mm sides, 10-100 g) turned by a random rotation, so that
they are positive definite and satisfy the triangle inequality by construction.
"""

from __future__ import annotations

import numpy as np

from smarthand.models.spatial import SpatialFinger, SpatialJoint, SpatialLink


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation (QR of a Gaussian matrix, signs fixed)."""
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q


def box_inertia(rng: np.random.Generator, mass: float) -> np.ndarray:
    """The inertia of a solid box with random sides, turned by a random rotation (exactly symmetric)."""
    a, b, c = rng.uniform(0.005, 0.03, 3)
    D = mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    R = random_rotation(rng)
    inertia = R @ D @ R.T
    return 0.5 * (inertia + inertia.T)


def random_finger(rng: np.random.Generator, n: int, *, name: str = "rand", coupling=None) -> SpatialFinger:
    """A random valid spatial finger of `n` joints (see the module docstring)."""
    joints, links = [], []
    for k in range(n):
        axis = rng.normal(size=3)
        joints.append(
            SpatialJoint(
                f"{name}_j{k + 1}",
                tuple(axis / np.linalg.norm(axis)),
                -np.pi,
                np.pi,
                xyz=tuple(rng.uniform(-0.05, 0.05, 3)),
                rpy=tuple(rng.uniform(-np.pi, np.pi, 3)),
            )
        )
        mass = float(rng.uniform(0.01, 0.1))
        links.append(SpatialLink(f"{name}_l{k + 1}", mass, tuple(rng.uniform(-0.03, 0.03, 3)), box_inertia(rng, mass)))
    return SpatialFinger(name, tuple(joints), tuple(links), tuple(rng.uniform(-0.03, 0.03, 3)), coupling)
