"""Dynamics: Lagrangian equations of motion M(q) ddq + C(q, dq) + G(q) = tau (eqs. 20-23)."""

from smarthand.dynamics.codegen import CompiledDynamics, clear_cache, compiled_dynamics, generate_dynamics_source
from smarthand.dynamics.numeric import (
    STANDARD_GRAVITY,
    coriolis,
    forward_dynamics,
    gravity_vector,
    inverse_dynamics,
    kinetic_energy,
    mass_matrix,
    mass_matrix_and_bias,
    nonlinear_terms,
    potential_energy,
)

_SYMBOLIC = ("SymbolicDynamics", "derive_dynamics", "format_equations")
_SPATIAL = (
    "coupled_mass_matrix_and_bias",
    "spatial_bias",
    "spatial_forward_dynamics",
    "spatial_gravity_vector",
    "spatial_inverse_dynamics",
    "spatial_kinetic_energy",
    "spatial_mass_matrix",
    "spatial_mass_matrix_and_bias",
    "spatial_model",
    "spatial_potential_energy",
)


def __getattr__(name: str):
    # the symbolic derivation imports SymPy (0.3 s) and the spatial algorithms Numba: each is loaded on first
    # use, not with the package (PEP 562)
    if name in _SYMBOLIC:
        from smarthand.dynamics import symbolic

        return getattr(symbolic, name)
    if name in _SPATIAL:
        from smarthand.dynamics import spatial

        return getattr(spatial, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "STANDARD_GRAVITY",
    "CompiledDynamics",
    "clear_cache",
    "compiled_dynamics",
    "coupled_mass_matrix_and_bias",
    "generate_dynamics_source",
    "SymbolicDynamics",
    "coriolis",
    "derive_dynamics",
    "format_equations",
    "forward_dynamics",
    "gravity_vector",
    "inverse_dynamics",
    "kinetic_energy",
    "mass_matrix",
    "mass_matrix_and_bias",
    "nonlinear_terms",
    "potential_energy",
    "spatial_bias",
    "spatial_forward_dynamics",
    "spatial_gravity_vector",
    "spatial_inverse_dynamics",
    "spatial_kinetic_energy",
    "spatial_mass_matrix",
    "spatial_mass_matrix_and_bias",
    "spatial_model",
    "spatial_potential_energy",
]
