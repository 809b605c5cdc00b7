"""Metrics on signals with known values."""

import numpy as np
import pytest

from smarthand.simulation.metrics import settling_time, tracking_metrics

T = np.linspace(0.0, 10.0, 100001)  # fine grid: trapezoidal error ~ h^2 = 1e-8


def test_exponential_decay():
    e = np.exp(-T)[:, None]
    tau = 2.0 * np.ones_like(e)
    m = tracking_metrics(T, e, tau)
    assert m.overshoot_pct == (0.0,)
    assert m.settling_time_s[0] == pytest.approx(np.log(50.0), abs=1e-6)  # |e| = 0.02 at t = ln 50
    assert m.iae_rad_s[0] == pytest.approx(1 - np.exp(-10), rel=1e-8)
    assert m.rms_error_rad[0] == pytest.approx(np.sqrt((1 - np.exp(-20)) / 2 / 10), rel=1e-8)
    assert m.final_error_rad[0] == pytest.approx(np.exp(-10))
    assert m.peak_torque_Nm == (2.0,)
    assert m.effort_N2m2s[0] == pytest.approx(40.0)


def test_overshoot_of_damped_cosine():
    # e = -exp(-t/4) cos(2 t): starts negative, crosses to positive; first positive peak known
    e = -np.exp(-T / 4) * np.cos(2 * T)
    m = tracking_metrics(T, e[:, None], np.zeros((len(T), 1)))
    # peak of exp(-t/4) * (-cos 2t) after the first crossing: d/dt = 0 at tan(2t) = -1/8
    tp = (np.pi - np.arctan(1 / 8)) / 2
    assert m.overshoot_pct[0] == pytest.approx(100 * -np.exp(-tp / 4) * np.cos(2 * tp), rel=1e-6)


def test_not_settled_is_inf_and_zero_error():
    assert settling_time(T, np.ones_like(T), 0.5) == np.inf
    m = tracking_metrics(T, np.zeros((len(T), 1)), np.zeros((len(T), 1)))
    assert m.overshoot_pct == (0.0,) and m.settling_time_s == (0.0,)


def test_as_dict_lists_per_joint():
    m = tracking_metrics(T, np.stack([np.exp(-T), np.exp(-2 * T)], 1), np.zeros((len(T), 2)))
    d = m.as_dict()
    assert set(d) == {
        "overshoot_pct",
        "settling_time_s",
        "rms_error_rad",
        "iae_rad_s",
        "final_error_rad",
        "peak_torque_Nm",
        "effort_N2m2s",
    }
    assert all(len(v) == 2 for v in d.values())
