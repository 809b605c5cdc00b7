"""Exporters that read the package's models and designed controllers and write them for other tools.

The controller as portable C99 for a microcontroller (issue 15): `export_c` (a planar finger of a scenario),
`export_hand_c` (a spatial finger of a hand preset), both returning a `CExport` (`c_code.py`); the LQR gain
table (`gain_table.py`), the spatial chains' symbolic dynamics (`spatial_dynamics.py`), and the helpers that
compile, call, cross-compile and size the generated code for the tests and benchmarks (`c_build.py`).
Exporters read models and controllers and never feed back into the numerics. (The URDF writer and reader
live in `smarthand.models.urdf`: a hand can also be read from a URDF, so that format belongs to the models.)
"""

_C_CODE = ("C_CONTROLLERS", "CExport", "OperationCount", "export_c", "export_hand_c")


def __getattr__(name: str):
    # SymPy and SciPy load only when code is generated (PEP 562)
    if name in _C_CODE:
        from smarthand.export import c_code

        return getattr(c_code, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = list(_C_CODE)
