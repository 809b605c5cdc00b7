"""General-purpose learning: an ANFIS regressor in NumPy, and its file format.

A foundation of the package: it imports no stage (nothing robotic), only
NumPy, SciPy and `smarthand._validation`, so that any stage may build on it.

* `ANFISRegressor` — a first-order Sugeno ANFIS trained by Jang's hybrid rule,
  a scikit-learn-style estimator (`smarthand.learning.anfis`);
* `smarthand.learning.anfis_format` — its ``.npz`` archives (`FORMAT_VERSION`).
"""

from typing import Any

from smarthand.learning import anfis as _anfis
from smarthand.learning.anfis import MEMBERSHIP_FUNCTIONS, ANFISRegressor, DataConversionWarning, step_size_schedule
from smarthand.learning.anfis_format import FORMAT_VERSION

__all__ = [
    "ANFISRegressor",
    "DataConversionWarning",
    "FORMAT_VERSION",
    "MEMBERSHIP_FUNCTIONS",
    "NotFittedError",  # noqa: F822  (created on first access by the module `__getattr__`)
    "step_size_schedule",
]


def __getattr__(name: str) -> Any:
    # PEP 562: `NotFittedError` is built on first use, so that importing smarthand never imports scikit-learn.
    if name == "NotFittedError":
        return _anfis.NotFittedError
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
