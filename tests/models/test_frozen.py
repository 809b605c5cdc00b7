"""Tests of the read-only containers behind the scenario's value semantics (invariants of `==` and `hash`)."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from smarthand.models._frozen import FrozenMap, array_key, freeze, read_only_array


def test_frozen_map_compares_like_a_dict_and_hashes_by_items():
    a, b = FrozenMap({"x": 1, "y": (2, 3)}), FrozenMap([("y", (2, 3)), ("x", 1)])
    assert a == b and hash(a) == hash(b)  # order does not matter, as for dicts
    assert a == {"x": 1, "y": (2, 3)} and {"y": (2, 3), "x": 1} == a
    assert a != {"x": 1} and a != FrozenMap({"x": 1, "y": (2, 4)})
    assert a != [("x", 1), ("y", (2, 3))]
    assert list(a) == ["x", "y"] and list(b) == ["y", "x"]  # but the order given is kept
    assert {**a} == dict(a) == {"x": 1, "y": (2, 3)} and a.get("z") is None and len(a) == 2


def test_frozen_map_is_read_only_and_copies_its_input():
    source = {"x": 1}
    m = FrozenMap(source)
    source["x"] = 2
    assert m["x"] == 1
    with pytest.raises(TypeError):
        m["x"] = 3  # type: ignore[index]
    with pytest.raises(AttributeError):
        m.update({"x": 3})  # type: ignore[attr-defined]


def test_frozen_map_survives_pickle_and_deepcopy():
    m = FrozenMap({"a": FrozenMap({"b": (1, 2)})})
    for copied in (pickle.loads(pickle.dumps(m)), copy.deepcopy(m), copy.copy(m)):
        assert copied == m and hash(copied) == hash(m) and isinstance(copied["a"], FrozenMap)
    assert repr(m) == "FrozenMap({'a': FrozenMap({'b': (1, 2)})})"


def test_an_unhashable_value_fails_only_when_hashed():
    m = FrozenMap({"a": [1]})
    assert m == {"a": [1]}
    with pytest.raises(TypeError, match="unhashable"):
        hash(m)


def test_freeze_makes_nested_mappings_and_lists_hashable():
    frozen = freeze({"ga": {"seed": 0, "n_mfs": [16, [1]]}, "hybrid": "anfis"})
    assert isinstance(frozen, FrozenMap) and isinstance(frozen["ga"], FrozenMap)
    assert frozen["ga"]["n_mfs"] == (16, (1,))
    assert hash(frozen) == hash(freeze({"hybrid": "anfis", "ga": {"n_mfs": (16, (1,)), "seed": 0}}))
    assert freeze(3.5) == 3.5 and freeze(frozen) == frozen


def test_read_only_array_is_a_frozen_copy():
    a = np.arange(4.0).reshape(2, 2)
    r = read_only_array(a)
    assert not r.flags.writeable and a.flags.writeable and not np.shares_memory(a, r)
    np.testing.assert_array_equal(r, a)
    assert read_only_array([[1.0, 2.0]]).dtype == np.float64


def test_array_key_is_shape_dtype_and_bytes():
    a = np.eye(2)
    assert array_key(a) == array_key(np.eye(2).copy(order="F"))  # the same value, another memory layout
    assert array_key(a) != array_key(a.reshape(1, 4))
    assert array_key(a) != array_key(a.astype(np.float32))
    assert array_key(np.array([0.0])) != array_key(np.array([-0.0]))  # bit for bit: the signed zeros differ
