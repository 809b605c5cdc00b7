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
from smarthand.dynamics.symbolic import SymbolicDynamics, derive_dynamics, format_equations

__all__ = [
    "STANDARD_GRAVITY",
    "CompiledDynamics",
    "clear_cache",
    "compiled_dynamics",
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
]
