"""Tests of `scenario_from_dict`: merging a partial mapping over the defaults, and every validation message."""

from __future__ import annotations

import copy
import math
import re

import numpy as np
import pytest

from smarthand import ScenarioError, SmarthandError, default_scenario
from smarthand.models.scenario_validation import scenario_from_dict


@pytest.fixture(scope="module")
def paper():
    return default_scenario()


# --- merging over the defaults ---------------------------------------------------------------------


def test_partial_override_keeps_every_other_default(paper):
    data = {"simulation": {"tf": 5.0}, "fingers": {"thumb": {"masses": [0.05, 0.04]}}}
    before = copy.deepcopy(data)
    sc = scenario_from_dict(data)
    assert sc.tf == 5.0 and sc.t0 == paper.t0
    assert sc.fingers["thumb"].finger.masses == (0.05, 0.04)
    assert sc.fingers["thumb"].finger.lengths == paper.fingers["thumb"].finger.lengths
    assert sc.fingers["index"] == paper.fingers["index"]
    assert sc.raw["simulation"]["tf"] == 5.0 and sc.raw["simulation"]["gravity"] == 9.81
    assert data == before  # the input is not modified
    assert default_scenario().tf == 20.0  # nor is the cached default


def test_initial_joint_rates_can_be_set():
    # scenario_from_dict reads `initial_dq` (FingerSetup.initial_dq, default zero), so a file must be able to set it
    sc = scenario_from_dict({"fingers": {"thumb": {"initial_dq": [0.1, -0.2]}}})
    assert sc.fingers["thumb"].initial_dq == (0.1, -0.2)
    with pytest.raises(ScenarioError, match=r"fingers\.index\.initial_dq: must have 3 entries, got 2"):
        scenario_from_dict({"fingers": {"index": {"initial_dq": [0.0, 0.0]}}})


def test_indefinite_q_accepted_when_allowed():
    bad_q = np.diag([1.0, 1.0, -1.0, 1.0]).tolist()
    sc = scenario_from_dict({"controllers": {"lqr": {"allow_indefinite_q": True, "thumb": {"Q": bad_q}}}})
    assert np.linalg.eigvalsh(sc.lqr["thumb"].Q)[0] == -1.0


def test_zero_terminal_weight_and_semidefinite_q_accepted():
    # the paper: "F(tf) can be the zero matrix"; a semidefinite Q is admissible (eq. 35)
    zero = np.zeros((4, 4)).tolist()
    sc = scenario_from_dict(
        {
            "controllers": {
                "lqr": {
                    "allow_indefinite_q": False,
                    "thumb": {"F": zero, "Q": zero},
                    "index": {"Q": np.eye(6).tolist()},
                }
            }
        }
    )
    np.testing.assert_array_equal(sc.lqr["thumb"].F, 0.0)


# --- bad input: every validation message ---------------------------------------------------------

NAN, INF = math.nan, math.inf


def _lqr(name, **w):
    return {"controllers": {"lqr": {name: w}}}


BAD = [
    ({"simulaton": {}}, r"simulaton: unknown key; did you mean 'simulation'\?"),
    ({"simulation": {"tff": 1.0}}, r"simulation\.tff: unknown key; did you mean 'tf'\?"),
    ({"fingers": {"thumb": {"masess": [1, 1]}}}, r"fingers\.thumb\.masess: unknown key; did you mean 'masses'\?"),
    (
        {"zzzz": 1},
        r"zzzz: unknown key; expected one of \['conditions', 'controllers', 'figures', 'fingers', .*'simulation'\]",
    ),
    ({"simulation": 3}, r"simulation: must be a table, got 3"),
    ({"fingers": {"middle": {}}}, r"fingers\.middle: unknown finger; expected one of \['index', 'thumb'\]"),
    ({"schema_version": 2}, r"schema_version: must be 1, got 2"),
    ({"simulation": {"tf": 0.0}}, r"simulation\.tf: must be greater than simulation\.t0 = 0\.0, got 0\.0"),
    ({"simulation": {"t0": 30.0}}, r"simulation\.tf: must be greater than simulation\.t0 = 30\.0, got 20\.0"),
    ({"simulation": {"gravity": NAN}}, r"simulation\.gravity: must be finite, got nan"),
    ({"simulation": {"rtol": INF}}, r"simulation\.rtol: must be finite, got inf"),
    ({"simulation": {"tf": -INF}}, r"simulation\.tf: must be finite, got -inf"),
    ({"simulation": {"dt_out": 0}}, r"simulation\.dt_out: must be > 0, got 0"),
    ({"simulation": {"dt_out": 30.0}}, r"simulation\.dt_out: must be at most tf - t0 = 20\.0, got 30\.0"),
    ({"simulation": {"gravity": -1}}, r"simulation\.gravity: must be >= 0, got -1"),
    ({"simulation": {"atol": 0.0}}, r"simulation\.atol: must be > 0, got 0\.0"),
    ({"simulation": {"t0": "a"}}, r"simulation\.t0: must be a number, got 'a'"),
    ({"simulation": {"t0": True}}, r"simulation\.t0: must be a number, got True"),
    ({"fingers": {"thumb": {"masses": [-0.1, 0.03]}}}, r"fingers\.thumb\.masses\[0\]: must be > 0, got -0\.1"),
    ({"fingers": {"thumb": {"lengths": [0.04, 0.0]}}}, r"fingers\.thumb\.lengths\[1\]: must be > 0, got 0\.0"),
    ({"fingers": {"thumb": {"inertias": [-1e-6, 1e-6]}}}, r"fingers\.thumb\.inertias\[0\]: must be > 0"),
    ({"fingers": {"thumb": {"lengths": [0.04, INF]}}}, r"fingers\.thumb\.lengths\[1\]: must be finite, got inf"),
    ({"fingers": {"thumb": {"masses": [0.1]}}}, r"fingers\.thumb\.masses: must have 2 entries, got 1"),
    ({"fingers": {"thumb": {"masses": 0.1}}}, r"fingers\.thumb\.masses: must be a list of numbers, got 0\.1"),
    (
        {"fingers": {"thumb": {"com": [0.05, 0.02]}}},
        r"fingers\.thumb\.com\[0\]: must lie on the link, in \[0, 0\.04\] m, got 0\.05",
    ),
    ({"fingers": {"thumb": {"com": [-0.01, 0.02]}}}, r"fingers\.thumb\.com\[0\]: must be >= 0, got -0\.01"),
    (
        {"fingers": {"thumb": {"joint_limits_deg": [[90, 0], [-80, 0]]}}},
        r"fingers\.thumb\.joint_limits_deg\[0\]: must have lower < upper, got \[90\.0, 0\.0\]",
    ),
    (
        {"fingers": {"thumb": {"joint_limits_deg": [[0, 90]]}}},
        r"fingers\.thumb\.joint_limits_deg: must be a list of 2 \[lower, upper\] pairs",
    ),
    (
        {"fingers": {"thumb": {"joint_limits_deg": [[0, 90], [-80]]}}},
        r"fingers\.thumb\.joint_limits_deg\[1\]: must have 2 entries",
    ),
    ({"fingers": {"thumb": {"base": [0.0]}}}, r"fingers\.thumb\.base: must have 2 entries, got 1"),
    (
        {"fingers": {"index": {"coupling": [[1, 0], [0, 1]]}}},
        r"fingers\.index\.coupling: must be a 3x2 matrix \(list of 3 rows of 2 numbers\), got 2 rows",
    ),
    (
        {"fingers": {"index": {"coupling": [[1, 0], [1, 0], [1, 0]]}}},
        r"fingers\.index: `coupling` must be finite with full column rank",
    ),
    ({"fingers": {"thumb": {"ik": 3}}}, r"fingers\.thumb\.ik: must be the name of an inverse-kinematics method, got 3"),
    ({"ik": {"hybrid": 1}}, r"ik\.hybrid: must be the name of an inverse-kinematics method or \"none\", got 1"),
    ({"ik": {"anfis": {"seed": -1}}}, r"ik\.anfis\.seed: must be an integer >= 0, got -1"),
    ({"ik": {"ga": {"seed": 1.5}}}, r"ik\.ga\.seed: must be an integer >= 0, got 1\.5"),
    ({"ik": {"anfis": {"epochs": NAN}}}, r"ik\.anfis\.epochs: must be an integer >= 1, got nan"),
    ({"ik": {"ga": {"popsize": True}}}, r"ik\.ga\.popsize: must be an integer >= 1, got True"),
    ({"fingers": {"thumb": {"initial_q": [0, NAN]}}}, r"fingers\.thumb\.initial_q\[1\]: must be finite, got nan"),
    (
        {"fingers": {"thumb": {"trajectory": {"start": [1, 2, 3]}}}},
        r"fingers\.thumb\.trajectory\.start: must have 2 entries, got 3",
    ),
    ({"controllers": {"pid": {"kp": -1}}}, r"controllers\.pid\.kp: must be >= 0, got -1"),
    (
        {"controllers": {"lqr": {"allow_indefinite_q": "yes"}}},
        r"controllers\.lqr\.allow_indefinite_q: must be true or false, got 'yes'",
    ),
    (
        {"controllers": {"lqr": {"allow_indefinite_q": False}}},
        r"controllers\.lqr\.index\.Q: must be positive semidefinite; its smallest eigenvalue is -1\.226 "
        r"\(set controllers\.lqr\.allow_indefinite_q = true",
    ),
    (
        _lqr("thumb", Q=[[1.0, 1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
        r"controllers\.lqr\.thumb\.Q: must be symmetric; max \|M - M'\| is 1",
    ),
    (_lqr("thumb", Q=np.eye(3).tolist()), r"controllers\.lqr\.thumb\.Q: must be a 4x4 matrix"),
    (
        _lqr("thumb", Q=[[1.0, NAN, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
        r"thumb\.Q\[0\]\[1\]: must be finite",
    ),
    (
        _lqr("thumb", R=[[0.0, 0], [0, 1]]),
        r"controllers\.lqr\.thumb\.R: must be positive definite; its smallest eigenvalue is 0",
    ),
    (
        _lqr("thumb", R=[[-1.0, 0], [0, 1]]),
        r"controllers\.lqr\.thumb\.R: must be positive definite; its smallest eigenvalue is -1",
    ),
    (_lqr("thumb", R=[[1.0, 0.5], [0, 1]]), r"controllers\.lqr\.thumb\.R: must be symmetric"),
    (
        _lqr("thumb", R=[[1.0, 0]]),
        r"controllers\.lqr\.thumb\.R: must be a 2x2 matrix \(list of 2 rows of 2 numbers\), got 1 rows",
    ),
    (_lqr("thumb", F=np.diag([1.0, -1, 1, 1]).tolist()), r"controllers\.lqr\.thumb\.F: must be positive semidefinite"),
    ({"controllers": {"lqr": {"thumb": "x"}}}, r"controllers\.lqr\.thumb: must be a table, got 'x'"),
    ({"figures": {"object_side": 0}}, r"figures\.object_side: must be > 0, got 0"),
    ({"figures": {"object_center": [0.0]}}, r"figures\.object_center: must have 2 entries, got 1"),
]


@pytest.mark.parametrize(("data", "match"), BAD, ids=[m[:48] for _, m in BAD])
def test_bad_scenario_values_raise_with_key_path(data, match):
    with pytest.raises(ScenarioError, match=match) as info:
        scenario_from_dict(data)
    assert isinstance(info.value, SmarthandError)
    assert info.value.errors and str(info.value) == "; ".join(info.value.errors)


def test_not_a_table():
    with pytest.raises(ScenarioError, match=r"scenario must be a table, got \[1\]"):
        scenario_from_dict([1])


def test_every_problem_is_reported_at_once():
    data = {
        "simulation": {"tff": 1.0, "gravity": -1.0},
        "fingers": {"thumb": {"masses": [-1.0, 1.0]}},
        "controllers": {"pid": {"kd": "x"}},
    }
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    keys = sorted(e.split(":")[0] for e in info.value.errors)
    assert keys == ["controllers.pid.kd", "fingers.thumb.masses[0]", "simulation.gravity", "simulation.tff"]


def test_a_user_q_does_not_inherit_the_presets_permission():
    # the paper preset allows its own indefinite Q; a mapping that brings its own Q must opt in itself
    bad_q = np.diag([1.0, 1.0, -2.0, 1.0]).tolist()
    with pytest.raises(ScenarioError, match=r"thumb\.Q: must be positive semidefinite; its smallest eigenvalue is -2"):
        scenario_from_dict({"controllers": {"lqr": {"thumb": {"Q": bad_q}}}})
    # overriding another weight keeps the preset's own (indefinite) index Q accepted
    sc = scenario_from_dict({"controllers": {"lqr": {"index": {"F": np.zeros((6, 6)).tolist()}}}})
    assert np.linalg.eigvalsh(sc.lqr["index"].Q)[0] < 0


def test_indefinite_q_refused_for_a_user_q_when_not_allowed():
    bad_q = np.diag([1.0, 1.0, -2.0, 1.0]).tolist()
    with pytest.raises(ScenarioError, match=r"thumb\.Q: must be positive semidefinite; its smallest eigenvalue is -2"):
        scenario_from_dict({"controllers": {"lqr": {"allow_indefinite_q": False, "thumb": {"Q": bad_q}}}})


def test_indefinite_terminal_weight_message_does_not_suggest_a_switch_that_ignores_it():
    # allow_indefinite_q only relaxes Q; an indefinite F is refused even with it, so its message
    # must not tell the user to set it
    bad_f = np.diag([1.0, -1.0, 1.0, 1.0]).tolist()
    with pytest.raises(ScenarioError, match=r"controllers\.lqr\.thumb\.F: must be positive semidefinite") as info:
        scenario_from_dict({"controllers": {"lqr": {"allow_indefinite_q": True, "thumb": {"F": bad_f}}}})
    (msg,) = info.value.errors
    assert "allow_indefinite_q" not in msg


# --- sizes that drive memory or time, and garbage with exit 0 (issue 11) -------------------------------------------


def _consistent_finger(n: int) -> dict:
    """A thumb table of `n` links, every list and matrix of the right size (the finger itself is valid)."""
    eye = [[1.0 if i == j else 0.0 for j in range(2 * n)] for i in range(2 * n)]
    return {
        "fingers": {
            "thumb": {
                "lengths": [0.08 / n] * n,
                "masses": [0.01] * n,
                "inertias": [1e-6] * n,
                "com": [0.04 / n] * n,
                "joint_limits_deg": [[0.0, 90.0]] * n,
                "initial_q": [0.0] * n,
                "initial_dq": [0.0] * n,
            }
        },
        "controllers": {
            "pid_torque": {"thumb": {"kp": [0.1] * n, "ki": [0.1] * n, "kd": [0.01] * n}},
            "lqr": {"thumb": {"Q": eye, "R": [row[:n] for row in eye[:n]], "F": eye}},
        },
    }


def test_a_finger_of_more_than_five_links_is_refused_by_its_lengths_alone():
    # a consistent 12-link finger used to validate, then its symbolic dynamics grew to 23.6 GB
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(_consistent_finger(12))
    assert info.value.errors == [
        "fingers.thumb.lengths: must list at most 5 link lengths (the limit MAX_LINKS), got 12"
    ]
    # 100 000 entries (a 200 000 x 200 000 LQR placeholder): test_exhausting_sizes_are_refused_under_a_memory_limit


def test_five_links_validate():
    sc = scenario_from_dict(_consistent_finger(5))
    assert sc.fingers["thumb"].finger.n_joints == 5


def test_duplicate_controllers_are_refused():
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"controllers": {"compare": ["pid", "lqr", "pid"]}})
    assert info.value.errors == ["controllers.compare[2]: 'pid' is listed twice (also controllers.compare[0])"]


@pytest.mark.parametrize("delay", [20.0, 100.0])
def test_a_delay_not_shorter_than_the_motion_is_refused(delay):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"conditions": {"control": {"rate": 1000.0, "delay": delay}}})
    assert info.value.errors == [
        "conditions.control.delay: must be shorter than the motion, tf - t0 = 20 s (a command would reach the "
        f"actuator after tf), got {delay:g} s"
    ]
    assert scenario_from_dict({"conditions": {"control": {"rate": 1000.0, "delay": 19.9}}}).conditions.control.delay


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"n_train": 1}, r"ik\.anfis\.n_train: must be at least 96 for networks of 16 rules on 2 inputs .* got 1$"),
        ({"n_train": 300, "n_mfs": [100, 1]}, r"ik\.anfis\.n_train: must be at least 600 .*got 300$"),
        ({"n_train": 10**9}, r"ik\.anfis\.n_train: must be at most 1000000 \(the limit MAX_TRAINING_SAMPLES\)"),
        ({"n_train": 10**23}, r"ik\.anfis\.n_train: must be at most 1000000 .*got 100000000000000000000000$"),
        (
            {"n_train": 500_000},
            r"ik\.anfis\.n_train: must be at most 416666 .* n_train x 48, may hold 2e\+07 entries "
            r"\(the limit MAX_DESIGN_ENTRIES\), got 500000$",
        ),
        ({"epochs": 10**6}, r"ik\.anfis\.epochs: must be at most 10000 \(the limit MAX_EPOCHS\), got 1000000$"),
        ({"n_mfs": [10**9, 1]}, r"ik\.anfis\.n_mfs\[0\]: must be at most 4096 \(the limit MAX_ANFIS_RULES\)"),
    ],
)
def test_anfis_training_sets_are_bounded_both_ways(options, match):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"ik": {"anfis": options}})
    assert len(info.value.errors) == 1 and re.search(match, info.value.errors[0]), info.value.errors


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"ik": {"ga": {"popsize": 10**6}}}, r"ik\.ga\.popsize: must be at most 1000 \(the limit MAX_POPSIZE\)"),
        ({"ik": {"ga": {"maxiter": 10**9}}}, r"ik\.ga\.maxiter: must be at most 10000 \(the limit MAX_GENERATIONS\)"),
        ({"controllers": {"pid_ga": {"popsize": 10**6}}}, r"controllers\.pid_ga\.popsize: must be at most 1000"),
        ({"controllers": {"pid_ga": {"maxiter": 10**9}}}, r"controllers\.pid_ga\.maxiter: must be at most 10000"),
    ],
)
def test_differential_evolution_budgets_are_bounded(data, key):
    with pytest.raises(ScenarioError, match=key):
        scenario_from_dict(data)


def _toml_list(values) -> str:
    return "[" + ", ".join(_toml_list(v) if isinstance(v, list) else repr(float(v)) for v in values) + "]"


def _toml(table: dict, prefix: str = "") -> str:
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
    lines = [f"[{prefix}]"] if prefix and scalars else []
    lines += [f"{k} = {_toml_list(v) if isinstance(v, list) else v}" for k, v in scalars.items()]
    for k, v in table.items():
        if isinstance(v, dict):
            lines.append(_toml(v, f"{prefix}.{k}" if prefix else k))
    return "\n".join(lines)


@pytest.mark.parametrize(
    ("name", "text", "command", "match"),
    [
        # 12 links: the old code derived the dynamics to 23.6 GB (8 links: 32 s)
        ("links12", None, ["equations", "--finger", "thumb"], r"fingers\.thumb\.lengths: .* got 12$"),
        (
            "links1e5",
            "[fingers.thumb]\nlengths = [" + "0.001, " * 99_999 + "0.001]\n",
            ["equations", "--finger", "thumb"],
            r"got 100000$",
        ),
        (
            "n_train1e9",
            "[ik.anfis]\nn_train = 1000000000\n",
            ["train-anfis", "--finger", "thumb"],
            r"ik\.anfis\.n_train: must be at most 1000000",
        ),
        (
            "n_train24",
            "[ik.anfis]\nn_train = 100000000000000000000000\n",
            ["train-anfis", "--finger", "thumb"],
            r"ik\.anfis\.n_train: must be at most 1000000 .*got 100000000000000000000000$",
        ),
    ],
)
def test_exhausting_sizes_are_refused_under_a_memory_limit(tmp_path, name, text, command, match):
    from limited import assert_refused, run_limited

    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(text if text is not None else _toml(_consistent_finger(12)), encoding="utf-8")
    out = ["--out", str(tmp_path / "m.npz")] if command[0] == "train-anfis" else []
    proc = run_limited([*command, "--config", str(cfg), *out], cwd=tmp_path, timeout=60)
    assert_refused(proc, match)
    assert sorted(p.name for p in tmp_path.iterdir()) == [cfg.name]
