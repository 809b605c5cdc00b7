r"""Grasp planning: from a grasp type and an object's pose and size to contacts, fingertip targets and approaches.

A *tip pinch* (``"tip_pinch"``, thumb against index, the paper's case) squeezes the object between two opposite
faces along the hand frame's x axis. The finger whose closed fingertip lies further along -x (the index in the
paper's plane, which closes to (10, 60) mm while the thumb closes to (49.5, 60) mm) takes the object's -x face and
pushes along +x; the other takes the +x face and pushes along -x. For each finger:

* the **contact point** :math:`c` on its face, at a common offset :math:`s` along the hand frame's y from the
  face's centre (both contacts at the same height, so that the grip forces are collinear and the friction forces
  symmetric about the centre: no net moment);
* the **inward normal** :math:`n` (the direction the finger pushes, into the object);
* the **pad target** :math:`c - r\,n + d\,n`: the fingertip pad's centre (radius :math:`r`) touching the face,
  pressed a depth :math:`d` (`press`) into it — the approach's end, inside the object, which the contact
  controller never tracks;
* the **pre-contact point** :math:`c - (r + a)\,n`, a clearance :math:`a` outside the face: the approach is the
  straight segment from there to the pad target, along the normal;
* joint angles at the pre-contact point and at the pad target, by inverse kinematics (Newton from the given
  `initial` postures).

The offset :math:`s` is the one nearest the centre (above it first, where the object hangs from the grip axis),
on a grid of 0.5 mm steps within
:math:`\pm(h_y - r)` of it (:math:`h_y` the half-height), at which both fingers reach both points within their
joint limits; if none does, `plan_grasp` refuses with one line naming the finger that cannot reach. Other grasp
types (tripod, lateral pinch, cylindrical, spherical) are named in `GRASP_TYPES` and refused as not yet planned.
A cylinder (axis along the hand frame's z) or a sphere is pinched at its centre height only (``s = 0``, where
its surface's normal is along x).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.kinematics.spatial import fingertip_position, hand_link_points
from smarthand.kinematics.spatial_ik import spatial_inverse_kinematics
from smarthand.models.mjcf import GraspObject
from smarthand.models.spatial import Hand

__all__ = ["GRASP_TYPES", "PLANNED_GRASPS", "FingerGrasp", "GraspPlan", "plan_grasp"]

#: The grasp types of issue 14.
GRASP_TYPES = ("tip_pinch", "tripod", "lateral_pinch", "cylindrical", "spherical")
#: The grasp types `plan_grasp` can plan today.
PLANNED_GRASPS = ("tip_pinch",)
#: The step of the search over contact heights [m].
_OFFSET_STEP = 5e-4


def _frozen(a) -> NDArray[np.float64]:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class FingerGrasp:
    """One finger's part of a grasp; points in the hand frame [m] unless said otherwise.

    Attributes
    ----------
    finger : str
    contact : ndarray, shape (3,)
        The contact point on the object's surface [m].
    normal : ndarray, shape (3,)
        Unit inward normal: the direction the finger pushes the object.
    pre_contact, target : ndarray, shape (3,)
        The pad centre's approach start (outside the object) and end (pressed in) [m].
    pre_contact_base, target_base : ndarray, shape (3,)
        The same in the finger's base frame [m] (the fingertip points of the inverse kinematics).
    normal_base : ndarray, shape (3,)
        The inward normal in the finger's base frame.
    q_pre, q_target : ndarray, shape (n,)
        Joint angles placing the fingertip at `pre_contact` and at `target` [rad].
    """

    finger: str
    contact: NDArray[np.float64]
    normal: NDArray[np.float64]
    pre_contact: NDArray[np.float64]
    target: NDArray[np.float64]
    pre_contact_base: NDArray[np.float64]
    target_base: NDArray[np.float64]
    normal_base: NDArray[np.float64]
    q_pre: NDArray[np.float64]
    q_target: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class GraspPlan:
    """A planned grasp.

    Attributes
    ----------
    grasp : str
        The grasp type.
    object : GraspObject
    fingers : tuple of FingerGrasp
    offset : float
        The contacts' common offset from the faces' centres along the hand frame's y [m].
    """

    grasp: str
    object: GraspObject
    fingers: tuple[FingerGrasp, ...]
    offset: float

    def finger(self, name: str) -> FingerGrasp:
        """The part of finger `name`.

        Parameters
        ----------
        name : str
            A finger of the plan.

        Returns
        -------
        FingerGrasp
        """
        for f in self.fingers:
            if f.finger == name:
                return f
        raise SmarthandError(f"`name` must be one of {[f.finger for f in self.fingers]}, got {name!r}")


def _box_distance(points: NDArray[np.float64], centre: NDArray[np.float64], half) -> NDArray[np.float64]:
    """Distance of each point (m, 3) from an axis-aligned box (0 inside)."""
    outside = np.maximum(np.abs(points - centre) - np.asarray(half), 0.0)
    return np.linalg.norm(outside, axis=-1)


def _link_clash(hand: Hand, name: str, q, obj: GraspObject, radius: float, spare: float) -> bool:
    """Whether a link of finger `name` at `q`, as capsules of `radius`, enters `obj`'s bounding box, leaving out
    the last `spare` metres before the fingertip (the pad's own contact)."""
    points = hand_link_points(hand, name, q)
    samples = []
    for a, b in zip(points[:-1], points[1:]):
        s = np.linspace(0.0, 1.0, 41)[:, None]
        samples.append(a + s * (b - a))
    pts = np.concatenate(samples)
    keep = np.linalg.norm(pts - points[-1], axis=1) > spare
    return bool(np.any(_box_distance(pts[keep], np.asarray(obj.position), obj.half_extents) < radius))


def _solve(finger, point, initial):
    r = spatial_inverse_kinematics(finger, point, method="newton", initial=initial)
    return (r.q[0] if r.success else None), r


def plan_grasp(
    hand: Hand,
    obj: GraspObject,
    *,
    grasp: str = "tip_pinch",
    fingers: tuple[str, str] = ("thumb", "index"),
    initial: dict | None = None,
    pad_radius: float = 1.5e-3,
    clearance: float = 3e-3,
    press: float = 1e-3,
    link_radius: float | None = None,
) -> GraspPlan:
    """Plan a grasp of `obj` by `hand` (see the module docstring).

    Parameters
    ----------
    hand : Hand
    obj : GraspObject
        Its pose and size in the hand frame.
    grasp : str
        One of `PLANNED_GRASPS` (of `GRASP_TYPES`).
    fingers : tuple of str, shape (2,)
        The pinching fingers (default thumb and index).
    initial : dict of str to array_like, optional
        Per finger, the joint angles [rad] Newton starts from (they choose the IK branch, e.g. the thumb's
        elbow-up one); default the closed postures given, else zero.
    pad_radius : float
        The fingertip pad's radius [m] (`MujocoSettings.pad_radius`).
    clearance : float
        The pre-contact distance of the pad from the face [m].
    press : float
        The depth of the approach's end inside the face [m].
    link_radius : float, optional
        If given, the links' capsule radius [m]: a plan whose links (sampled every 1/40 of a link) come within it
        of the object's bounding box at the pre-contact or the target posture, away from the pad, is not used
        (the next height is tried; if none clears, the refusal says so). Default: links are not checked (the
        paper's planar fingers, whose links do not collide).

    Returns
    -------
    GraspPlan

    Raises
    ------
    SmarthandError
        For an unknown grasp type or finger, or a grasp the fingers cannot reach (one line).
    """
    if grasp not in GRASP_TYPES:
        raise SmarthandError(f"`grasp` must be one of {list(GRASP_TYPES)}, got {grasp!r}")
    if grasp not in PLANNED_GRASPS:
        raise SmarthandError(f"`grasp` {grasp!r} is not planned yet; planned grasps: {list(PLANNED_GRASPS)}")
    if len(fingers) != 2:
        raise SmarthandError(f"`fingers` of a {grasp} must be two names, got {fingers!r}")
    for name in fingers:
        if name not in hand.finger_names:
            raise SmarthandError(f"`fingers` must be among {list(hand.finger_names)}, got {name!r}")
    initial = {} if initial is None else dict(initial)
    chains = {name: hand.finger(name) for name in fingers}
    mounts = {name: hand.mounts[hand.finger_names.index(name)] for name in fingers}
    guesses = {name: np.asarray(initial.get(name, np.zeros(chains[name].n_joints)), dtype=float) for name in fingers}

    def to_hand(name, p):
        return mounts[name].rotation @ p + np.asarray(mounts[name].xyz)

    def to_base(name, p):
        return mounts[name].rotation.T @ (np.asarray(p) - np.asarray(mounts[name].xyz))

    # the finger closing further along -x takes the -x face
    closed_x = {name: to_hand(name, fingertip_position(chains[name], guesses[name]))[0] for name in fingers}
    minus, plus = sorted(fingers, key=lambda name: closed_x[name])
    centre = np.asarray(obj.position)
    hx, hy, _ = obj.half_extents
    span = max(hy - pad_radius, 0.0)
    offsets = [0.0]
    for k in range(1, int(span / _OFFSET_STEP) + 1 if obj.shape == "box" else 1):
        offsets += [k * _OFFSET_STEP, -k * _OFFSET_STEP]  # above the centre first: the object hangs
    failed: dict[str, int] = {}
    clashes: dict[str, int] = {}
    for s in offsets:
        parts = []
        for name, sign in ((minus, -1.0), (plus, 1.0)):
            n = np.array([-sign, 0.0, 0.0])
            contact = centre + np.array([sign * hx, s, 0.0])
            pre = contact - (pad_radius + clearance) * n
            target = contact - (pad_radius - press) * n
            q_pre, _ = _solve(chains[name], to_base(name, pre), guesses[name])
            q_target, _ = _solve(chains[name], to_base(name, target), guesses[name] if q_pre is None else q_pre)
            if q_pre is None or q_target is None:
                failed[name] = failed.get(name, 0) + 1
                break
            spare = pad_radius + (link_radius or 0.0)  # the pad and the capsule end inside it
            if link_radius is not None and any(
                _link_clash(hand, name, q, obj, link_radius, spare) for q in (q_pre, q_target)
            ):
                clashes[name] = clashes.get(name, 0) + 1
                break
            R = mounts[name].rotation
            parts.append(FingerGrasp(
                finger=name, contact=_frozen(contact), normal=_frozen(n), pre_contact=_frozen(pre),
                target=_frozen(target), pre_contact_base=_frozen(to_base(name, pre)),
                target_base=_frozen(to_base(name, target)), normal_base=_frozen(R.T @ n), q_pre=_frozen(q_pre),
                q_target=_frozen(q_target),
            ))  # fmt: skip
        if len(parts) == 2:
            order = {name: parts[i] for i, name in enumerate((minus, plus))}
            return GraspPlan(grasp, obj, tuple(order[name] for name in fingers), float(s))
    if not failed:
        worst = max(clashes, key=clashes.get)
        raise SmarthandError(
            f"the {grasp} of the {obj.shape} at {tuple(round(v, 6) for v in obj.position)} m is unreachable: the "
            f"links of finger {worst!r} would pass through the object at every height its pad reaches"
        )
    worst = max(failed, key=failed.get)
    raise SmarthandError(
        f"the {grasp} of the {obj.shape} at {tuple(round(v, 6) for v in obj.position)} m is unreachable: finger "
        f"{worst!r} cannot place its pad on the object's face within its joint limits at any height"
    )
