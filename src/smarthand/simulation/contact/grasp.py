r"""A grasp in the contact plant: plan, approach, squeeze, remove the support, hold (`simulate_grasp`).

The run, with the defaults (the paper's case: thumb and index pinch the 10 mm square of figure 4, a 10 g cube):

1. **Plan** (`smarthand.kinematics.grasp.plan_grasp`): contacts on the square's two x faces, pad targets and
   pre-contact points 3 mm outside; IK from the fingers' closed postures (the scenario's reference at ``tf``).
2. **Start** at the pre-contact postures, at rest, the object on its support (a weld).
3. **Approach** over `approach_time` (0.5 s): the paper's cubic (eqs. 1-7) from the pre-contact point to the pad
   target 1 mm inside the face, in joint space by IK (`smarthand.kinematics.reference.joint_reference`), tracked by
   the registered controller (default ``lqr``).
4. **Contact**: each finger switches to force regulation on its own (`smarthand.control.grasp.GraspController`).
5. **Release** the support at `release_time` (1 s), then **hold** for `hold_time` (2 s): held if the object moves
   at most 1 mm in that window.

Every control period (MuJoCo's step, 1 ms) the controller reads the joints and each finger's measured normal force
(the sum over its contacts with the object of ``mj_contactForce``'s normal component: a fingertip force sensor),
and writes the torques held over the step. Recorded every period: joints, torques, per-finger normal and friction
force, the net contact force on the object, its position, the deepest penetration, the coupling residual, phases.
"""

from __future__ import annotations

import time as _time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from smarthand._validation import SmarthandError
from smarthand.control.controllers import make_controller
from smarthand.control.grasp import PHASES, GraspController, GripParameters, SampledLaw
from smarthand.kinematics.grasp import grasp_fingers, plan_grasp
from smarthand.kinematics.reference import joint_reference
from smarthand.kinematics.spatial import fingertip_position
from smarthand.models.grasp_objects import grasp_object
from smarthand.models.hand_presets import scenario_hand
from smarthand.models.mjcf import GraspObject, MujocoSettings, square_object
from smarthand.models.scenario import Scenario
from smarthand.simulation.contact.plant import MujocoPlant, OffscreenCamera
from smarthand.simulation.contact.result import GraspResult
from smarthand.simulation.preparation import scenario_reference
from smarthand.trajectory.cubic import cubic_trajectory

__all__ = ["default_grasp_object", "default_object_position", "simulate_grasp"]


def _positive(value, name: str) -> float:
    v = float(value)
    if not (np.isfinite(v) and v > 0):
        raise SmarthandError(f"`{name}` must be finite and > 0 [s], got {value!r}")
    return v


def default_object_position(scenario: Scenario, fingers: Sequence[str] = ("thumb", "index")) -> tuple[float, ...]:
    """Where a grasp puts its object by default, in the hand frame [m].

    A planar scenario: its square's centre (``object_center``, z = 0), figure 4's. A hand: the midpoint of the
    grasping fingers' closed fingertips (the scenario's reference at ``tf``) — a hand scenario's
    ``object_center`` is the paper's planar value, which means nothing on a palm.

    Parameters
    ----------
    scenario : Scenario
    fingers : sequence of str
        The grasping fingers.

    Returns
    -------
    tuple of float, shape (3,)
    """
    if scenario.hand is None:
        return square_object(scenario).position
    hand = scenario.hand
    tips = []
    for name in fingers:
        mount = hand.mount(name)
        q = scenario_reference(scenario, name)(scenario.tf)[0]
        tips.append(mount.rotation @ fingertip_position(hand.finger(name), q) + np.asarray(mount.xyz))
    return tuple(float(v) for v in np.mean(tips, axis=0))


def default_grasp_object(scenario: Scenario, grasp: str = "tip_pinch", fingers: Sequence[str] = ("thumb", "index")):
    """The object a grasp takes by default.

    A tip pinch: the scenario's square as a cube (``figures.object_side``, ``object_mass``, ``object_friction``:
    10 mm, 10 g, friction 1 by default) at `default_object_position`. The other grasps:
    the hand preset's object for the grasp (`smarthand.models.grasp_objects.grasp_object`).

    Parameters
    ----------
    scenario : Scenario
    grasp : str
        A grasp type.
    fingers : sequence of str
        The grasping fingers (where a tip pinch puts its square).

    Returns
    -------
    GraspObject

    Raises
    ------
    SmarthandError
        Where the hand has no object for the grasp (one line).
    """
    hand = scenario_hand(scenario)
    grasp_fingers(hand, grasp)  # the grasp type and the hand's fingers first
    if grasp == "tip_pinch":
        side = float(scenario.object_side)
        mass, friction = scenario.object_mass, scenario.object_friction
        return GraspObject(
            "box", (side,) * 3, mass, friction, default_object_position(scenario, fingers), name="square"
        )
    return grasp_object(hand.name, grasp)


def _finger_forces(plant: MujocoPlant, obj_geom: int, owner: Sequence[int], nf: int, force6: np.ndarray):
    """Per finger (normal, friction) on the object [N], the net force on the object (world) and the deepest
    penetration [m].

    `owner` maps each geom to the index of the finger it belongs to (-1: none), of `nf` fingers; `force6` is
    scratch, shape (6,).
    """
    mujoco, m, d = plant.mujoco, plant.model, plant.data
    normal = np.zeros(nf)
    tangent = np.zeros((nf, 3))
    net = np.zeros(3)
    depth = 0.0
    contact = d.contact  # the contacts' fields as arrays, shape (ncon, ...)
    for i, (geom1, geom2) in enumerate(zip(contact.geom1.tolist(), contact.geom2.tolist())):
        if obj_geom not in (geom1, geom2):
            continue
        mujoco.mj_contactForce(m, d, i, force6)
        # in floats (a few 3-vectors: NumPy's calls would cost more than the arithmetic)
        fn, f1, f2 = force6[:3].tolist()  # in the contact frame: normal, then the two tangents
        n0, n1, n2, a0, a1, a2, b0, b1, b2 = contact.frame[i].tolist()  # rows: normal (geom1 to geom2), tangents
        sign = 1.0 if geom2 == obj_geom else -1.0  # the frame's force acts on geom2
        on = (sign * (n0 * fn + a0 * f1 + b0 * f2), sign * (n1 * fn + a1 * f1 + b1 * f2),
              sign * (n2 * fn + a2 * f1 + b2 * f2))  # fmt: skip
        net += on
        k = owner[geom1 if geom2 == obj_geom else geom2]
        if k >= 0:
            along = on[0] * n0 + on[1] * n1 + on[2] * n2
            normal[k] += fn
            tangent[k] += (on[0] - along * n0, on[1] - along * n1, on[2] - along * n2)
            depth = max(depth, -float(contact.dist[i]))
    return normal, np.sqrt((tangent * tangent).sum(axis=1)), net, depth


def simulate_grasp(
    scenario: Scenario,
    *,
    obj: GraspObject | None = None,
    fingers: tuple[str, ...] | None = None,
    grasp: str = "tip_pinch",
    controller: str = "lqr",
    grip: GripParameters | None = None,
    settings: MujocoSettings | None = None,
    approach_time: float = 0.5,
    release_time: float = 1.0,
    hold_time: float = 2.0,
    link_collisions: bool | None = None,
    picture: bool = False,
    frame_period: float | None = None,
) -> GraspResult:
    """Grasp `obj` with `fingers` of `scenario`'s hand in MuJoCo and hold it after its support is removed.

    Parameters
    ----------
    scenario : Scenario
        Its hand (`smarthand.models.hand_presets.scenario_hand`) and its controllers' gains.
    obj : GraspObject, optional
        Default: for a tip pinch the scenario's square as a cube (`default_grasp_object`);
        for the other grasps the hand preset's object for the grasp (`smarthand.models.grasp_objects`).
    fingers : tuple of str, optional
        The grasping fingers; default the grasp type's (`smarthand.kinematics.grasp.grasp_fingers`).
    grasp : str
        A grasp type of `smarthand.kinematics.grasp.GRASP_TYPES`.
    controller : str
        The approach law, a registered controller (``lqr`` by default; ``pid``, ``pd``, ...).
    grip : GripParameters, optional
        The contact law and switching; default 1 N.
    settings : MujocoSettings, optional
        MuJoCo's settings; default the scenario's (``[mujoco]``, `Scenario.mujoco`: 1 ms RK4, elliptic cone,
        impratio 10, noslip 20, margin 0 by default).
    approach_time, release_time, hold_time : float
        The approach's duration, the support's removal, the hold after it [s] (``release_time >= approach_time``).
    link_collisions : bool, optional
        Whether the links' capsules touch the object. Default: yes for a lateral pinch (the object rests on the
        side of a finger) and a hand's tip pinch; not for a planar
        scenario (the paper's two fingers rise from one base below the square, so with the pads on its side faces
        both distal links pass through its lower corners: the paper's fingers are lines, not bodies), nor for the
        multi-finger grasps (a pad at the tip of a finger curled round a ball or a bar puts the distal or middle
        link through it, where a human finger meets it with the volar side of its phalanges: only the pads
        touch, and the plan does not check the links).
    picture : bool
        Render the final state offscreen into ``GraspResult.image`` (set ``MUJOCO_GL=egl`` before MuJoCo is first
        imported); where rendering fails, ``info["render_note"]`` says why and the run is kept.
    frame_period : float, optional
        Also render a frame every `frame_period` seconds into ``GraspResult.frames`` (an animation), with the
        picture's camera.

    Returns
    -------
    GraspResult

    Raises
    ------
    SmarthandError
        For bad times, an unreachable grasp (one line), or a controller that diverges.
    """
    approach_time = _positive(approach_time, "approach_time")
    release_time = _positive(release_time, "release_time")
    hold_time = _positive(hold_time, "hold_time")
    if release_time < approach_time:
        raise SmarthandError(f"`release_time` must be >= `approach_time` {approach_time} s, got {release_time} s")
    grip = GripParameters() if grip is None else grip
    settings = scenario.mujoco if settings is None else settings
    hand = scenario_hand(scenario)
    fingers = grasp_fingers(hand, grasp) if fingers is None else tuple(fingers)
    if obj is None:
        obj = default_grasp_object(scenario, grasp, fingers)
    closed = {name: scenario_reference(scenario, name)(scenario.tf)[0] for name in fingers}
    if link_collisions is None:
        link_collisions = grasp == "lateral_pinch" or (scenario.hand is not None and grasp == "tip_pinch")
    plan = plan_grasp(
        hand, obj, grasp=grasp, fingers=fingers, initial=closed, pad_radius=settings.pad_radius,
        link_radius=settings.link_radius if link_collisions else None,
    )  # fmt: skip
    plant = MujocoPlant(scenario, list(fingers), objects=(obj,), settings=settings, link_collisions=link_collisions)
    h = plant.timestep
    laws = {}
    for part in plan.fingers:
        name = part.finger
        chain = hand.finger(name)
        zero = np.zeros(3)
        if plan.straight_approach:
            path = cubic_trajectory(0.0, part.pre_contact_base, zero, approach_time, part.target_base, zero)
            reference = joint_reference(chain, path)
        else:
            rest = np.zeros(chain.n_joints)  # a support's q_pre is its q_target: it holds its posture
            reference = cubic_trajectory(0.0, part.q_pre, rest, approach_time, part.q_target, rest).evaluate
        law = SampledLaw(make_controller(controller, scenario, name), reference)
        gain = grip.force_gain if grip.force_gain is not None else (20.0 if part.reach < 0.99 else 0.0)
        own = replace(grip, grip_force=grip.grip_force * part.share, force_gain=gain)
        laws[name] = GraspController(
            chain, scenario.gravity_vector(name), law, part.normal_base, own, regulated=part.regulated
        )
        plant.set_state(name, part.q_pre, np.zeros(chain.n_joints))
    plant.forward()
    steps = round((release_time + hold_time) / h)
    released = round(release_time / h)
    m = steps + 1
    nf = len(fingers)
    t = h * np.arange(m)
    q = [np.empty((m, hand.finger(f).n_joints)) for f in fingers]
    dq = [np.empty_like(a) for a in q]
    q_des = [np.empty_like(a) for a in q]
    tau = [np.empty_like(a) for a in q]
    normal, friction = np.zeros((nf, m)), np.zeros((nf, m))
    net, position = np.zeros((m, 3)), np.zeros((m, 3))
    depth, coupling, phase = np.zeros(m), np.zeros(m), np.zeros((nf, m), dtype=np.int64)
    obj_geom = plant.object_geoms[obj.name]
    body = plant.model.body(obj.name).id
    force6 = np.zeros(6)
    owner = [-1] * plant.model.ngeom  # each geom's finger (index into `fingers`), -1 for none
    for i, name in enumerate(fingers):
        for g in plant.pad_geoms[name]:
            owner[g] = i
    couplings = {}
    for name in fingers:
        S = hand.finger(name).coupling_matrix
        couplings[name] = S @ np.linalg.pinv(S)  # the projection onto q = S theta
    camera, note, frames = None, {}, []
    every = None if frame_period is None else max(1, round(_positive(frame_period, "frame_period") / h))
    if picture or every is not None:
        try:
            distance = max(0.1, 0.05 + 4.0 * max(obj.half_extents))  # the paper's square 0.1 m, a 50 mm ball 0.15 m
            camera = OffscreenCamera(
                plant, lookat=plant.data.xpos[body], distance=distance, azimuth=90.0, elevation=-10.0
            )
        except SmarthandError as exc:
            note = {"render_note": str(exc)}
    start = _time.perf_counter()
    for k in range(m):
        if k == released:
            plant.release(obj.name)
        normal[:, k], friction[:, k], net[k], depth[k] = _finger_forces(plant, obj_geom, owner, nf, force6)
        position[k] = plant.data.xpos[body]
        for i, name in enumerate(fingers):
            qi, dqi = plant.state(name)
            ctrl = laws[name]
            torque = ctrl.command(t[k], qi, dqi, normal[i, k], h)
            if not np.isfinite(torque).all():
                raise SmarthandError(
                    f"the grasp controller of finger {name!r} gave a non-finite torque at t = {t[k]:.4g} s"
                )
            q[i][k], dq[i][k], tau[i][k] = qi, dqi, torque
            phase[i, k] = PHASES.index(ctrl.phase)
            plant.data.ctrl[plant.ctrl[name]] = torque
        if camera is not None and every is not None and k % every == 0:
            frames.append(camera.capture())
        if k == steps:
            break
        plant.step()
        for name in fingers:
            laws[name].advance(h)
    # what needs no step's state, over the whole run at once (the approach references take arrays of times)
    for i, name in enumerate(fingers):
        q_des[i][:] = laws[name].approach.reference(t)[0]
        coupling = np.maximum(coupling, np.abs(q[i] - q[i] @ couplings[name].T).max(axis=1))
    wall = _time.perf_counter() - start
    image = camera.capture() if camera is not None and picture else None
    if camera is not None:
        camera.close()
    return GraspResult(
        fingers=tuple(fingers), controller=controller, t=t, q=tuple(q), dq=tuple(dq), q_des=tuple(q_des),
        tau=tuple(tau), normal_force=normal, friction_force=friction, net_force=net, object_position=position,
        penetration=depth, coupling_error=coupling, phase=phase,
        switches=tuple(tuple(laws[name].switches) for name in fingers), release_time=release_time,
        hold_window=hold_time, grip_force=grip.grip_force, object_mass=obj.mass, gravity=hand.g,
        friction=obj.friction,
        info={"dt": h, "integrator": settings.integrator, "cone": settings.cone, "impratio": settings.impratio,
              "noslip_iterations": settings.noslip_iterations, "margin": settings.margin, "wall_s": wall,
              "real_time_factor": (t[-1] - t[0]) / wall if wall > 0 else float("inf"), "offset": plan.offset,
              "grasp": grasp, "object": obj.shape, **note},
        image=image,
        frames=tuple(frames),
        shares=tuple(part.share for part in plan.fingers),
        object=obj,
    )  # fmt: skip
