"""Tests of the cubic fingertip trajectory (eqs. 1-7): boundary conditions, closed forms and validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import polynomial as npoly

from smarthand import SmarthandError, default_scenario
from smarthand.trajectory import cubic_coefficients, cubic_trajectory

#: Boundary conditions hold to this error relative to the size of the boundary data (positions, and
#: velocities times the duration); eqs. 1-3 hold to it relative to the size of the terms summed,
#: sum_k |A_k| |t|^k. (With t0 far from 0 compared with tf - t0, e.g. t0 = 5 s, tf - t0 = 0.05 s, the
#: monomial basis of eq. 5 loses accuracy to about 1e-10: the time windows drawn stay near t = 0.)
RTOL = 1e-12


def _scale(A, t, deriv=0):
    """Size of the terms of the `deriv`-th derivative of the cubic at `t`, per coordinate."""
    c = np.abs(npoly.polyder(A, deriv, axis=0)) if deriv else np.abs(A)
    return npoly.polyval(abs(t), c).T + np.finfo(float).tiny


def _T(t0, tf):
    """The matrix T of eq. 5, written out."""
    return np.array(
        [[1, t0, t0**2, t0**3], [0, 1, 2 * t0, 3 * t0**2], [1, tf, tf**2, tf**3], [0, 1, 2 * tf, 3 * tf**2]],
        dtype=float,
    )


boundary = st.integers(1, 3).flatmap(
    lambda d: st.tuples(
        st.floats(-1.0, 1.0),  # t0 [s]
        st.floats(0.5, 30.0),  # tf - t0 [s]
        *(st.lists(st.floats(-1.0, 1.0), min_size=d, max_size=d) for _ in range(4)),  # p0, v0, pf, vf
    )
)


@settings(deadline=None, max_examples=200, derandomize=True)
@given(boundary)
def test_boundary_conditions_hold(data):
    t0, dur, p0, v0, pf, vf = data
    tf = t0 + dur
    traj = cubic_trajectory(t0, p0, v0, tf, pf, vf)
    size = max(np.abs([p0, pf]).max(), dur * np.abs([v0, vf]).max(), 1e-300)
    for t, p_want, v_want in ((t0, p0, v0), (tf, pf, vf)):
        p, v, _ = traj.evaluate(t)
        assert np.abs(p - p_want).max() <= RTOL * size
        assert np.abs(v - v_want).max() <= RTOL * size / dur


@settings(deadline=None, max_examples=200, derandomize=True)
@given(boundary, st.floats(0.0, 1.0))
def test_cubic_is_eqs_1_to_3_with_A_equal_T_inverse_P(data, s):
    t0, dur, p0, v0, pf, vf = data
    tf = t0 + dur
    P = np.array([p0, v0, pf, vf])
    A_ref = np.linalg.inv(_T(t0, tf)) @ P  # eq. 4 solved literally: A = T^-1 P
    A = cubic_coefficients(t0, p0, v0, tf, pf, vf)
    assert A.shape == (4, len(p0))
    # the two solutions of TA = P agree to the conditioning of T times the size of P
    cond = np.linalg.cond(_T(t0, tf))
    np.testing.assert_allclose(A, A_ref, rtol=0, atol=1e-14 * cond * max(1.0, np.abs(P).max()))
    t = t0 + s * dur
    p, v, a = cubic_trajectory(t0, p0, v0, tf, pf, vf).evaluate(t)  # evaluated in t - t0: the same polynomial
    A0, A1, A2, A3 = A
    # evaluated in t - t0, the round-off scales with the boundary data as well as with eq. 1's terms
    data_scale = np.abs(P).max() * np.array([1.0, 1.0 / dur, 1.0 / dur**2])
    np.testing.assert_array_less(
        np.abs(p - (A0 + A1 * t + A2 * t**2 + A3 * t**3)), RTOL * (_scale(A, t) + data_scale[0])
    )  # eq. 1
    np.testing.assert_array_less(
        np.abs(v - (A1 + 2 * A2 * t + 3 * A3 * t**2)), RTOL * (_scale(A, t, 1) + data_scale[1])
    )  # eq. 2
    np.testing.assert_array_less(np.abs(a - (2 * A2 + 6 * A3 * t)), RTOL * (_scale(A, t, 2) + data_scale[2]))  # eq. 3


def test_rest_to_rest_closed_form():
    # with zero end velocities p(t) = p0 + (pf - p0)(3 s^2 - 2 s^3), s = (t - t0)/D (Table 1, thumb)
    sc = default_scenario()
    path = sc.fingers["thumb"].path
    t0, tf = sc.t0, sc.tf
    D = tf - t0
    traj = cubic_trajectory(t0, path.start, path.start_velocity, tf, path.end, path.end_velocity)
    dp = np.subtract(path.end, path.start)
    t = np.linspace(t0, tf, 101)
    s = ((t - t0) / D)[:, None]
    p, v, a = traj.evaluate(t)
    # absolute tolerances at 1e-15 of the path's scale (0.06 m, 0.06 m / 20 s, ...)
    np.testing.assert_allclose(p, path.start + dp * (3 * s**2 - 2 * s**3), rtol=0, atol=1e-16)
    np.testing.assert_allclose(v, dp * 6 * (s - s**2) / D, rtol=0, atol=1e-17)
    np.testing.assert_allclose(a, dp * 6 * (1 - 2 * s) / D**2, rtol=0, atol=1e-18)
    # the midpoint is half-way at the peak speed 1.5 |dp| / D, with zero acceleration
    pm, vm, am = traj.evaluate(t0 + D / 2)
    np.testing.assert_allclose(pm, np.add(path.start, path.end) / 2, rtol=1e-15)
    np.testing.assert_allclose(vm, 1.5 * dp / D, rtol=1e-14)
    np.testing.assert_allclose(am, 0.0, atol=1e-18)


def test_velocity_and_acceleration_are_time_derivatives():
    traj = cubic_trajectory(0.5, [0.1, -0.2], [0.3, 0.0], 2.5, [0.0, 0.4], [-0.1, 0.2])
    h = 1e-5  # central differences: error h^2 |p'''| / 6 ~ 1e-11 and rounding 1e-16/h ~ 1e-11
    for t in np.linspace(0.6, 2.4, 7):
        (pm, vm, _), (_, v, a), (pp, vp, _) = traj.evaluate(t - h), traj.evaluate(t), traj.evaluate(t + h)
        np.testing.assert_allclose((pp - pm) / (2 * h), v, rtol=0, atol=1e-9)
        np.testing.assert_allclose((vp - vm) / (2 * h), a, rtol=0, atol=1e-9)


def test_held_at_rest_outside_the_time_span():
    traj = cubic_trajectory(1.0, [0.0, 1.0], [0.5, 0.5], 3.0, [2.0, 0.0], [0.5, -1.0])
    p, v, a = traj.evaluate(np.array([-5.0, 0.999, 3.001, 100.0]))
    np.testing.assert_allclose(p[:2], [[0.0, 1.0]] * 2, atol=1e-15)
    np.testing.assert_allclose(p[2:], [[2.0, 0.0]] * 2, atol=1e-15)
    np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_array_equal(a, 0.0)


def test_evaluate_shapes():
    traj = cubic_trajectory(0, [0.0, 0.0], [0, 0], 1, [1.0, 2.0], [0, 0])
    assert all(x.shape == (2,) for x in traj.evaluate(0.5))
    assert all(x.shape == (5, 2) for x in traj.evaluate(np.linspace(0, 1, 5)))
    assert all(x.shape == (3, 4, 2) for x in traj.evaluate(np.zeros((3, 4))))
    one = cubic_trajectory(0, [1.0], [0.0], 1, [2.0], [0.0])
    np.testing.assert_allclose(one.coefficients[:, 0], [1.0, 0.0, 3.0, -2.0], rtol=1e-15)
    assert (traj.t0, traj.tf) == (0.0, 1.0) and type(traj.tf) is float


# --- bad input -----------------------------------------------------------------------------------

GOOD = dict(t0=0.0, p0=[0.0, 0.0], v0=[0.0, 0.0], tf=1.0, pf=[1.0, 1.0], vf=[0.0, 0.0])

BAD = [
    (dict(tf=0.0), r"`tf` must be a finite time greater than `t0` = 0\.0, got 0\.0"),
    (dict(t0=2.0), r"`tf` must be a finite time greater than `t0` = 2\.0, got 1\.0"),
    (dict(tf=math.inf), r"`tf` must be a finite time greater than `t0` = 0\.0, got inf"),
    (dict(t0=math.nan), r"`tf` must be a finite time greater than `t0` = nan, got 1\.0"),
    (dict(p0=[0.0, math.nan]), r"`p0` must be finite, got nan"),
    (dict(v0=[math.inf, 0.0]), r"`v0` must be finite, got inf"),
    (dict(pf=[0.0, -math.inf]), r"`pf` must be finite, got -inf"),
    (dict(vf=[math.nan, 0.0]), r"`vf` must be finite, got nan"),
    (dict(v0=[0.0]), r"`v0` must have shape \(2,\), got \(1,\)"),
    (dict(pf=[0.0, 0.0, 0.0]), r"`pf` must have shape \(2,\), got \(3,\)"),
    (dict(vf=[[0.0, 0.0]]), r"`vf` must have shape \(2,\), got \(1, 2\)"),
    (dict(p0=["a", 0.0]), r"`p0` must be numeric, got \['a', 0\.0\]"),
]


@pytest.mark.parametrize(("override", "match"), BAD, ids=[m[:40] for _, m in BAD])
def test_bad_boundary_data(override, match):
    kw = {**GOOD, **override}
    with pytest.raises(SmarthandError, match=match):
        cubic_coefficients(kw["t0"], kw["p0"], kw["v0"], kw["tf"], kw["pf"], kw["vf"])
    with pytest.raises(SmarthandError, match=match):
        cubic_trajectory(kw["t0"], kw["p0"], kw["v0"], kw["tf"], kw["pf"], kw["vf"])


# --- messages the rest of this module does not match (from the message audit, tests/test_messages.py) ----


def test_a_non_numeric_time_is_refused():
    with pytest.raises(SmarthandError, match=r"`t0` and `tf` must be numbers \[s\], got 'a' and 1\.0"):
        cubic_coefficients("a", [0.0], [0.0], 1.0, [1.0], [0.0])


def test_tf_equal_to_t0_is_refused():
    with pytest.raises(SmarthandError, match=r"`tf` must be a finite time greater than `t0` = 1\.0, got 1\.0"):
        cubic_coefficients(1.0, [0.0], [0.0], 1.0, [1.0], [0.0])


def test_time_matrix_singular_in_floating_point():
    with pytest.raises(SmarthandError, match=r"the time matrix T of eq\. 5 is singular in floating point"):
        cubic_coefficients(1e110, [0.0], [0.0], 2e110, [1.0], [0.0])  # t0**3 overflows


def test_boundary_conditions_are_met_exactly_at_the_ends():
    # eq. 4 holds to round-off in the coefficients; at t0 and tf themselves the path gives P exactly, so that a
    # finger asked to be at rest has a velocity of exactly 0 there (not 1e-19 m/s)
    path = cubic_trajectory(0.0, (0.035, 0.06), (0.0, 0.0), 20.0, (0.0495, 0.06), (0.0, 0.0))
    p, v, _ = path.evaluate(np.array([0.0, 20.0]))
    np.testing.assert_array_equal(p, [[0.035, 0.06], [0.0495, 0.06]])
    np.testing.assert_array_equal(v, 0.0)
    p_mid, v_mid, _ = path.evaluate(np.array([1e-9, 20.0 - 1e-9]))
    np.testing.assert_allclose(p_mid, p, atol=1e-12)
    np.testing.assert_allclose(v_mid, v, atol=1e-12)
