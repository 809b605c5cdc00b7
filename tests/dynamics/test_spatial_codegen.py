"""The traced straight-line spatial dynamics of the engine (`smarthand.dynamics.spatial_codegen`).

Oracle: the loop kernels of `smarthand.dynamics.spatial` (themselves equal to Pinocchio to 1e-10, see
test_dynamics_pinocchio.py): the traced source performs the same operations in the same order, so the plain
Python function and its compiled form equal them to the last bit (asserted exactly), on random chains of 1-5
joints and the presets' fingers.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.spatial_chains import random_finger

from smarthand._validation import SmarthandError
from smarthand.dynamics.spatial import spatial_mass_matrix_and_bias
from smarthand.dynamics.spatial_codegen import (
    compiled_spatial_dynamics,
    generate_spatial_dynamics_source,
    n_spatial_parameters,
    spatial_parameters,
)
from smarthand.models.hand_presets import load_hand_preset


def _source_function(n: int, name: str = "mass_matrix_and_bias"):
    namespace: dict = {}
    exec(generate_spatial_dynamics_source(n), namespace)  # noqa: S102 - the package's generated text
    return namespace[name]


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_traced_source_equals_the_loop_kernels_bit_for_bit(n):
    rng = np.random.default_rng(n)
    one, pair = _source_function(n), _source_function(n, "mass_matrix_and_bias_pair")
    for _ in range(5):
        finger, plant = random_finger(rng, n), random_finger(rng, n, name="plant")
        g = rng.normal(size=3) * 9.81
        q, dq = rng.uniform(-2, 2, n), rng.uniform(-3, 3, n)
        M0, b0 = spatial_mass_matrix_and_bias(finger, q, dq, gravity=g)
        Mp0, bp0 = spatial_mass_matrix_and_bias(plant, q, dq, gravity=g)
        p, pp = spatial_parameters(finger, g), spatial_parameters(plant, g)
        assert p.shape == (n_spatial_parameters(n),) == (28 * n + 3,)
        M, b, Mp, bp = np.empty((n, n)), np.empty(n), np.empty((n, n)), np.empty(n)
        one(q, dq, p, M, b)
        assert np.array_equal(M, M0) and np.array_equal(b, b0)
        pair(q, dq, p, M, b, pp, Mp, bp)
        assert np.array_equal(M, M0) and np.array_equal(b, b0)
        assert np.array_equal(Mp, Mp0) and np.array_equal(bp, bp0)


@pytest.mark.parametrize("preset", ["five-finger", "anatomical"])
def test_compiled_form_on_the_presets_fingers(preset):
    hand = load_hand_preset(preset).hand
    rng = np.random.default_rng(7)
    for finger in hand.fingers:
        n = finger.n_joints
        dyn = compiled_spatial_dynamics(n)
        g = hand.finger_gravity(finger.name)
        q, dq = rng.uniform(-1, 1, n), rng.uniform(-2, 2, n)
        M, b = np.empty((n, n)), np.empty(n)
        dyn.mass_matrix_and_bias(q, dq, spatial_parameters(finger, g), M, b)
        M0, b0 = spatial_mass_matrix_and_bias(finger, q, dq, gravity=g)
        assert np.array_equal(M, M0) and np.array_equal(b, b0)


@pytest.mark.parametrize("n", [0, 6, 2.0, True])
def test_refuses_a_size_outside_the_limits(n):
    with pytest.raises(SmarthandError, match="`n` must be an integer in"):
        generate_spatial_dynamics_source(n)


def test_scaled_parameters_equal_the_plant_of_a_uniform_model_error():
    # oracle: `plant_finger`, which rebuilds the chain with every length, mass, inertia and com scaled
    from smarthand.dynamics.spatial_codegen import scaled_spatial_parameters
    from smarthand.models.conditions import ModelError, plant_finger

    finger = load_hand_preset("anatomical").hand.finger("ring")
    g = np.array([0.3, -9.7, 1.2])
    error = ModelError(mass=0.2, inertia=-0.1, length=0.05, com=0.03)
    factors = np.array([[[1.05] * 4, [1.2] * 4, [0.9] * 4, [1.03] * 4], [[1.0] * 4] * 4])
    p = scaled_spatial_parameters(finger, g, factors)
    assert np.array_equal(p[0], spatial_parameters(plant_finger(finger, error), g))
    assert np.array_equal(p[1], spatial_parameters(finger, g))


def test_parameter_blocks_are_the_models_arrays():
    from smarthand.dynamics.spatial import spatial_model
    from smarthand.dynamics.spatial_codegen import spatial_parameter_blocks

    finger = load_hand_preset("anatomical").hand.finger("thumb")
    g = np.array([0.1, -9.8, 0.3])
    blocks = spatial_parameter_blocks(spatial_parameters(finger, g), finger.n_joints)
    model = spatial_model(finger)
    for name in ("rotations", "translations", "axes", "masses", "first_moments", "inertias"):
        assert np.array_equal(blocks[name], getattr(model, name)), name
    assert np.array_equal(blocks["gravity"], g)
