"""Tests of the `Finger` model: presets, derived properties, invariants and validation messages."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarthand import Finger, SmarthandError, default_scenario, paper_index, paper_thumb

DEG = math.pi / 180.0


def _kwargs(**override):
    """Keyword arguments of a valid two-link finger, with `override` applied."""
    kw = dict(
        name="f",
        lengths=(0.04, 0.03),
        masses=(0.04, 0.03),
        inertias=(6e-6, 4e-6),
        joint_limits=((0.0, 1.5), (-1.4, 0.0)),
    )
    kw.update(override)
    return kw


N_LINKS = st.integers(1, 4)


@st.composite
def fingers(draw, n=N_LINKS):
    """Random valid fingers: 1-4 links, positive parameters, com on the link, ordered limits."""
    k = draw(n)
    pos = st.floats(1e-3, 1.0, allow_nan=False)
    lengths = draw(st.lists(pos, min_size=k, max_size=k))
    fractions = draw(st.lists(st.floats(0.0, 1.0), min_size=k, max_size=k))
    lows = draw(st.lists(st.floats(-3.0, 2.9), min_size=k, max_size=k))
    widths = draw(st.lists(st.floats(0.01, 3.0), min_size=k, max_size=k))
    return Finger(
        name="random",
        lengths=tuple(lengths),
        masses=tuple(draw(st.lists(pos, min_size=k, max_size=k))),
        inertias=tuple(draw(st.lists(st.floats(1e-9, 1e-2), min_size=k, max_size=k))),
        com=tuple(f * L for f, L in zip(fractions, lengths, strict=True)),
        joint_limits=tuple((lo, lo + w) for lo, w in zip(lows, widths, strict=True)),
        base=(draw(st.floats(-0.1, 0.1)), draw(st.floats(-0.1, 0.1))),
    )


# --- presets (closed forms: section 4 limits, Table 1) -------------------------------------------


def test_presets_are_the_default_scenario_fingers():
    sc = default_scenario()
    assert paper_thumb() == sc.fingers["thumb"].finger
    assert paper_index() == sc.fingers["index"].finger


def test_paper_thumb_shape_and_limits():
    f = paper_thumb()
    assert (f.n_joints, f.n_independent) == (2, 2)
    np.testing.assert_array_equal(f.coupling_matrix, np.eye(2))
    # limits from degrees: exact up to one rounding of the conversion (1e-15 rad)
    np.testing.assert_allclose(f.limits_array, [[0.0, 90 * DEG], [-80 * DEG, 0.0]], rtol=0, atol=1e-15)
    assert f.reach == pytest.approx(0.080, rel=1e-15)


def test_paper_index_coupling_and_independent_box():
    f = paper_index()
    assert (f.n_joints, f.n_independent) == (3, 2)
    np.testing.assert_array_equal(f.coupling_matrix, [[1, 0], [0, 1], [0, 0.7]])
    # q3 = 0.7 q2 <= 80 deg allows q2 up to 114.3 deg, so q2's own limit of 110 deg binds
    np.testing.assert_allclose(f.independent_limits, [[0.0, 90 * DEG], [0.0, 110 * DEG]], rtol=0, atol=1e-15)
    assert f.reach == pytest.approx(0.110, rel=1e-15)


# --- derived properties --------------------------------------------------------------------------


def test_default_com_is_mid_length_and_inputs_become_float_tuples():
    f = Finger(**_kwargs(lengths=np.array([0.04, 0.03]), masses=[1, 2], joint_limits=[[0, 1], [-1, 0]]))
    assert f.com == (0.02, 0.015)
    assert f.lengths == (0.04, 0.03) and all(type(v) is float for v in f.lengths)
    assert f.masses == (1.0, 2.0)
    assert f.joint_limits == ((0.0, 1.0), (-1.0, 0.0))
    assert f.base == (0.0, 0.0)
    assert f.coupling == ((1.0, 0.0), (0.0, 1.0))


def test_finger_is_frozen_and_hashable():
    f = Finger(**_kwargs())
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.lengths = (1.0, 1.0)
    assert hash(f) == hash(Finger(**_kwargs())) and f == Finger(**_kwargs())


def test_independent_limits_tightened_by_coupling():
    # q3 = 0.9 q2 with q3 <= 80 deg: q2 <= 88.9 deg, tighter than its own 110 deg
    f = Finger(
        **_kwargs(
            lengths=(0.04, 0.04, 0.03),
            masses=(1, 1, 1),
            inertias=(1, 1, 1),
            joint_limits=((0, 90 * DEG), (0, 110 * DEG), (0, 80 * DEG)),
            coupling=((1, 0), (0, 1), (0, 0.9)),
        )
    )
    np.testing.assert_allclose(f.independent_limits[1], [0.0, 80 * DEG / 0.9], rtol=1e-15)


def test_independent_limits_with_negative_coupling_are_ordered():
    # q2 = -2 theta2 with q2 in [-1, 0.5] means theta2 in [-0.25, 0.5]
    f = Finger(**_kwargs(joint_limits=((0, 1), (-1, 0.5)), coupling=((1, 0), (0, -2))))
    np.testing.assert_allclose(f.independent_limits, [[0, 1], [-0.25, 0.5]], rtol=1e-15)


def test_independent_limits_intersect_and_skip_mixed_rows():
    # one coordinate driving both joints: its box is the intersection of both joints' limits
    f = Finger(**_kwargs(joint_limits=((0.0, 1.5), (-1.4, 1.0)), coupling=((1.0,), (1.0,))))
    assert f.n_independent == 1
    np.testing.assert_array_equal(f.independent_limits, [[0.0, 1.0]])
    # a joint driven by two coordinates bounds neither of them alone
    g = Finger(**_kwargs(coupling=((1.0, 1.0), (0.0, 1.0))))
    lim = g.independent_limits
    assert np.isinf(lim[0]).all() and lim[1].tolist() == [-1.4, 0.0]


def test_within_limits_tolerance_and_batch():
    f = Finger(**_kwargs())
    q = np.array([[0.0, 0.0], [1.5 + 1e-10, -1.4], [1.5 + 1e-6, 0.0], [0.7, 0.1]])
    # default tolerance 1e-9 rad admits the 1e-10 overshoot, not 1e-6 nor 0.1
    np.testing.assert_array_equal(f.within_limits(q), [True, True, False, False])
    assert f.within_limits(q, tol=1e-5)[2]
    assert f.within_limits(q[None]).shape == (1, 4)
    assert f.within_limits(q[0]).shape == ()


# --- invariants over random fingers --------------------------------------------------------------


@settings(deadline=None, max_examples=60, derandomize=True)
@given(fingers())
def test_random_fingers_round_trip_and_properties(f):
    again = Finger(**{fld.name: getattr(f, fld.name) for fld in dataclasses.fields(Finger)})
    assert again == f
    n = f.n_joints
    assert f.limits_array.shape == (n, 2) and np.all(f.limits_array[:, 0] < f.limits_array[:, 1])
    assert all(0.0 <= c <= L for c, L in zip(f.com, f.lengths, strict=True))
    assert f.reach == pytest.approx(sum(f.lengths), rel=1e-15)
    np.testing.assert_array_equal(f.independent_limits, f.limits_array)
    mid = f.limits_array.mean(axis=1)
    assert f.within_limits(mid) and not f.within_limits(f.limits_array[:, 1] + 1e-6)


# --- bad input: every message of Finger.__post_init__ --------------------------------------------

NAN, INF = math.nan, math.inf

BAD = [
    (dict(lengths=5), r"`lengths` must be a sequence of numbers, got 5"),
    (dict(lengths="ab"), r"`lengths` must be a sequence of numbers, got 'ab'"),
    (dict(lengths=()), r"`lengths` must have at least one link, got 0"),
    (dict(masses=(1.0, 2.0, 3.0)), r"`masses` must have 2 entries \(one per link\), got 3"),
    (dict(inertias=(1e-6,)), r"`inertias` must have 2 entries \(one per link\), got 1"),
    (dict(lengths=(NAN, 0.04)), r"`lengths\[0\]` must be finite, got nan"),
    (dict(masses=(0.04, INF)), r"`masses\[1\]` must be finite, got inf"),
    (dict(lengths=(0.04, -0.1)), r"`lengths\[1\]` must be > 0 \[m\], got -0.1"),
    (dict(masses=(-1.0, 1.0)), r"`masses\[0\]` must be > 0 \[kg\], got -1.0"),
    (dict(inertias=(0.0, 1e-6)), r"`inertias\[0\]` must be > 0 \[kg m\^2\], got 0.0"),
    (dict(com=(0.05, 0.015)), r"`com\[0\]` must lie in \[0, lengths\[0\]\] = \[0, 0.04\] m, got 0.05"),
    (dict(com=(0.02, -0.001)), r"`com\[1\]` must lie in \[0, lengths\[1\]\] = \[0, 0.03\] m, got -0.001"),
    (dict(com=(0.02, NAN)), r"`com\[1\]` must be finite, got nan"),
    (dict(base=(1.0, 2.0, 3.0)), r"`base` must have 2 entries, got 3"),
    (dict(base=(0.0, INF)), r"`base\[1\]` must be finite, got inf"),
    (dict(joint_limits=((0, 1),)), r"`joint_limits` must have 2 \(lower, upper\) pairs, got 1"),
    (dict(joint_limits=((1.0, 0.0), (0, 1))), r"`joint_limits\[0\]` must have lower < upper, got \(1.0, 0.0\) rad"),
    (dict(joint_limits=((0, 1), (0.5, 0.5))), r"`joint_limits\[1\]` must have lower < upper, got \(0.5, 0.5\) rad"),
    (dict(joint_limits=((0, 1, 2), (0, 1))), r"`joint_limits\[0\]` must have 2 entries, got 3"),
    (dict(joint_limits=((0, INF), (0, 1))), r"`joint_limits\[0\]\[1\]` must be finite, got inf"),
    (dict(joint_limits=(0.0, 1.0)), r"`joint_limits\[0\]` must be a sequence of numbers, got 0.0"),
    (dict(coupling=((1, 0), (0, "x"))), r"`coupling` must be an \(n, k\) matrix of numbers"),
    (dict(coupling=((1, 0), (0,))), r"`coupling` must be an \(n, k\) matrix of numbers"),
    (dict(coupling=((1, 0, 0), (0, 1, 0))), r"`coupling` must have shape \(2, k\) with 1 <= k <= 2, got \(2, 3\)"),
    (dict(coupling=()), r"`coupling` must have shape \(2, k\) with 1 <= k <= 2, got \(0,\)"),
    (dict(coupling=((1, 1), (1, 1))), r"`coupling` must be finite with full column rank"),
    (dict(coupling=((1.0,), (NAN,))), r"`coupling` must be finite with full column rank"),
]


@pytest.mark.parametrize(("override", "match"), BAD, ids=[m[:40] for _, m in BAD])
def test_bad_finger_parameters_raise_with_message(override, match):
    with pytest.raises(SmarthandError, match=match):
        Finger(**_kwargs(**override))


def test_joint_limits_not_a_sequence_raises_smarthand_error():
    # `lengths=5` gets a message; `joint_limits=5` must too, not a bare TypeError
    with pytest.raises(SmarthandError, match=r"`joint_limits` must be a sequence of \(lower, upper\) pairs, got 5"):
        Finger(**_kwargs(joint_limits=5))


# --- the links bound (smarthand._limits.MAX_LINKS) ---------------------------------------------------------------


def test_a_finger_has_at_most_five_links():
    five = Finger(**_kwargs(lengths=(0.01,) * 5, masses=(0.01,) * 5, inertias=(1e-6,) * 5, joint_limits=((0, 1),) * 5))
    assert five.n_joints == 5
    with pytest.raises(SmarthandError, match=r"^`lengths` must have at most 5 links \(the limit MAX_LINKS.*got 6$"):
        Finger(**_kwargs(lengths=(0.01,) * 6, masses=(0.01,) * 6, inertias=(1e-6,) * 6, joint_limits=((0, 1),) * 6))
    # refused by its length alone, before 100 000 entries are converted and checked one by one
    with pytest.raises(SmarthandError, match=r"got 100000$"):
        Finger(**_kwargs(lengths=[0.01] * 100_000))
