"""Tests of the hand presets (`smarthand.models.hand_presets`).

Oracles: the paper's planar fingers (`paper_thumb`, `paper_index`, the paper's scenario) for what must be the
paper's; the anthropometric ratios and scaling laws restated here, independently of the TOML files, for the derived
fingers; the literature's joint limits restated here; invariants (postures inside the limits and of the form
q = S theta, weights' definiteness, distinct and ordered knuckles); reachability of every fingertip path checked
by an independent damped least-squares solve along it; the URDF round trip; and every validation message.
"""

from __future__ import annotations

import copy
import math
import tomllib
from importlib import resources

import numpy as np
import pytest

from smarthand.kinematics.spatial import coupled_fingertip_jacobian, fingertip_position, hand_fingertip_position
from smarthand.models import default_scenario, paper_index, paper_thumb
from smarthand.models.hand_presets import (
    HAND_PRESETS,
    FingerPreset,
    HandPreset,
    hand_preset_from_dict,
    load_hand_preset,
)
from smarthand.models.scenario import PIDGains, ScenarioError
from smarthand.models.spatial import SmarthandError, SpatialFinger

#: Buchholz, Armstrong & Goldstein (1992): segment length / hand length (proximal, middle, distal phalanx).
BUCHHOLZ = {
    "index": (0.245, 0.143, 0.097),
    "middle": (0.266, 0.170, 0.108),
    "ring": (0.244, 0.165, 0.107),
    "little": (0.204, 0.117, 0.093),
}
THUMB_METACARPAL_OVER_PROXIMAL = 0.251 / 0.196
LONG_FINGERS = ("index", "middle", "ring", "little")
ORDER = ("thumb",) + LONG_FINGERS
DEG = math.pi / 180.0


def _preset_data(name: str) -> dict:
    text = resources.files("smarthand.models").joinpath(f"data/{name}.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def _theta(finger: SpatialFinger, q) -> np.ndarray:
    return np.linalg.lstsq(finger.coupling_matrix, np.asarray(q), rcond=None)[0]


def _solve_along(finger: SpatialFinger, targets: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Independent coordinates reaching each target, within the limits (damped least squares, box-projected)."""
    S = finger.coupling_matrix
    lim = finger.limits_array
    # the box of theta that keeps every joint inside its limits (each coupling row has one nonzero entry)
    lo, hi = np.full(S.shape[1], -np.inf), np.full(S.shape[1], np.inf)
    for k, row in enumerate(S):
        (j,) = np.flatnonzero(row)
        a, b = sorted(lim[k] / row[j])
        lo[j], hi[j] = max(lo[j], a), min(hi[j], b)
    out = []
    for p in targets:
        for _ in range(200):
            e = p - fingertip_position(finger, S @ theta)
            if np.linalg.norm(e) < 1e-12:
                break
            J = coupled_fingertip_jacobian(finger, theta)
            step = J.T @ np.linalg.solve(J @ J.T + 1e-10 * np.eye(3), e)
            theta = np.clip(theta + step, lo, hi)
        assert np.linalg.norm(p - fingertip_position(finger, S @ theta)) < 1e-10, (finger.name, p)
        out.append(theta.copy())
    return np.array(out)


# --- the paper's preset --------------------------------------------------------------------------------------


def test_paper_preset_is_the_papers_planar_fingers():
    preset = load_hand_preset("paper")
    sc = default_scenario()
    assert preset.hand.fingers == (SpatialFinger.from_planar(paper_thumb()), SpatialFinger.from_planar(paper_index()))
    assert all(m.xyz == (0.0, 0.0, 0.0) and m.rpy == (0.0, 0.0, 0.0) for m in preset.hand.mounts)
    for name in ("thumb", "index"):
        np.testing.assert_array_equal(preset.hand.finger_gravity(name), [0.0, -sc.gravity, 0.0])
        f, setup = preset.finger(name), sc.fingers[name]
        assert f.initial == setup.initial_q
        assert f.pid == sc.pid
        np.testing.assert_array_equal(f.Q, sc.lqr[name].Q)
        np.testing.assert_array_equal(f.R, sc.lqr[name].R)
        np.testing.assert_array_equal(f.F, sc.lqr[name].F)
        spatial = preset.hand.finger(name)
        for q, point in ((f.open, setup.path.start), (f.closed, setup.path.end)):
            np.testing.assert_allclose(fingertip_position(spatial, q), [*point, 0.0], rtol=0, atol=1e-15)


def test_paper_thumb_postures_are_the_elbow_up_closed_form():
    # eqs. 10-11 with L1 = L2 = 0.04: cos q2 = (x^2 + y^2 - L1^2 - L2^2) / (2 L1 L2), q2 <= 0 (elbow up)
    f = load_hand_preset("paper").finger("thumb")
    for q, (x, y) in ((f.open, (0.035, 0.060)), (f.closed, (0.0495, 0.060))):
        q2 = -math.acos((x * x + y * y - 2 * 0.04**2) / (2 * 0.04**2))
        q1 = math.atan2(y, x) - math.atan2(0.04 * math.sin(q2), 0.04 + 0.04 * math.cos(q2))
        np.testing.assert_allclose(q, (q1, q2), rtol=0, atol=1e-12)


# --- five-finger ---------------------------------------------------------------------------------------------


def test_five_finger_has_the_cdc_structure():
    hand = load_hand_preset("five-finger").hand
    assert hand.finger_names == ORDER
    assert [f.n_joints for f in hand.fingers] == [2, 3, 3, 3, 3]
    assert sum(f.n_joints for f in hand.fingers) == 14
    assert hand.finger("thumb") == SpatialFinger.from_planar(paper_thumb())
    assert hand.finger("index") == SpatialFinger.from_planar(paper_index())
    for name in LONG_FINGERS:
        assert hand.finger(name).coupling == ((1.0, 0.0), (0.0, 1.0), (0.0, 0.7))
        assert hand.finger(name).limits_array.tolist() == paper_index().limits_array.tolist()


def test_five_finger_segments_are_the_index_scaled_by_the_stated_ratios_and_laws():
    hand = load_hand_preset("five-finger").hand
    index = paper_index()
    for name in ("middle", "ring", "little"):
        f = hand.finger(name)
        rho = [c / ci for c, ci in zip(BUCHHOLZ[name], BUCHHOLZ["index"])]
        lengths = [j.xyz[0] for j in f.joints[1:]] + [f.tip[0]]
        assert lengths == [L * r for L, r in zip(index.lengths, rho)]  # exactly
        for link, m, inertia, r in zip(f.links, index.masses, index.inertias, rho):
            assert link.mass == pytest.approx(m * r, rel=1e-15)  # m ~ L (the index's cross-section)
            assert link.inertia[2][2] == pytest.approx(inertia * r**3, rel=1e-15)  # I ~ m L^2
        np.testing.assert_allclose([lk.com[0] for lk in f.links], 0.5 * np.array(lengths), rtol=1e-15)


def test_five_finger_weights_follow_the_papers_pattern():
    preset = load_hand_preset("five-finger")
    sc = default_scenario()
    for f in preset.fingers:
        pattern = sc.lqr["thumb" if preset.hand.finger(f.name).n_joints == 2 else "index"]
        np.testing.assert_array_equal(f.Q, pattern.Q)
        np.testing.assert_array_equal(f.R, pattern.R)
        np.testing.assert_array_equal(f.F, pattern.F)
        assert f.pid == PIDGains(100.0, 100.0, 100.0) == sc.pid


def test_five_finger_long_fingers_feel_the_papers_gravity():
    hand = load_hand_preset("five-finger").hand
    for name in LONG_FINGERS:
        np.testing.assert_allclose(hand.finger_gravity(name), [0.0, -9.81, 0.0], atol=1e-15)


# --- anatomical ----------------------------------------------------------------------------------------------


def test_anatomical_has_20_joints_and_couples_every_dip_to_its_pip():
    preset = load_hand_preset("anatomical")
    hand = preset.hand
    assert hand.finger_names == ORDER
    assert [f.n_joints for f in hand.fingers] == [4] * 5
    assert sum(f.n_joints for f in hand.fingers) == 20
    # the thumb's IP follows its MCP (6/7, Hume et al.'s functional ratio 18/21): a 3D target fixes the posture
    assert hand.finger("thumb").coupling_matrix.tolist() == [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 6 / 7]]
    for name in LONG_FINGERS:
        f = hand.finger(name)
        assert f.coupling_matrix.tolist() == [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 2 / 3]]
        for q in (preset.finger(name).initial, preset.finger(name).open, preset.finger(name).closed):
            assert q[3] == 2 / 3 * q[2]


def test_anatomical_joint_limits_are_the_literatures():
    hand = load_hand_preset("anatomical").hand
    np.testing.assert_allclose(
        hand.finger("thumb").limits_array / DEG, [[0, 70], [-20, 15], [0, 50], [-20, 80]], atol=1e-12
    )
    for name in LONG_FINGERS:
        np.testing.assert_allclose(
            hand.finger(name).limits_array / DEG, [[-20, 20], [-45, 90], [0, 100], [-10, 90]], atol=1e-12
        )


def test_anatomical_segments_are_the_five_fingers():
    anatomical, five = load_hand_preset("anatomical").hand, load_hand_preset("five-finger").hand
    for name in LONG_FINGERS:
        a, f = anatomical.finger(name), five.finger(name)
        assert [j.xyz[0] for j in a.joints[2:]] + [a.tip[0]] == [j.xyz[0] for j in f.joints[1:]] + [f.tip[0]]
        assert [lk.mass for lk in a.links[1:]] == [lk.mass for lk in f.links]
        assert [lk.inertia for lk in a.links[1:]] == [lk.inertia for lk in f.links]
    thumb = anatomical.finger("thumb")
    assert [thumb.joints[2].xyz[0], thumb.joints[3].xyz[0], thumb.tip[0]] == [
        0.040 * THUMB_METACARPAL_OVER_PROXIMAL,
        0.040,
        0.040,
    ]
    assert [lk.mass for lk in thumb.links[1:]] == pytest.approx(
        [0.043 * THUMB_METACARPAL_OVER_PROXIMAL, 0.043, 0.031], rel=1e-15
    )


def test_anatomical_finger_without_abduction_is_the_five_finger_plane():
    # identity between two models: with the abduction at zero the anatomical index is the planar one
    anatomical, five = load_hand_preset("anatomical").hand, load_hand_preset("five-finger").hand
    rng = np.random.default_rng(0)
    for name in LONG_FINGERS:
        q = rng.uniform(0.0, 1.2, (20, 3))
        qa = np.column_stack([np.zeros(20), q])
        np.testing.assert_allclose(
            hand_fingertip_position(anatomical, name, qa), hand_fingertip_position(five, name, q), atol=1e-15
        )


def test_abduction_is_positive_toward_the_thumb():
    hand = load_hand_preset("anatomical").hand
    for name in LONG_FINGERS:
        straight = hand_fingertip_position(hand, name, np.zeros(4))
        spread = hand_fingertip_position(hand, name, [0.1, 0, 0, 0])
        assert spread[1] < straight[1]  # toward -y of the hand: the radial side


# --- every preset --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", HAND_PRESETS)
def test_every_posture_is_inside_its_limits_and_coupling(name):
    preset = load_hand_preset(name)
    for spatial, f in zip(preset.hand.fingers, preset.fingers):
        for q in (f.initial, f.open, f.closed):
            assert spatial.within_limits(q, tol=0.0)
            np.testing.assert_allclose(spatial.coupling_matrix @ _theta(spatial, q), q, atol=1e-15)


@pytest.mark.parametrize("name", HAND_PRESETS)
def test_every_weight_is_definite_as_required(name):
    sc = default_scenario()
    for f in load_hand_preset(name).fingers:
        Q, R, F = (np.array(m) for m in (f.Q, f.R, f.F))
        for M in (Q, R, F):
            np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(R)[0] > 0
        assert np.linalg.eigvalsh(F)[0] >= 0
        if np.linalg.eigvalsh(Q)[0] < 0:  # only the paper's own index Q, run as the paper did
            assert f.allow_indefinite_q
            np.testing.assert_array_equal(Q, sc.lqr["index"].Q)
            assert np.linalg.eigvalsh(Q)[0] == pytest.approx(-1.226, abs=1e-3)
        else:
            assert np.linalg.eigvalsh(Q)[0] >= 0


def test_only_the_three_joint_fingers_of_the_papers_pattern_have_an_indefinite_q():
    anatomical = load_hand_preset("anatomical")
    assert not any(f.allow_indefinite_q for f in anatomical.fingers)
    assert all(np.linalg.eigvalsh(np.array(f.Q))[0] > 0 for f in anatomical.fingers)


@pytest.mark.parametrize("name", HAND_PRESETS)
def test_every_fingertip_path_spans_more_than_a_centimetre_and_is_reachable(name):
    preset = load_hand_preset(name)
    s = np.linspace(0.0, 1.0, 41)
    for spatial, f in zip(preset.hand.fingers, preset.fingers):
        a, b = fingertip_position(spatial, f.open), fingertip_position(spatial, f.closed)
        assert np.linalg.norm(b - a) > 0.01
        # the cubic with zero end velocities runs along the segment a -> b: every point of it in the workspace
        thetas = _solve_along(spatial, a + s[:, None] * (b - a), _theta(spatial, f.open))
        assert np.all(spatial.within_limits(thetas @ spatial.coupling_matrix.T, tol=0.0))


@pytest.mark.parametrize("name", ("five-finger", "anatomical"))
def test_knuckles_are_distinct_and_ordered_across_the_palm(name):
    hand = load_hand_preset(name).hand
    knuckles = np.array([m.xyz for m in hand.mounts])
    assert hand.finger_names == ORDER
    assert np.all(np.diff(knuckles[:, 1]) > 0.005)  # thumb (radial) to little finger (ulnar)
    gaps = np.linalg.norm(knuckles[:, None] - knuckles[None], axis=-1)[np.triu_indices(5, 1)]
    assert gaps.min() > 0.015  # distinct: at least 15 mm apart
    assert hand.mount("middle").xyz == (0.0, 0.0, 0.0)  # the hand frame's origin
    assert np.all(knuckles[:, 0] <= 0.0)  # no knuckle distal of the middle finger's


def test_the_thumb_opposes_the_fingers():
    hand = load_hand_preset("five-finger").hand
    normal = hand.mount("thumb").rotation[:, 2]  # the thumb's flexion axis in the hand frame
    np.testing.assert_allclose(normal, [0.0, -math.sqrt(0.5), math.sqrt(0.5)], atol=1e-15)  # 45 deg from the palm
    for name in LONG_FINGERS:
        np.testing.assert_allclose(hand.mount(name).rotation[:, 2], [0.0, -1.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("name", HAND_PRESETS)
def test_urdf_round_trip_is_exact(name):
    pytest.importorskip("urdf_parser_py", reason="reading URDF needs urdf_parser_py (pip install 'smarthand[urdf]')")
    from smarthand.models.urdf import hand_from_urdf, hand_to_urdf

    hand = load_hand_preset(name).hand
    text = hand_to_urdf(hand)
    assert hand_from_urdf(text, hand.palm.name, orientation=hand.orientation, g=hand.g) == hand


def test_presets_are_loaded_once():
    assert load_hand_preset("anatomical") is load_hand_preset("anatomical")
    assert load_hand_preset("paper") == load_hand_preset("paper")


# --- errors --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", ["six-finger", 3, None])
def test_an_unknown_preset_lists_the_presets(bad):
    with pytest.raises(ScenarioError, match=r"^hand preset: must be one of \['paper', 'five-finger', 'anatomical'\]"):
        load_hand_preset(bad)


def test_an_unknown_finger_lists_the_hands_fingers():
    with pytest.raises(SmarthandError, match=r"has no finger 'pinky'; its fingers are \['thumb', 'index'"):
        load_hand_preset("five-finger").finger("pinky")


def test_the_shipped_files_read_back_through_the_public_reader():
    assert hand_preset_from_dict(_preset_data("five_finger")) == load_hand_preset("five-finger")
    assert hand_preset_from_dict(_preset_data("anatomical")) == load_hand_preset("anatomical")


def _edit(name: str, path: str, value):
    data = copy.deepcopy(_preset_data(name))
    *parents, last = path.split("/")
    table = data
    for p in parents:
        table = table[p]
    if value is KeyError:
        del table[last]
    else:
        table[last] = value
    return data


@pytest.mark.parametrize(
    ("name", "path", "value", "message"),
    [
        ("five_finger", "fingers/middle/open_deg", [1.0, 2.0, 3.0], r"^fingers\.middle\.open_deg: must have 2 entries"),
        (
            "five_finger",
            "fingers/ring/closed_deg",
            [9.0, 120.0],
            r"^fingers\.ring\.closed_deg: joint 2 \(ring_joint2\) at 120 deg is outside its limits \[0, 110\] deg",
        ),
        ("five_finger", "fingers/little/initial_deg", KeyError, r"^fingers\.little\.initial_deg: missing"),
        ("five_finger", "fingers/middle/colour", "red", r"^fingers\.middle\.colour: unknown key"),
        (
            "five_finger",
            "fingers/middle/segments",
            ["middle.proximal", "middle.middle", "middle.nail"],
            r"^fingers\.middle\.segments\[2\]: 'middle\.nail' has no coefficient in \[anthropometry\]",
        ),
        (
            "five_finger",
            "fingers/middle/scaled_from",
            ["index.proximal", "index.middle"],
            r"^fingers\.middle\.scaled_from: must have 3 entries",
        ),
        (
            "five_finger",
            "fingers/middle/joint_limits_deg",
            [[0, 90], [0, 110], [80, 0]],
            r"^fingers\.middle\.joint_limits_deg\[2\]: must have lower < upper",
        ),
        ("five_finger", "fingers/middle/lqr", "paper.ring", r"^fingers\.middle\.lqr: the paper has LQR weights for"),
        (
            "five_finger",
            "fingers/middle/lqr",
            "paper.thumb",
            r"^fingers\.middle\.lqr: Q must be a finite \(6, 6\) matrix for 3 joints",
        ),
        ("five_finger", "fingers/thumb/open_deg", [0.0, 0.0], r"^fingers\.thumb\.open_deg: `path = \"paper\"` gives"),
        ("five_finger", "fingers/middle/mount_xyz", [0.0, 0.0], r"^fingers\.middle\.mount_xyz: must have 3 entries"),
        ("five_finger", "hand/orientation", "upside_down", r"^hand\.orientation: must be one of"),
        ("five_finger", "controllers/pid/kp", -1.0, r"^controllers\.pid\.kp: must be > 0"),
        ("five_finger", "scaling/mass_exponent", "cube", r"^scaling\.mass_exponent: must be a finite number"),
        ("five_finger", "anthropometry/index.middle", 0.0, r'^anthropometry\."index\.middle": must be > 0'),
        ("five_finger", "reference/pinky", ["a"], r"^reference\.pinky: must be a finger of the paper"),
        ("five_finger", "schema_version", 2, r"^schema_version: must be 1, got 2"),
        ("anatomical", "fingers/index/chain", "helical", r"^fingers\.index\.chain: must be 'planar' or 'knuckle'"),
        (
            "anatomical",
            "knuckle",
            KeyError,
            r"^fingers\.thumb\.chain: a chain of kind \"knuckle\" needs the \[knuckle\]",
        ),
        ("anatomical", "knuckle/mass", 0.0, r"^knuckle\.mass: must be > 0"),
        ("anatomical", "fingers/ring/joints", ["a", "b", "c"], r"^fingers\.ring\.joints: must have 4 entries"),
        ("anatomical", "fingers/ring/axes", [[0, 0, 1]], r"^fingers\.ring\.axes: must be 4 axes"),
        (
            "anatomical",
            "fingers/ring/axes",
            [[0, 0, 0], [0, 0, 1], [0, 0, 1], [0, 0, 1]],
            r"^fingers\.ring: `axis` of joint 'ring_mcp_abduction' must be a nonzero vector",
        ),
        ("anatomical", "fingers/little/lqr", "five_joint", r"^fingers\.little\.lqr: must name a table of \[lqr\]"),
        (
            "anatomical",
            "fingers/little/closed_deg",
            [25.0, 61.0, 60.0],
            r"^fingers\.little\.closed_deg: joint 1 \(little_mcp_abduction\) at 25 deg is outside",
        ),
        (
            "anatomical",
            "fingers/index/coupling",
            [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 1, 1.2]],
            r"^fingers\.index\.closed_deg: joint 4 \(index_dip\) at 99 deg is outside its limits \[-10, 90\] deg",
        ),
        (
            "anatomical",
            "fingers/index/coupling",
            [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
            r"^fingers\.index: `coupling` must have shape \(4, k\)",
        ),
        ("anatomical", "fingers/thumb/joints", ["cmc", "cmc", "mcp", "ip"], r"^fingers\.thumb: `joints` names must be"),
    ],
)
def test_invalid_values_name_their_key(name, path, value, message):
    with pytest.raises(ScenarioError, match=message):
        hand_preset_from_dict(_edit(name, path, value))


def test_the_papers_path_is_only_for_the_papers_planar_fingers():
    data = _edit("five_finger", "fingers/middle/path", "paper")
    del data["fingers"]["middle"]["open_deg"], data["fingers"]["middle"]["closed_deg"]
    with pytest.raises(ScenarioError, match=r'^fingers\.middle\.path: must be "paper" on a planar chain named as'):
        hand_preset_from_dict(data)
    data = _edit("five_finger", "fingers/index/path", "table1")
    with pytest.raises(ScenarioError, match=r'^fingers\.index\.path: must be "paper"'):
        hand_preset_from_dict(data)


def test_an_unreachable_paper_point_names_the_path():
    data = _edit("five_finger", "fingers/thumb/joint_limits_deg", [[0, 90], [-20, 0]])
    with pytest.raises(
        ScenarioError, match=r"^fingers\.thumb\.path: finger 'thumb': point \(0\.035, 0\.06\) m is outside"
    ):
        hand_preset_from_dict(data)


def test_an_indefinite_weight_names_its_lqr_table():
    data = _preset_data("anatomical")
    Q = np.array(data["lqr"]["four_joint"]["Q"])
    Q[0, 4] = Q[4, 0] = 20.0  # |Q_04| > sqrt(Q_00 Q_44): indefinite
    data["lqr"]["four_joint"]["Q"] = Q.tolist()
    with pytest.raises(ScenarioError, match=r"^lqr\.four_joint\.Q: Q must be positive semidefinite; its smallest"):
        hand_preset_from_dict(data)
    data["lqr"]["four_joint"]["allow_indefinite_q"] = True
    assert hand_preset_from_dict(data).finger("thumb").allow_indefinite_q
    data["lqr"]["four_joint"]["R"] = np.zeros((4, 4)).tolist()
    with pytest.raises(ScenarioError, match=r"^lqr\.four_joint\.R: R must be positive definite"):
        hand_preset_from_dict(data)


def test_a_hand_preset_checks_its_fingers():
    preset = load_hand_preset("paper")
    thumb, index = preset.fingers
    with pytest.raises(SmarthandError, match=r"`fingers` must be one FingerPreset per finger of the hand"):
        HandPreset("p", preset.hand, (thumb,))
    bad = FingerPreset("thumb", (0.0, 0.0), (2.0, 0.0), thumb.closed, thumb.pid, thumb.Q, thumb.R, thumb.F)
    with pytest.raises(SmarthandError, match=r"`open` of finger 'thumb' joint 1 \(thumb_joint1\) at 114\.592 deg"):
        HandPreset("p", preset.hand, (bad, index))
    skew = FingerPreset("index", index.initial, (0.1, 0.2, 0.3), index.closed, index.pid, index.Q, index.R, index.F)
    with pytest.raises(SmarthandError, match=r"`open` of finger 'index' is not of the form q = S theta"):
        HandPreset("p", preset.hand, (thumb, skew))
    strict = FingerPreset("index", index.initial, index.open, index.closed, index.pid, index.Q, index.R, index.F)
    with pytest.raises(SmarthandError, match=r"`Q` of finger 'index' must be positive semidefinite; .* -1\.226"):
        HandPreset("p", preset.hand, (thumb, strict))
