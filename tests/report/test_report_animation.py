"""The animation: link positions from joint angles, and frames that replay them.

Oracles: forward kinematics (the chain's last point is the fingertip of `forward_kinematics`), rigid links
(consecutive points stay one link length apart in every frame), and the motion itself (frame ``i`` holds the
positions at instant ``i``).
"""

import numpy as np
import pytest

pytest.importorskip("plotly", reason="the report needs Plotly: pip install 'smarthand[report]'")

from smarthand._validation import SmarthandError
from smarthand.kinematics.forward import forward_kinematics
from smarthand.kinematics.spatial import hand_fingertip_position
from smarthand.models import paper_index, paper_thumb
from smarthand.models.hand_presets import load_hand_preset
from smarthand.report import LinkMotion, animation_figure, planar_link_motion, spatial_link_motion
from smarthand.report.animation import frame_indices


def _motion(finger, T=7, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = finger.limits_array[:, 0], finger.limits_array[:, 1]
    q_des = lo + (hi - lo) * rng.random((T, finger.n_joints))
    q = lo + (hi - lo) * rng.random((T, finger.n_joints))
    return planar_link_motion(finger, np.linspace(0, 1, T), q_des, q), q_des, q


@pytest.mark.parametrize("factory", [paper_thumb, paper_index])
def test_the_chain_ends_at_the_fingertip_and_keeps_its_link_lengths(factory):
    finger = factory()
    m, q_des, q = _motion(finger)
    assert m.desired.shape == (7, finger.n_joints + 1, 2) and m.dimension == 2
    np.testing.assert_allclose(m.actual[:, -1], forward_kinematics(finger, q), atol=1e-15)
    np.testing.assert_allclose(m.desired[:, -1], forward_kinematics(finger, q_des), atol=1e-15)
    for pts in (m.desired, m.actual):
        np.testing.assert_allclose(pts[:, 0], np.broadcast_to(finger.base, (7, 2)))
        lengths = np.linalg.norm(np.diff(pts, axis=1), axis=-1)
        np.testing.assert_allclose(lengths, np.broadcast_to(finger.lengths, lengths.shape), rtol=1e-12)


def test_frame_indices_keep_both_ends_and_the_budget():
    idx = frame_indices(2001, 201)
    assert idx[0] == 0 and idx[-1] == 2000 and len(idx) == 201 and np.all(np.diff(idx) == 10)
    assert list(frame_indices(5, 201)) == [0, 1, 2, 3, 4]
    with pytest.raises(SmarthandError, match=r"`frames` must be an integer >= 2, got 1"):
        frame_indices(10, 1)


def test_each_frame_holds_the_positions_of_its_instant():
    thumb, index = paper_thumb(), paper_index()
    (a, _, _), (b, _, _) = _motion(thumb, seed=1), _motion(index, seed=2)
    fig = animation_figure({"PID": [a, b], "LQR": [a, b]})
    animated = fig.layout.meta["times"], fig.layout.meta["animated"]
    assert len(fig.frames) == 7 and animated[0] == pytest.approx(list(np.linspace(0, 1, 7)), abs=1e-6)
    # desired panel: thumb, index; then per controller: (ghost desired, actual) of thumb, then of index
    order = [(a, "desired"), (b, "desired")] + [(m, w) for _ in range(2) for m in (a, b) for w in ("desired", "actual")]
    assert animated[1] == list(range(len(order)))
    for i in (0, 3, 6):
        frame = fig.frames[i]
        assert frame.name == str(i) and list(frame.traces) == animated[1]
        for trace, (m, which) in zip(frame.data, order):
            pts = getattr(m, which)[i]
            np.testing.assert_allclose(trace.x, pts[:, 0], atol=1e-6)
            np.testing.assert_allclose(trace.y, pts[:, 1], atol=1e-6)
    assert [ann.text for ann in fig.layout.annotations] == ["desired", "PID", "LQR"]


def test_motions_must_agree_and_be_of_a_supported_dimension():
    with pytest.raises(SmarthandError, match=r"`desired` and `actual` must both have shape \(T, k, 2\) or \(T, k, 3\)"):
        LinkMotion("f", np.zeros(3), np.zeros((3, 2, 2)), np.zeros((3, 3, 2)))
    with pytest.raises(SmarthandError, match=r"got \(3, 2, 4\) and \(3, 2, 4\)"):
        LinkMotion("f", np.zeros(3), np.zeros((3, 2, 4)), np.zeros((3, 2, 4)))
    a, _, _ = _motion(paper_thumb(), T=7)
    b, _, _ = _motion(paper_thumb(), T=5)
    with pytest.raises(SmarthandError, match=r"must share the instants .* has 5 instants in 2 dimensions, expected 7"):
        animation_figure({"PID": [a], "LQR": [b]})
    with pytest.raises(SmarthandError, match="must map at least one title"):
        animation_figure({})


def _spatial_motions(T=5, seed=3):
    hand = load_hand_preset("five-finger").hand
    rng = np.random.default_rng(seed)
    out = {}
    for name in ("index", "middle"):
        lim = hand.finger(name).limits_array
        q_des, q = (lim[:, 0] + (lim[:, 1] - lim[:, 0]) * rng.random((T, len(lim))) for _ in range(2))
        out[name] = (spatial_link_motion(hand, name, np.linspace(0, 2, T), q_des, q), q_des, q)
    return hand, out


def test_a_spatial_finger_ends_at_its_fingertip_in_the_hand_frame():
    hand, motions = _spatial_motions()
    for name, (m, q_des, q) in motions.items():
        assert m.dimension == 3 and m.actual.shape == (5, hand.finger(name).n_joints + 1, 3)
        np.testing.assert_allclose(m.actual[:, -1], hand_fingertip_position(hand, name, q), atol=1e-15)
        np.testing.assert_allclose(m.desired[:, -1], hand_fingertip_position(hand, name, q_des), atol=1e-15)
        # rigid links: every segment keeps its length through the motion (mounted, so the first may move none)
        seg = np.linalg.norm(np.diff(np.concatenate([m.desired, m.actual]), axis=1), axis=-1)
        np.testing.assert_allclose(seg, np.broadcast_to(seg[0], seg.shape), rtol=1e-9, atol=1e-12)


def test_spatial_frames_move_3d_traces_in_scenes_and_ask_for_redraw():
    _, motions = _spatial_motions()
    chains = [m for m, _, _ in motions.values()]
    fig = animation_figure({"PID": chains})
    assert fig.layout.meta["redraw"] is True
    assert {tr.type for tr in fig.data} == {"scatter3d"} and fig.layout.scene2.aspectmode == "manual"
    frame = fig.frames[4]
    np.testing.assert_allclose(frame.data[3].z, chains[0].actual[4][:, 2], atol=1e-6)  # PID panel, index, actual
    assert frame.data[3].type == "scatter3d"
    planar = animation_figure({"PID": [_motion(paper_thumb())[0]]})
    assert planar.layout.meta["redraw"] is False


def test_the_palm_is_the_closed_polygon_through_the_mounts_and_stays_still():
    from smarthand.report.animation import HAND_CAMERA, palm_outline

    hand, motions = _spatial_motions()
    palm = palm_outline(hand)
    assert palm.shape == (len(hand.fingers) + 1, 3)
    np.testing.assert_array_equal(palm[:-1], [m.xyz for m in hand.mounts])
    np.testing.assert_array_equal(palm[-1], palm[0])
    chains = [m for m, _, _ in motions.values()]
    fig = animation_figure({"PID": chains, "LQR": chains}, outlines=[palm], camera=HAND_CAMERA)
    drawn = [tr for tr in fig.data if tr.line.color == "#555"]
    assert sorted(tr.scene for tr in drawn) == ["scene", "scene2", "scene3"]  # one per panel
    for tr in drawn:
        np.testing.assert_allclose(np.stack([tr.x, tr.y, tr.z], axis=-1), palm, atol=1e-6)
    moved = set(fig.layout.meta["animated"])
    assert not moved & {i for i, tr in enumerate(fig.data) if tr.line.color == "#555"}  # not in the frames
    for scene in (fig.layout.scene, fig.layout.scene2, fig.layout.scene3):
        assert scene.camera.up.z == 1 and scene.camera.eye.x == HAND_CAMERA["eye"]["x"]
        # the palm is inside every scene's box
        for c, j in zip("xyz", range(3)):
            lo, hi = getattr(scene, f"{c}axis").range
            assert lo <= palm[:, j].min() and palm[:, j].max() <= hi


def test_outlines_must_have_the_points_dimension():
    _, motions = _spatial_motions()
    chains = [m for m, _, _ in motions.values()]
    with pytest.raises(
        SmarthandError, match=r"`outlines` must hold arrays of shape \(p, 3\), like the points; got \(4"
    ):
        animation_figure({"PID": chains}, outlines=[np.zeros((4, 2))])
    planar = animation_figure({"PID": [_motion(paper_thumb())[0]]}, outlines=[np.zeros((3, 2))], camera={"eye": {}})
    assert "scene" not in planar.to_dict()["layout"] and planar.data[-1].line.color == "#555"  # camera ignored
