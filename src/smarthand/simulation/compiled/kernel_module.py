"""The compiled kernel module of n-joint fingers: `kernels.py` with the generated dynamics bound in, cached on disk.

The module's text is `kernels.py`'s, then the shared quintic Hermite's (`smarthand._hermite.hermite_source`, with
which the loop evaluates the desired motion and the gain at every stage), then the binding of the dynamics.

Planar fingers bind the dynamics generated from the Lagrangian derivation (`smarthand.dynamics.codegen`),
inlined into the loops; spatial chains bind the straight-line CRBA and RNEA traced from the recursive
algorithms (`smarthand.dynamics.spatial_codegen`), called, not inlined: they are a few thousand lines, and
inlining them at each of the loop's call sites would multiply the compile time for no measurable gain.
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from types import ModuleType

from smarthand._cache import source_module
from smarthand._hermite import hermite_source
from smarthand.dynamics.codegen import CODEGEN_VERSION, compiled_dynamics
from smarthand.dynamics.spatial_codegen import compiled_spatial_dynamics

__all__ = ["kernels"]


def _kernel_source() -> str:
    return resources.files("smarthand.simulation.compiled").joinpath("kernels.py").read_text(encoding="utf-8")


@lru_cache(maxsize=32)
def kernels(n: int, *, conditions: bool = True, spatial: bool = False) -> ModuleType:
    """The compiled kernel module of ``n``-joint fingers (generated dynamics bound in), from the cache.

    Its functions are Numba dispatchers: ``run``, ``run_batch``, ``metrics``,
    ``torque``, ``torque_loop`` (see ``kernels.py``).

    Parameters
    ----------
    n : int
        Number of joints.
    conditions : bool
        Compile the realistic conditions in (sampled control, noise, limits, disturbance). The ideal kernel
        (``False``) has none of their code and runs the paper's continuous-time loop at full speed.
    spatial : bool
        Bind the dynamics of spatial chains (parameters `smarthand.dynamics.spatial_codegen.spatial_parameters`)
        instead of planar fingers' (`smarthand.dynamics.codegen.dynamics_parameters`).
    """
    dyn = compiled_spatial_dynamics(n) if spatial else compiled_dynamics(n)
    inline = "never" if spatial else "always"
    jit = f'njit(cache=True, error_model="numpy", _nrt=False, inline="{inline}")'
    binding = (
        "\n\n# --- bound by smarthand.simulation.compiled.kernel_module: the generated dynamics of this n ---\n"
        f"from {dyn.module_name} import mass_matrix_and_bias as _one, mass_matrix_and_bias_pair as _pair  # noqa\n\n"
        f"mass_matrix_and_bias = {jit}(_one)  # noqa\n"
        f"mass_matrix_and_bias_pair = {jit}(_pair)  # noqa\n"
        f"N_JOINTS = {n}\n"
        f"CONDITIONS = {bool(conditions)}\n"
    )
    hermite = hermite_source('njit(cache=True, error_model="numpy", _nrt=False, inline="always")')
    body = _kernel_source() + hermite + binding
    name = ("engine_spatial_n" if spatial else "engine_n") + f"{n}" + ("" if conditions else "_ideal")
    return source_module(name, body, dynamics_key=dyn.key, codegen_version=CODEGEN_VERSION)
