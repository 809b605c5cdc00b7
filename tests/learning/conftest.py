"""Fixtures of the learning tests: a small fitted regressor."""

import numpy as np
import pytest

from smarthand.learning import ANFISRegressor


@pytest.fixture(scope="module")
def fitted():
    """A small fitted regressor on a smooth 2-input function, with its training data."""
    r = np.random.default_rng(7)
    X = r.uniform(-2, 3, (150, 2))
    y = np.sin(X[:, 0]) * np.cos(0.5 * X[:, 1])
    return ANFISRegressor(n_mfs=(3, 2), epochs=5).fit(X, y), X, y
