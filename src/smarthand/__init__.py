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

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("smarthand")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0.0.0+unknown"

from smarthand._validation import SmarthandError
from smarthand.models import Finger, Scenario, ScenarioError, default_scenario, load_scenario, paper_index, paper_thumb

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
