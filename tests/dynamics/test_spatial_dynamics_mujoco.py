r"""The compiled spatial dynamics against a second independent engine: MuJoCo, loaded from smarthand's URDF.

Each finger (or hand) is exported with `finger_to_urdf` / `hand_to_urdf` and compiled by MuJoCo's own URDF
importer, with a ``<mujoco><compiler .../></mujoco>`` element inserted so that the inertials are taken as written
(``balanceinertia="false"``, ``inertiafromgeom="false"``) and no static body is merged (``fusestatic="false"``).
Armature, damping and friction loss are zero (URDF has none; the test asserts it). Gravity is ``model.opt.gravity``
(MuJoCo's world is the URDF root: the finger's base frame, or the palm's for a hand). After ``mj_forward``, the
dense mass matrix is ``mj_fullM`` and the bias ``qfrc_bias`` (:math:`C\dot q + G`, MuJoCo's RNE at zero
acceleration), compared with `spatial_mass_matrix_and_bias` over the full joint space (a URDF ``<mimic>`` becomes
a MuJoCo joint equality constraint, which changes neither). The relative error is the largest absolute entry of
the difference over the largest absolute entry of smarthand's value (for the bias at least a torque unit, as in
the Pinocchio tests), and must be at most 1e-10. A finger whose exported model has one link's mass changed by
1 % must differ by more than 1e-6: the check can fail.

(Named ``test_spatial_dynamics_mujoco.py``: test directories are not packages, so basenames must be unique.)
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smarthand.dynamics.spatial import spatial_mass_matrix_and_bias
from smarthand.models import paper_index, paper_thumb
from smarthand.models.hand_presets import load_hand_preset
from smarthand.models.spatial import SpatialFinger
from smarthand.models.urdf import finger_to_urdf, hand_to_urdf
from spatial_chains import random_finger, random_rotation

mujoco = pytest.importorskip(
    "mujoco", reason="MuJoCo is the second dynamics oracle; install it with pip install 'smarthand[mujoco]'"
)

RTOL = 1e-10
COMPILER = (
    '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="false" inertiafromgeom="false"/>'
    "</mujoco>"
)
PAPER = [SpatialFinger.from_planar(paper_thumb()), SpatialFinger.from_planar(paper_index())]
PRESET_FINGERS = [(p, f.name) for p in ("five-finger", "anatomical") for f in load_hand_preset(p).hand.fingers]
CHAINS = [(n, seed) for n in range(1, 6) for seed in range(4)]


def _mujoco_model(urdf: str, root: str):
    head = f'<robot name="{root}">'
    assert head in urdf
    model = mujoco.MjModel.from_xml_string(urdf.replace(head, head + COMPILER, 1))
    assert not model.dof_armature.any() and not model.dof_damping.any() and not model.dof_frictionloss.any()
    return model


def _mujoco_dynamics(model, data, q, dq):
    data.qpos[:], data.qvel[:] = q, dq
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return M, data.qfrc_bias.copy()


def _torque_unit(f, dq, g) -> float:
    reach = 0.1 * f.n_joints
    return 1e-3 * sum(lk.mass for lk in f.links) * reach * (reach * (1 + np.abs(dq).max()) ** 2 + np.linalg.norm(g))


def _relative(got, want, floor=1e-300) -> float:
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    return float(np.abs(got - want).max()) / max(float(np.abs(want).max()), floor)


def _random_gravity(rng) -> np.ndarray:
    g = rng.normal(size=3)
    return g * rng.uniform(0.5, 15.0) / np.linalg.norm(g)


def _worst_differences(f, rng, gravities, states=5, model_finger=None) -> tuple[float, float]:
    """Worst relative differences of M and b between smarthand on `f` and MuJoCo on `model_finger`'s URDF."""
    exported = f if model_finger is None else model_finger
    model = _mujoco_model(finger_to_urdf(exported), exported.name)
    data = mujoco.MjData(model)
    n = f.n_joints
    assert (model.nq, model.nv) == (n, n)
    assert [model.joint(k).name for k in range(model.njnt)] == [j.name for j in f.joints]
    worst_M = worst_b = 0.0
    for g in gravities:
        model.opt.gravity[:] = g
        for _ in range(states):
            q, dq = rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n)
            M_mj, b_mj = _mujoco_dynamics(model, data, q, dq)
            M, b = spatial_mass_matrix_and_bias(f, q, dq, gravity=g)
            worst_M = max(worst_M, _relative(M_mj, M))
            worst_b = max(worst_b, _relative(b_mj, b, floor=_torque_unit(f, dq, g)))
    return worst_M, worst_b


@pytest.mark.parametrize("f", PAPER, ids=["thumb", "index"])
def test_paper_fingers_agree_with_mujoco(f):
    rng = np.random.default_rng(31)
    worst = _worst_differences(f, rng, [_random_gravity(rng) for _ in range(2)] + [np.array([0.0, -9.81, 0.0])])
    assert max(worst) <= RTOL, worst


@pytest.mark.parametrize("preset, name", PRESET_FINGERS, ids=[f"{p}-{n}" for p, n in PRESET_FINGERS])
def test_preset_fingers_agree_with_mujoco(preset, name):
    hand = load_hand_preset(preset).hand
    rng = np.random.default_rng(len(preset) * 100 + hand.finger_names.index(name))
    worst = _worst_differences(hand.finger(name), rng, [hand.finger_gravity(name), _random_gravity(rng)])
    assert max(worst) <= RTOL, worst


@pytest.mark.parametrize("n, seed", CHAINS)
def test_random_chains_agree_with_mujoco(n, seed):
    rng = np.random.default_rng(7000 + 100 * n + seed)
    f = random_finger(rng, n)
    worst = _worst_differences(f, rng, [_random_gravity(rng) for _ in range(2)])
    assert max(worst) <= RTOL, worst


@pytest.mark.parametrize("preset", ["five-finger", "anatomical"])
def test_whole_preset_hands_agree_with_mujoco_finger_by_finger(preset):
    rng = np.random.default_rng(17)
    base = load_hand_preset(preset).hand
    hand = dataclasses.replace(base, orientation=random_rotation(rng))  # gravity anywhere in the hand frame
    model = _mujoco_model(hand_to_urdf(hand), hand.name)
    assert model.nv == sum(f.n_joints for f in hand.fingers)
    model.opt.gravity[:] = hand.gravity  # the palm is the root: MuJoCo's world is the hand frame
    data = mujoco.MjData(model)
    for _ in range(3):
        q, dq = rng.uniform(-2, 2, model.nq), rng.uniform(-2, 2, model.nv)
        M_mj, b_mj = _mujoco_dynamics(model, data, q, dq)
        blocks = []
        for f in hand.fingers:
            idx = [int(model.joint(j.name).dofadr[0]) for j in f.joints]
            blocks += idx
            M, b = spatial_mass_matrix_and_bias(f, q[idx], dq[idx], gravity=hand.finger_gravity(f.name))
            assert _relative(M_mj[np.ix_(idx, idx)], M) <= RTOL
            assert _relative(b_mj[idx], b, floor=_torque_unit(f, dq[idx], hand.gravity)) <= RTOL
            others = np.setdiff1d(np.arange(model.nv), idx)
            assert not M_mj[np.ix_(idx, others)].any()  # fingers on a fixed palm do not couple
        assert sorted(blocks) == list(range(model.nv))


@pytest.mark.parametrize("f", [PAPER[1], load_hand_preset("anatomical").hand.finger("middle")], ids=["index", "middle"])
def test_a_changed_link_mass_is_detected(f):
    k = f.n_joints // 2
    links = list(f.links)
    links[k] = dataclasses.replace(links[k], mass=1.01 * links[k].mass)
    changed = dataclasses.replace(f, links=tuple(links))
    rng = np.random.default_rng(3)
    g = [np.array([0.0, -9.81, 0.0])]
    assert max(_worst_differences(f, rng, g, model_finger=f)) <= RTOL  # the unchanged export agrees
    worst_M, worst_b = _worst_differences(f, rng, g, model_finger=changed)
    assert worst_M > 1e-6 and worst_b > 1e-6, (worst_M, worst_b)
