r"""The MJCF writer against MuJoCo's own quantities.

Oracles:

* Dynamics: after ``mj_forward`` with no contact, MuJoCo's dense mass matrix (``mj_fullM``) and bias
  (``qfrc_bias``, :math:`C\dot q + G`) on the written model equal `spatial_mass_matrix_and_bias` of every finger of
  the three presets to 1e-10 relative (largest absolute difference over the largest absolute entry of
  smarthand's value; the bias's floor one torque unit as in test_spatial_dynamics_mujoco.py). A link mass changed
  by 1 % differs by more than 1e-6: the check can fail.
* Model content read back from ``MjModel``: masses, inertias (eigenvalues of smarthand's tensor vs MuJoCo's
  principal ``body_inertia``, 1e-12 relative), joint ranges, one unlimited motor per joint, the coupling equalities
  with the quoted solref/solimp, the object's mass and closed-form inertia, the settings (RK4, elliptic,
  impratio 10, noslip 20, margin 0).
* The support weld holds the object still (1e-6 m over 0.2 s), and once deactivated the object falls freely:
  :math:`z = -g t^2/2` to 1e-9 m after 0.1 s (RK4 on a constant acceleration is exact).
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from smarthand._validation import SmarthandError
from smarthand.dynamics.spatial import spatial_mass_matrix_and_bias
from smarthand.models import load_scenario
from smarthand.models.hand_presets import scenario_hand
from smarthand.models.mjcf import (
    GraspObject,
    MujocoSettings,
    hand_to_mjcf,
    rotation_quaternion,
    square_object,
)
from smarthand.models.spatial import rpy_matrix

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering: read when MuJoCo is first imported
mujoco = pytest.importorskip("mujoco", reason="the contact plant's model needs MuJoCo: pip install 'smarthand[mujoco]'")

RTOL = 1e-10
PRESETS = ("paper", "five-finger", "anatomical")


@pytest.fixture(scope="module")
def hands():
    return {p: scenario_hand(load_scenario(None, preset=p)) for p in PRESETS}


def _model(text: str):
    return mujoco.MjModel.from_xml_string(text)


def _worst(hand, model, rng, states=4):
    data = mujoco.MjData(model)
    worst_M = worst_b = 0.0
    for _ in range(states):
        data.qpos[:] = rng.uniform(-1.5, 1.5, model.nq)
        data.qvel[:] = rng.uniform(-3, 3, model.nv)
        mujoco.mj_forward(model, data)
        assert data.ncon == 0
        M_mj = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, M_mj)
        for f in hand.fingers:
            dof = [int(model.joint(j.name).dofadr[0]) for j in f.joints]
            qa = [int(model.joint(j.name).qposadr[0]) for j in f.joints]
            q, dq = data.qpos[qa], data.qvel[dof]
            g = hand.finger_gravity(f.name)
            M, b = spatial_mass_matrix_and_bias(f, q, dq, gravity=g)
            unit = 1e-3 * sum(lk.mass for lk in f.links) * 0.1 * (1 + np.abs(dq).max()) ** 2 * (1 + np.linalg.norm(g))
            worst_M = max(worst_M, np.abs(M_mj[np.ix_(dof, dof)] - M).max() / np.abs(M).max())
            worst_b = max(worst_b, np.abs(data.qfrc_bias[dof] - b).max() / max(np.abs(b).max(), unit))
    return worst_M, worst_b


@pytest.mark.parametrize("preset", PRESETS)
def test_mass_matrix_and_bias_equal_smarthand(hands, preset):
    hand = hands[preset]
    model = _model(hand_to_mjcf(hand, limits=False))
    assert not model.dof_armature.any() and not model.dof_damping.any() and not model.dof_frictionloss.any()
    worst = _worst(hand, model, np.random.default_rng(14 + len(preset)))
    assert max(worst) <= RTOL, worst


def test_a_changed_link_mass_is_detected(hands):
    hand = hands["paper"]
    index = hand.finger("index")
    links = list(index.links)
    links[1] = dataclasses.replace(links[1], mass=1.01 * links[1].mass)
    changed = dataclasses.replace(hand, fingers=(hand.fingers[0], dataclasses.replace(index, links=tuple(links))))
    worst = _worst(hand, _model(hand_to_mjcf(changed, limits=False)), np.random.default_rng(3))
    assert min(worst) > 1e-6, worst


def test_model_content(hands):
    hand = hands["anatomical"]
    model = _model(hand_to_mjcf(hand))
    for f in hand.fingers:
        for j, lk in zip(f.joints, f.links):
            jm, body = model.joint(j.name), model.body(lk.name)
            assert jm.limited[0] == 1 and np.array_equal(jm.range, [j.lower, j.upper])
            assert body.mass[0] == lk.mass
            want = np.linalg.eigvalsh(lk.inertia_matrix)
            assert np.allclose(np.sort(body.inertia), want, rtol=1e-12, atol=0)
            motor = model.actuator(f"{j.name}_motor")
            assert motor.trnid[0] == jm.id and motor.gear[0] == 1.0 and motor.ctrllimited[0] == 0
    assert model.nu == model.nv == sum(f.n_joints for f in hand.fingers)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert model.opt.impratio == 10.0 and model.opt.noslip_iterations == 20 and model.opt.timestep == 1e-3
    assert not model.geom_margin.any()


def test_couplings_are_stiff_joint_equalities(hands):
    hand = hands["paper"]
    model = _model(hand_to_mjcf(hand))
    eq = model.equality("index_joint3_coupling")
    assert eq.type[0] == mujoco.mjtEq.mjEQ_JOINT
    assert eq.obj1id[0] == model.joint("index_joint3").id and eq.obj2id[0] == model.joint("index_joint2").id
    assert np.array_equal(eq.data[:5], [0.0, 0.7, 0.0, 0.0, 0.0])
    assert np.array_equal(eq.solref, [0.002, 1.0]) and np.array_equal(eq.solimp[:3], [0.99, 0.999, 0.001])
    actuated = _model(hand_to_mjcf(hand, coupling="actuated"))
    assert actuated.neq == 0


def test_objects_and_support(hands):
    scenario = load_scenario(None, preset="paper")
    hand = hands["paper"]
    square = square_object(scenario)
    assert square.size == (0.01, 0.01, 0.01) and square.mass == 0.01
    ball = GraspObject("sphere", (0.02,), 0.03, 0.8, (0.0, 0.2, 0.0), name="ball")
    can = GraspObject("cylinder", (0.03, 0.06), 0.05, 0.6, (0.0, 0.4, 0.0), name="can")
    model = _model(hand_to_mjcf(hand, objects=(square, ball, can)))
    for obj in (square, ball, can):
        body = model.body(obj.name)
        assert body.mass[0] == obj.mass
        assert np.allclose(body.inertia, obj.inertia, rtol=1e-12, atol=0)
        assert model.geom(f"{obj.name}_geom").friction[0] == obj.friction
        # the hand frame's position in the world: R (world <- hand) p
        assert np.allclose(body.pos, hand.rotation @ obj.position, rtol=0, atol=1e-15)
    assert square.inertia[0] == pytest.approx(0.01 * 2e-4 / 12, rel=1e-15)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    start = data.body("square").xpos.copy()
    for _ in range(200):
        mujoco.mj_step(model, data)
    assert np.abs(data.body("square").xpos - start).max() <= 1e-6
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for name in ("square", "ball", "can"):
        data.eq_active[model.equality(f"{name}_support").id] = 0
    for _ in range(100):
        mujoco.mj_step(model, data)
    fell = data.body("square").xpos - start
    assert fell[2] == pytest.approx(-0.5 * 9.81 * 0.1**2, abs=1e-9)
    assert abs(fell[0]) <= 1e-12 and abs(fell[1]) <= 1e-12


def test_finger_geoms_touch_objects_not_each_other(hands):
    model = _model(hand_to_mjcf(hands["paper"], objects=(GraspObject("sphere", (0.01,), 0.01, 1.0, (0, 0, 0)),)))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)  # at q = 0 both fingers lie along x, on top of each other
    pairs = {tuple(sorted((model.geom(c.geom1).name, model.geom(c.geom2).name))) for c in data.contact[: data.ncon]}
    assert all("object_geom" in p for p in pairs), pairs
    assert any("thumb" in a or "thumb" in b for a, b in pairs)  # the sphere at the base touches the links


def test_quaternions_match_rotations():
    rng = np.random.default_rng(5)
    for _ in range(20):
        rpy = rng.uniform(-np.pi, np.pi, 3)
        R = rpy_matrix(rpy)
        w, x, y, z = rotation_quaternion(R)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, np.array([w, x, y, z]))
        assert np.abs(mat.reshape(3, 3) - R).max() <= 1e-15 * 10


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"timestep": 0.0}, r"`timestep` must be finite and > 0, got 0.0"),
        ({"integrator": "rk4"}, r"`integrator` must be one of \['Euler', 'RK4'"),
        ({"cone": "round"}, r"`cone` must be one of \['elliptic', 'pyramidal'\], got 'round'"),
        ({"noslip_iterations": -1}, r"`noslip_iterations` must be an int >= 0, got -1"),
        ({"margin": -1e-3}, r"`margin` must be finite and >= 0 \[m\], got -0.001"),
        ({"coupling_solref": (0.002,)}, r"`coupling_solref` must be 2 finite numbers"),
    ],
)
def test_settings_errors(kwargs, match):
    with pytest.raises(SmarthandError, match=match):
        MujocoSettings(**kwargs)


@pytest.mark.parametrize(
    "args, match",
    [
        (
            ("cone", (0.01,), 0.01, 1.0, (0, 0, 0)),
            r"`shape` must be one of \['box', 'cylinder', 'sphere'\], got 'cone'",
        ),
        (("box", (0.01, 0.01), 0.01, 1.0, (0, 0, 0)), r"`size` of a box must have 3 entries \[m\]"),
        (("sphere", (0.01,), -1.0, 1.0, (0, 0, 0)), r"`mass` must be finite and > 0, got -1.0"),
        (("sphere", (0.01,), 0.01, 0.0, (0, 0, 0)), r"`friction` must be finite and > 0, got 0.0"),
    ],
)
def test_object_errors(args, match):
    with pytest.raises(SmarthandError, match=match):
        GraspObject(*args)


def test_writer_errors(hands):
    with pytest.raises(SmarthandError, match=r"`coupling` must be one of \['equality', 'actuated'\], got 'mimic'"):
        hand_to_mjcf(hands["paper"], coupling="mimic")
    with pytest.raises(SmarthandError, match=r"`objects` names must be unique .*\['index_link1'\]"):
        hand_to_mjcf(
            hands["paper"], objects=(GraspObject("sphere", (0.01,), 0.01, 1.0, (0, 0, 0), name="index_link1"),)
        )


def test_the_object_friction_governs_its_contacts(hands):
    # a sphere pressed on the index pad: MuJoCo's contact takes the object's friction (priority), not the pad's 1
    hand = hands["paper"]
    tip = (0.11 + 1.5e-3 + 2e-3 - 1e-4, 0.0, 0.0)  # the straight index's pad at x = 0.11, overlapping 0.1 mm
    ball = GraspObject("sphere", (4e-3,), 0.01, 0.3, tip, name="ball")
    model = _model(hand_to_mjcf(hand, objects=(ball,)))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    pad = model.geom("index_pad").id
    contacts = [c for c in data.contact[: data.ncon] if pad in (c.geom1, c.geom2)]
    assert contacts and all(c.friction[0] == 0.3 and c.dim == 4 for c in contacts)
