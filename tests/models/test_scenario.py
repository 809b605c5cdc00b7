"""Tests of the scenario value objects: equality and hashing by value, read-only arrays and mappings.

Oracles: invariants (a scenario built twice, or by another route, is equal and hashes equal; a copy through
`pickle` or `dataclasses.replace` is equal) and an exhaustive one: every leaf of the packaged mapping that a
scenario reads, when changed, makes the scenario unequal, so that a cache keyed on the scenario never
mixes up two runs.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import pickle
import tomllib
from collections.abc import Mapping

import numpy as np
import pytest

from smarthand import default_scenario, load_scenario
from smarthand.models import Finger, default_scenario_text, scenario_from_dict
from smarthand.models.conditions import Actuator, Conditions, Disturbance, ModelError, Sampling, SensorNoise
from smarthand.models.scenario import (
    FingerSetup,
    JointGains,
    LQRWeights,
    PathSpec,
    PIDGains,
    PIDTuning,
    ScenarioError,
)


@pytest.fixture(scope="module")
def paper():
    return default_scenario()


# --- equal by value ------------------------------------------------------------------------------


def test_a_scenario_built_twice_is_equal_and_hashes_equal(paper):
    again = default_scenario()
    assert again is not paper
    assert again == paper and hash(again) == hash(paper)
    assert len({paper, again}) == 1


def test_equivalent_routes_give_equal_scenarios(tmp_path, paper):
    # `raw` records what was read (here 20 and 20.0, a full file and an empty one): it does not take part
    path = tmp_path / "paper.toml"
    path.write_text(default_scenario_text(), encoding="utf-8")
    routes = [
        scenario_from_dict({}),
        load_scenario(None),
        load_scenario(path),
        scenario_from_dict({"simulation": {"tf": 20}}),
        dataclasses.replace(paper, raw={}),
    ]
    assert routes[3].raw["simulation"]["tf"] == 20 and isinstance(routes[3].raw["simulation"]["tf"], int)
    for sc in routes:
        assert sc == paper and hash(sc) == hash(paper)


def test_replace_and_pickle_keep_the_value(paper):
    assert dataclasses.replace(paper) == paper
    assert dataclasses.replace(paper, pid=PIDGains(100.0, 100.0, 100.0)) == paper
    copied = pickle.loads(pickle.dumps(paper))
    assert copied == paper and hash(copied) == hash(paper)
    assert isinstance(copied.lqr["index"].Q, np.ndarray) and not copied.lqr["index"].Q.flags.writeable


def test_replace_with_plain_dicts_freezes_them(paper):
    # callers (a gain sweep) rebuild sections as dicts of their own: the scenario still hashes
    w = paper.lqr["thumb"]
    same = dataclasses.replace(paper, lqr={**paper.lqr, "thumb": LQRWeights(Q=w.Q * 1.0, R=w.R, F=w.F)})
    assert same == paper and hash(same) == hash(paper)
    assert not isinstance(same.lqr, dict) and isinstance(same.lqr, Mapping)
    changed = dataclasses.replace(paper, lqr={**paper.lqr, "thumb": LQRWeights(Q=w.Q * 2.0, R=w.R, F=w.F)})
    assert changed != paper


# --- unequal when anything a run reads differs -----------------------------------------------------


def _tuned(**gains):
    return {name: PIDGains(*g) for name, g in gains.items()}


CHANGES = {
    "a mass": {"fingers": {"thumb": {"masses": [0.0431, 0.031]}}},
    "a Q entry": {"controllers": {"lqr": {"thumb": {"Q": (np.eye(4) * 10.0 + np.diag([0, 0, 0, 1e-9])).tolist()}}}},
    "an R entry": {"controllers": {"lqr": {"index": {"R": (np.eye(3) / 29).tolist()}}}},
    "a condition": {"conditions": {"model": {"mass": 0.1}}},
    "a disturbance": {"conditions": {"disturbance": {"constant": 1e-3}}},
    "a PID gain": {"controllers": {"pid": {"kd": 101.0}}},
    "a torque PID gain": {"controllers": {"pid_torque": {"thumb": {"kp": [1.0, 2.0]}}}},
    "an IK option": {"ik": {"anfis": {"seed": 1}}},
    "a path": {"fingers": {"index": {"trajectory": {"end": [0.011, 0.060]}}}},
    "the horizon": {"simulation": {"tf": 19.0}},
}


@pytest.mark.parametrize("change", sorted(CHANGES))
def test_changing_a_numeric_field_makes_scenarios_unequal(change, paper):
    sc = scenario_from_dict(CHANGES[change])
    assert sc != paper and paper != sc
    assert len({sc, paper}) == 2


def test_tuned_gains_take_part_in_equality_and_hashing(paper):
    assert paper.tuned_pid == {} and isinstance(paper.tuned_pid, Mapping)
    a = dataclasses.replace(paper, tuned_pid=_tuned(thumb=(50.0, 20.0, 10.0)))
    b = dataclasses.replace(default_scenario(), tuned_pid=_tuned(thumb=(50.0, 20.0, 10.0)))
    assert a == b and hash(a) == hash(b)
    assert a != paper
    assert a != dataclasses.replace(paper, tuned_pid=_tuned(thumb=(50.0, 20.0, 10.5)))
    assert a != dataclasses.replace(paper, tuned_pid=_tuned(index=(50.0, 20.0, 10.0)))
    assert a.tuned_pid["thumb"].kd == 10.0


@pytest.mark.parametrize(
    ("tuned", "match"),
    [
        ({"middle": PIDGains(1.0, 1.0, 1.0)}, r"tuned_pid: must map finger names \['index', 'thumb'\] to PIDGains, "),
        ({"thumb": (1.0, 1.0, 1.0)}, r"tuned_pid\.thumb: must be a PIDGains, got \(1\.0, 1\.0, 1\.0\)"),
    ],
)
def test_tuned_gains_of_an_unknown_finger_or_type_are_refused(tuned, match, paper):
    with pytest.raises(ScenarioError, match=match):
        dataclasses.replace(paper, tuned_pid=tuned)


def _base_mapping() -> dict:
    """The packaged mapping, with every leaf free to change: sampled control (so that noise, rate limits and
    delays may be set) and positive definite LQR state weights (so that `allow_indefinite_q` may be false)."""
    data = tomllib.loads(default_scenario_text())
    data["conditions"]["control"]["rate"] = 1000.0
    data["conditions"]["actuator"]["torque_limit"] = 1.0
    data["conditions"]["actuator"]["rate_limit"] = 100.0
    for name, n in (("thumb", 2), ("index", 3)):
        data["controllers"]["lqr"][name]["Q"] = (np.eye(2 * n) * 10.0).tolist()
    return data


def _leaves(node, path=()):
    """Paths of every scalar of `node` (a symmetric matrix entry with its mirror, as one leaf)."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, (*path, key))
    elif isinstance(node, list) and node and all(isinstance(r, list) for r in node) and path[-1] in ("Q", "R", "F"):
        for i in range(len(node)):
            for j in range(i, len(node)):
                yield (*path, (i, j))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _leaves(value, (*path, i))
    else:
        yield path


def _set(data, path, value):
    *head, last = path
    node = functools.reduce(lambda n, k: n[k], head, data)
    if isinstance(last, tuple):
        i, j = last
        node[i][j] = node[j][i] = value
    else:
        node[last] = value


def _get(data, path):
    *head, last = path
    node = functools.reduce(lambda n, k: n[k], head, data)
    return node[last[0]][last[1]] if isinstance(last, tuple) else node[last]


def _candidates(value):
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, int):
        return [value + 1, value - 1]
    if isinstance(value, float):
        if not math.isfinite(value):
            return [1.0]
        if value == 0.0:
            return [1e-6, -1e-6]
        return [value * (1 + 1e-6), value * (1 - 1e-6)]
    return [c for c in ("gbell", "polar", "ga", "newton", "none", "pd", "Euler", "pyramidal") if c != value]


BASE = _base_mapping()
LEAVES = [p for p in _leaves(BASE) if p != ("schema_version",)]


def test_the_exhaustive_leaf_list_covers_every_section():
    assert {p[0] for p in LEAVES} == set(BASE) - {"schema_version"}
    assert len(LEAVES) > 150


def test_every_leaf_a_scenario_reads_takes_part_in_equality():
    # nothing from the input is left out of `==` and `hash` except the record `raw`
    base = scenario_from_dict(BASE)
    unchanged = []
    for path in LEAVES:
        for value in _candidates(_get(BASE, path)):
            data = copy.deepcopy(BASE)
            _set(data, path, value)
            try:
                sc = scenario_from_dict(data)
            except ScenarioError:
                continue
            if sc == base or hash(sc) == hash(base):
                unchanged.append(path)
            break
        else:
            pytest.fail(f"no valid change found for {path}")
    assert unchanged == []


def test_a_scenario_is_an_lru_cache_key(paper):
    calls = []

    @functools.lru_cache(maxsize=4)
    def horizon(scenario):
        calls.append(scenario)
        return scenario.tf - scenario.t0

    assert horizon(paper) == horizon(default_scenario()) == 20.0
    assert horizon(scenario_from_dict({"simulation": {"tf": 4.0}})) == 4.0
    assert horizon(dataclasses.replace(paper, tuned_pid=_tuned(index=(1.0, 2.0, 3.0)))) == 20.0
    assert len(calls) == 3


# --- read-only data ------------------------------------------------------------------------------


def test_weights_are_read_only_arrays_usable_as_matrices(paper):
    w = paper.lqr["index"]
    for M in (w.Q, w.R, w.F):
        assert isinstance(M, np.ndarray) and M.dtype == np.float64 and not M.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        w.Q[0, 0] = 1.0
    x = np.ones(6)
    assert float(x @ w.Q @ x) == float(np.sum(w.Q))
    assert (w.Q * 2.0).flags.writeable  # arithmetic gives ordinary arrays


def test_weights_copy_the_callers_arrays():
    Q, R, F = np.eye(2), np.eye(1), np.zeros((2, 2))
    w = LQRWeights(Q=Q, R=R, F=F)
    assert Q.flags.writeable  # the caller's array is not frozen
    Q[0, 0] = 5.0
    assert w.Q[0, 0] == 1.0
    assert w == LQRWeights(Q=np.eye(2), R=np.eye(1), F=np.zeros((2, 2)))
    assert hash(w) == hash(LQRWeights(Q=np.eye(2), R=np.eye(1), F=np.zeros((2, 2))))


def test_weights_compare_shape_dtype_and_every_bit():
    w = LQRWeights(Q=np.eye(2), R=np.eye(1), F=np.zeros((2, 2)))
    assert w != LQRWeights(Q=np.eye(2), R=np.eye(1), F=np.zeros((1, 4)))  # same bytes, another shape
    one_ulp = np.diag([1.0, np.nextafter(1.0, 2.0)])
    assert w != LQRWeights(Q=one_ulp, R=np.eye(1), F=np.zeros((2, 2)))
    assert w != LQRWeights(Q=np.eye(2, dtype=np.float32), R=np.eye(1), F=np.zeros((2, 2)))
    assert w != "not weights"


def test_mappings_are_read_only():
    sc = default_scenario()  # not the shared fixture: today's dicts would be changed in place
    with pytest.raises(TypeError):
        sc.fingers["thumb"] = sc.fingers["index"]
    with pytest.raises(TypeError):
        sc.ik_options["anfis"]["seed"] = 3
    assert sc.fingers == dict(sc.fingers) and list(sc.fingers) == ["thumb", "index"]
    assert dict(sc.ik_options["anfis"])["seed"] == 0


@pytest.mark.parametrize(
    "make",
    [
        lambda: PathSpec((0.0, 0.1), (0.1, 0.0)),
        lambda: PIDGains(1.0, 2.0, 3.0),
        lambda: JointGains((1.0, 2.0), (0.0, 0.0), (3.0, 4.0)),
        lambda: PIDTuning((1.0, 2.0), (1.0, 2.0), (1.0, 2.0), seed=0, popsize=5, maxiter=10),
        lambda: default_scenario().fingers["index"],
        lambda: Finger("f", (0.04,), (0.04,), (6e-6,), ((0.0, 1.0),)),
        lambda: ModelError(mass=0.1),
        lambda: SensorNoise(q_noise=1e-3, seed=3),
        lambda: Actuator(torque_limit=0.5),
        lambda: Disturbance(amplitude=0.01, frequency=2.0),
        lambda: Sampling(rate=100.0, delay=1e-3),
        lambda: Conditions(sensor=SensorNoise(q_noise=1e-3), control=Sampling(rate=100.0)),
    ],
    ids=lambda make: type(make()).__name__,
)
def test_every_part_of_a_scenario_is_a_value(make):
    a, b = make(), make()
    assert a is not b and a == b and hash(a) == hash(b)


def test_finger_setup_compares_its_finger_by_value(paper):
    setup = paper.fingers["thumb"]
    heavier = dataclasses.replace(setup, finger=dataclasses.replace(setup.finger, masses=(0.05, 0.031)))
    assert heavier != setup
    assert isinstance(setup, FingerSetup)
