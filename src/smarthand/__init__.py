r"""smarthand: design, simulate and compare controllers for a smart prosthetic hand.

The package follows the path of the data, one subpackage per stage:
``models`` → ``trajectory`` → ``kinematics`` → ``dynamics`` → ``control`` →
``simulation`` → ``analysis`` → ``plotting`` → ``cli``.

Glossary of symbols used inside functions (SI units, angles in rad):

========  ==============================================================
``q``     joint angles, shape (n,) [rad]; ``dq``, ``ddq`` their rates
``theta`` independent coordinates of a coupled finger, ``q = S theta``
``p``     fingertip position (X, Y) [m]; ``v``, ``a`` its rates
``J``     fingertip Jacobian dp/dq, shape (2, n) [m/rad]
``M``     inertia matrix M(q), shape (n, n) [kg m^2]
``C``     Coriolis/centripetal vector C(q, dq), shape (n,) [N m]
``G``     gravity vector G(q), shape (n,) [N m]
``N``     nonlinear terms C + G [N m]
``tau``   joint torques [N m]
``e``     tracking error q_d - q [rad]; ``x = [e, de]`` the LQR state
``u``     outer-loop input: the error acceleration de'' [rad/s^2]
``K``     LQR gain R^-1 B' P(t); ``P`` Riccati solution; ``Q, R, F`` weights
========  ==============================================================
"""

from __future__ import annotations

import importlib

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing

#: Where each public name lives; imported on first use (PEP 562), so that ``import smarthand`` is instant and
#: the ``smarthand`` command can handle Ctrl-C before NumPy and Numba are imported.
_LAZY = {
    "Finger": "smarthand.models",
    "Scenario": "smarthand.models",
    "ScenarioError": "smarthand.models",
    "SmarthandError": "smarthand._validation",
    "default_scenario": "smarthand.models",
    "load_scenario": "smarthand.models",
    "paper_index": "smarthand.models",
    "paper_thumb": "smarthand.models",
}

__all__ = [
    "Finger",
    "Scenario",
    "ScenarioError",
    "SmarthandError",
    "__version__",
    "default_scenario",
    "load_scenario",
    "paper_index",
    "paper_thumb",
]

if TYPE_CHECKING:
    from smarthand._validation import SmarthandError
    from smarthand.models import (
        Finger,
        Scenario,
        ScenarioError,
        default_scenario,
        load_scenario,
        paper_index,
        paper_thumb,
    )

    __version__: str


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("smarthand")
    except PackageNotFoundError:  # running from a source tree without installing
        return "0.0.0+unknown"


def __getattr__(name: str) -> object:
    if name == "__version__":
        value = _version()
    elif name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
    else:
        raise AttributeError(f"module 'smarthand' has no attribute {name!r}")
    globals()[name] = value  # looked up once
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
