r"""What the compiled kernels receive, built by name: the per-run conditions vector and the plant parameters.

`Cond` is the one definition of the conditions vector's layout: the kernels
index it by member (``cond[Cond.PERIOD]``, a compile-time constant in Numba)
and `condition_vector` fills it by member, so that no position is written twice.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError, as_array
from smarthand.control.laws import CompiledOuterLoop
from smarthand.dynamics.finger_dynamics import engine_parameters
from smarthand.dynamics.spatial_codegen import n_spatial_parameters, spatial_parameter_blocks
from smarthand.models.conditions import Conditions, plant_finger
from smarthand.models.finger import Finger
from smarthand.models.spatial import SpatialFinger

__all__ = ["Cond", "condition_vector", "kernel_conditions_active", "plant_vector"]


class Cond(IntEnum):
    """Positions in the per-run conditions vector of the kernels (see `condition_vector` for units)."""

    FEEDBACK_LINEARIZED = 0
    PERIOD = 1
    DELAY = 2
    TORQUE_LIMIT = 3
    RATE_LIMIT = 4
    Q_NOISE = 5
    DQ_NOISE = 6
    DISTURBANCE = 7
    DISTURBANCE_AMPLITUDE = 8
    DISTURBANCE_FREQUENCY = 9
    SEED = 10


def condition_vector(conditions: Conditions, outer: CompiledOuterLoop) -> NDArray[np.float64]:
    """The kernels' per-run conditions vector, shape (len(Cond),).

    Parameters
    ----------
    conditions : Conditions
        Control period [s] (0: continuous), delay [s], torque limit [N m] and rate limit [N m/s] (inf: none),
        noise standard deviations on q [rad] and dq [rad/s], disturbance d(t) = d_0 + A sin(2 pi f t)
        [N m, N m, Hz] and the noise seed.
    outer : CompiledOuterLoop
        Whether the torque is feedback linearized.
    """
    c = conditions
    vec = np.empty(len(Cond))
    vec[Cond.FEEDBACK_LINEARIZED] = float(outer.feedback_linearized)
    vec[Cond.PERIOD] = c.control.period
    vec[Cond.DELAY] = c.control.delay
    vec[Cond.TORQUE_LIMIT] = c.actuator.torque_limit
    vec[Cond.RATE_LIMIT] = c.actuator.rate_limit
    vec[Cond.Q_NOISE] = c.sensor.q_noise
    vec[Cond.DQ_NOISE] = c.sensor.dq_noise
    vec[Cond.DISTURBANCE] = c.disturbance.constant
    vec[Cond.DISTURBANCE_AMPLITUDE] = c.disturbance.amplitude
    vec[Cond.DISTURBANCE_FREQUENCY] = c.disturbance.frequency
    vec[Cond.SEED] = float(c.sensor.seed)
    return vec


def kernel_conditions_active(conditions: Conditions, *, zoh: bool) -> bool:
    """Whether a run needs the kernel with conditions (sampled control, limits, disturbance) or the ideal one.

    Parameters
    ----------
    conditions : Conditions
    zoh : bool
        Zero-order-hold sampling of the controller (runs on the sampled path of the kernel with conditions).
    """
    c = conditions
    return bool(
        zoh
        or c.control.period > 0
        or c.actuator.torque_limit < math.inf
        or c.disturbance.constant != 0
        or c.disturbance.amplitude != 0
    )


def plant_vector(
    plant: Finger | SpatialFinger | ArrayLike | None,
    nominal: Finger | SpatialFinger,
    gravity: ArrayLike,
    conditions: Conditions,
    name: str,
) -> NDArray[np.float64]:
    """The parameter vector of the simulated plant (`smarthand.dynamics.finger_dynamics.engine_parameters`).

    Parameters
    ----------
    plant : Finger, SpatialFinger, array_like or None
        The plant if it differs from the controller's model (a finger of the same kind and number of joints, or
        its parameter vector); None: `nominal` under the conditions' model error.
    nominal : Finger or SpatialFinger
        The controller's model.
    gravity : array_like, shape (3,)
        Gravity acting on a finger plant, in its base frame [m/s^2] (a planar one's along -y).
    conditions : Conditions
        Its ``model`` error applies when `plant` is None.
    name : str
        The argument's name, for errors.

    Returns
    -------
    ndarray
        Shape (4n + 1,) for a planar finger, (28n + 3,) for a spatial one.
    """
    n = nominal.n_joints
    if plant is None:
        plant = plant_finger(nominal, conditions.model) if conditions.model.active else nominal
    if isinstance(plant, (Finger, SpatialFinger)):
        if type(plant) is not type(nominal) or plant.n_joints != n:
            raise SmarthandError(
                f"`{name}` must be a {type(nominal).__name__} with {n} joints like finger {nominal.name!r}, "
                f"got a {type(plant).__name__} with {plant.n_joints}"
            )
        return engine_parameters(plant, gravity)
    if isinstance(nominal, SpatialFinger):
        p = as_array(plant, name, (n_spatial_parameters(n),))
        blocks = spatial_parameter_blocks(p, n)
        masses, inertias = blocks["masses"], blocks["inertias"]
        symmetric = np.allclose(inertias, np.swapaxes(inertias, 1, 2), rtol=1e-12, atol=0.0)
        if not np.all(masses > 0) or not symmetric or np.linalg.eigvalsh(inertias).min() < 0:
            raise SmarthandError(
                f"`{name}` must hold masses > 0 and symmetric positive semidefinite inertias (the layout of "
                f"spatial_parameters), got masses {masses.tolist()} kg"
            )
        return p
    p = as_array(plant, name, (4 * n + 1,))
    if np.any(p[: 3 * n] <= 0) or np.any(p[3 * n : 4 * n] < 0) or p[4 * n] < 0:
        raise SmarthandError(
            f"`{name}` must hold L_1..L_{n}, m, I > 0, r >= 0 and g >= 0 (SI units), got {np.round(p, 6).tolist()}"
        )
    return p
