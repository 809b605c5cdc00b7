"""Messages of the tracking metrics that their own tests do not match."""

import numpy as np
import pytest

from smarthand import SmarthandError
from smarthand.analysis import tracking_metrics


def test_metrics_need_two_samples():
    with pytest.raises(SmarthandError, match=r"`t`, `e`, `tau` must hold at least 2 samples .* got \(1,\), \(1, 2\)"):
        tracking_metrics(np.zeros(1), np.zeros((1, 2)), np.zeros((1, 2)))
