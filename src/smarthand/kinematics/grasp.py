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
joint limits; if none does, `plan_grasp` refuses with one line naming the finger that cannot reach.
A cylinder (axis along the hand frame's z) or a sphere is pinched at its centre height only (``s = 0``, where
its surface's normal is along x). Both fingers' normal-force shares are 1: the two grip forces are equal and
opposite.

The other grasp types (``tripod``, ``spherical``, ``cylindrical``; their fingers `grasp_fingers`, or the ones
given) close each finger onto the object's surface, for a shape and pose of the object
given in any orientation (`GraspObject.rpy`):

* the **pad target**: the posture nearest the finger's closed posture at which the pad presses `press` into the
  surface (`smarthand.kinematics.grasp_contacts.surface_posture`); the **contact** is the surface point under
  the pad and the **normal** the surface's inward normal there;
* the **approach**: from the posture nearest the target's at which the pad is `clearance` outside the surface
  (`surface_posture` again), a joint-space cubic to the target (`GraspPlan.straight_approach` is false); a finger
  that could push along less than half of the normal at the target (`reach_direction`: a planar finger
  pushes in its plane) is refused;
* the **normal-force shares**: the most even normal forces that, with at most `friction_margin` of the object's
  friction coefficient, put no net force or moment on the object (`smarthand.kinematics.grasp_forces`); each
  finger's grip set-point is its share of the grip force (the largest finger's);
* where `link_radius` is given, the link check of the pinch, except over the last `_PAD_LENGTH` (6 mm) of the
  distal link, which may touch the object just behind the pad (a distal phalanx closing on a ball meets it along
  its volar side); a finger that cannot touch the object, a link through it, or contacts whose forces cannot
  balance are refused in one line.

The **lateral pinch** (``lateral_pinch``, the key grip: the thumb's pad presses a flat object against the side of
the index) has a *support* finger (the second, default the index), which stays at its closed posture, held by the
approach law (`FingerGrasp.regulated` false): its links (capsules of `link_radius`, 1 mm by default) must touch
the object there, from `press` deep to 0.5 mm away, else the plan is refused; the contact is the middle of the
touching stretch. The thumb closes onto the object as above, starting from the posture nearest (Newton's least
squares) the point straight across the object from that contact, and must meet a face opposite the side
(normals at more than 120 degrees); the balance takes the side's contact as the two ends of the touching stretch
(a capsule lying on a face resists a moment about the other axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.kinematics.grasp_contacts import reach_direction, surface_posture
from smarthand.kinematics.grasp_forces import internal_forces
from smarthand.kinematics.spatial import fingertip_position, hand_link_points
from smarthand.kinematics.spatial_ik import spatial_inverse_kinematics
from smarthand.models.mjcf import GraspObject
from smarthand.models.spatial import Hand

__all__ = ["GRASP_TYPES", "FingerGrasp", "GraspPlan", "grasp_fingers", "plan_grasp"]

#: The grasp types of issue 14.
GRASP_TYPES = ("tip_pinch", "tripod", "lateral_pinch", "cylindrical", "spherical")
#: The least part of the inward normal a finger must be able to push along (`reach_direction`'s length: the
#: cosine of the normal's angle to the fingertip's range of motion, here 60 deg).
_MIN_REACH = 0.5
#: How far behind the fingertip a multi-finger grasp's distal link may touch the object (a fingertip pad's length,
#: our estimate) [m].
_PAD_LENGTH = 6e-3
#: The largest gap between a lateral pinch's object and the side of its support finger [m].
_SIDE_GAP = 5e-4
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
    share : float
        The finger's normal force over the grip force (the largest finger's), in (0, 1]; a support's (a lateral
        pinch's index) is the force it bears, the thumb's.
    regulated : bool
        Whether the finger regulates its grip force in contact (false: a support, holding its posture with the
        approach law, e.g. the index in a lateral pinch).
    reach : float
        The part of the inward normal the fingertip can push along at the target (the length of its
        projection on the fingertip's range of motion, `reach_direction`), in (0, 1]: 1 where the normal lies in
        that range.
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
    share: float = 1.0
    regulated: bool = True
    reach: float = 1.0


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
        The tip pinch's contacts' common offset from the faces' centres along the hand frame's y [m]; 0 for the
        other grasps.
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

    @property
    def straight_approach(self) -> bool:
        """Whether each approach is the straight fingertip segment from `FingerGrasp.pre_contact` to
        `FingerGrasp.target` (the tip pinch), rather than a joint-space cubic from `q_pre` to `q_target`."""
        return self.grasp == "tip_pinch"


def _link_samples(points: NDArray[np.float64], per_link: int) -> NDArray[np.float64]:
    """Points along a chain's links (`hand_link_points`), `per_link` to a link, ends included."""
    s = np.linspace(0.0, 1.0, per_link)[:, None]
    return np.concatenate([a + s * (b - a) for a, b in zip(points[:-1], points[1:])])


def _link_clash(hand: Hand, name: str, q, obj: GraspObject, radius: float, spare: float) -> bool:
    """Whether a link of finger `name` at `q`, as capsules of `radius`, enters `obj`, leaving out the last `spare`
    metres before the fingertip (the pad's own contact)."""
    points = hand_link_points(hand, name, q)
    pts = _link_samples(points, 41)
    keep = np.linalg.norm(pts - points[-1], axis=1) > spare
    return bool(np.any(obj.signed_distance(pts[keep]) < radius))


def _solve(finger, point, initial):
    r = spatial_inverse_kinematics(finger, point, method="newton", initial=initial)
    return (r.q[0] if r.success else None), r


def plan_grasp(
    hand: Hand,
    obj: GraspObject,
    *,
    grasp: str = "tip_pinch",
    fingers: tuple[str, ...] | None = None,
    initial: dict | None = None,
    pad_radius: float = 1.5e-3,
    clearance: float = 3e-3,
    press: float = 1e-3,
    link_radius: float | None = None,
    friction_margin: float = 0.5,
) -> GraspPlan:
    """Plan a grasp of `obj` by `hand` (see the module docstring).

    Parameters
    ----------
    hand : Hand
    obj : GraspObject
        Its pose and size in the hand frame.
    grasp : str
        One of `GRASP_TYPES`.
    fingers : tuple of str, optional
        The grasping fingers; default `grasp_fingers` (a tip pinch's are two).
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
        of the object (its signed distance) at the pre-contact or the target posture, away from the pad, is not used
        (the next height is tried; if none clears, the refusal says so). Default: links are not checked (the
        paper's planar fingers, whose links do not collide).
    friction_margin : float
        The part of the object's friction coefficient the balance of a multi-finger grasp may use, in (0, 1].

    Returns
    -------
    GraspPlan

    Raises
    ------
    SmarthandError
        For an unknown grasp type or finger, or a grasp the fingers cannot reach (one line).
    """
    if fingers is None:
        fingers = grasp_fingers(hand, grasp)
    elif grasp not in GRASP_TYPES:
        raise SmarthandError(f"`grasp` must be one of {list(GRASP_TYPES)}, got {grasp!r}")
    fingers = tuple(fingers)
    pair = grasp in ("tip_pinch", "lateral_pinch")
    if len(set(fingers)) != len(fingers) or len(fingers) < 2 or (pair and len(fingers) != 2):
        what = "two distinct" if pair else "at least two distinct"
        raise SmarthandError(f"`fingers` of a {grasp} must be {what} names, got {fingers!r}")
    for name in fingers:
        if name not in hand.finger_names:
            raise SmarthandError(f"`fingers` must be among {list(hand.finger_names)}, got {name!r}")
    if not 0 < friction_margin <= 1:
        raise SmarthandError(f"`friction_margin` must be in (0, 1], got {friction_margin!r}")
    initial = {} if initial is None else dict(initial)
    guesses = {
        name: np.asarray(initial.get(name, np.zeros(hand.finger(name).n_joints)), dtype=float) for name in fingers
    }
    if grasp == "tip_pinch":
        if any(obj.rpy):
            raise SmarthandError(f"`obj.rpy` of a tip pinch must be zero (faces along the hand's axes), got {obj.rpy}")
        return _plan_pinch(hand, obj, fingers, guesses, pad_radius, clearance, press, link_radius)
    if grasp == "lateral_pinch":
        return _plan_lateral(hand, obj, fingers, guesses, pad_radius, clearance, press, link_radius, friction_margin)
    return _plan_closing(hand, obj, grasp, fingers, guesses, pad_radius, clearance, press, link_radius, friction_margin)


def grasp_fingers(hand: Hand, grasp: str) -> tuple[str, ...]:
    """The fingers a grasp type uses by default.

    A tip pinch: thumb and index; a tripod: thumb, index and middle; a spherical grasp: those and the ring finger
    (the five-finger preset's little finger, 37 mm across the palm in its own plane, cannot reach a ball the others
    hold); a cylindrical grasp: every finger of the hand.

    Parameters
    ----------
    hand : Hand
    grasp : str
        One of `GRASP_TYPES`.

    Returns
    -------
    tuple of str

    Raises
    ------
    SmarthandError
        For an unknown grasp type, or a hand lacking one of the fingers (one line).
    """
    if grasp not in GRASP_TYPES:
        raise SmarthandError(f"`grasp` must be one of {list(GRASP_TYPES)}, got {grasp!r}")
    names = {"tip_pinch": ("thumb", "index"), "lateral_pinch": ("thumb", "index"),
             "tripod": ("thumb", "index", "middle"),
             "spherical": ("thumb", "index", "middle", "ring")}.get(grasp, hand.finger_names)  # fmt: skip
    missing = [n for n in names if n not in hand.finger_names]
    if missing:
        raise SmarthandError(
            f"a {grasp} needs finger(s) {missing}, which hand {hand.name!r} lacks (fingers {list(hand.finger_names)})"
        )
    return tuple(names)


def _frames(hand: Hand, name: str):
    mount = hand.mount(name)
    R, o = mount.rotation, np.asarray(mount.xyz)
    return (lambda p: R @ p + o), (lambda p: R.T @ (np.asarray(p) - o))


def _part(hand, name, contact, normal, pre, target, q_pre, q_target, share=1.0, regulated=True, reach=1.0):
    _, to_base = _frames(hand, name)
    R = hand.mount(name).rotation
    return FingerGrasp(
        finger=name, contact=_frozen(contact), normal=_frozen(normal), pre_contact=_frozen(pre),
        target=_frozen(target), pre_contact_base=_frozen(to_base(pre)), target_base=_frozen(to_base(target)),
        normal_base=_frozen(R.T @ normal), q_pre=_frozen(q_pre), q_target=_frozen(q_target), share=float(share),
        regulated=regulated, reach=float(reach),
    )  # fmt: skip


def _where(obj: GraspObject) -> str:
    return f"the {obj.shape} at {tuple(round(v, 6) for v in obj.position)} m"


def _close_onto(hand, obj, grasp, name, guess, pad_radius, clearance, press, link_radius):
    """One finger closed onto the surface: (name, contact, normal, pre, target, q_pre, q_target, reach)."""
    chain, mount = hand.finger(name), hand.mount(name)
    to_hand, _ = _frames(hand, name)
    q_target = surface_posture(chain, mount, obj, pad_radius - press, guess)
    if q_target is None:
        raise SmarthandError(
            f"the {grasp} of {_where(obj)} is unreachable: finger {name!r} cannot touch the object within its "
            "joint limits"
        )
    target = to_hand(fingertip_position(chain, q_target))
    n = -obj.surface_normal(target)
    reach = float(np.linalg.norm(reach_direction(chain, mount, q_target, n)))
    if reach < _MIN_REACH:
        raise SmarthandError(
            f"the {grasp} of {_where(obj)} is unreachable: finger {name!r} could push along only "
            f"{reach:.2f} of the contact's normal (at least {_MIN_REACH:.2f}: within 60 deg of its range)"
        )
    q_pre = surface_posture(chain, mount, obj, pad_radius + clearance, q_target)
    if q_pre is None:
        raise SmarthandError(
            f"the {grasp} of {_where(obj)} is unreachable: finger {name!r} cannot open to "
            f"{clearance * 1e3:g} mm outside the object"
        )
    pre = to_hand(fingertip_position(chain, q_pre))
    if link_radius is not None and any(  # the distal link may touch the object just behind the pad
        _link_clash(hand, name, q, obj, link_radius, _PAD_LENGTH) for q in (q_pre, q_target)
    ):
        raise SmarthandError(
            f"the {grasp} of {_where(obj)} is unreachable: the links of finger {name!r} would pass through the object"
        )
    return name, target + (pad_radius - press) * n, n, pre, target, q_pre, q_target, reach


def _balance(grasp, obj, points, normals, margin) -> NDArray[np.float64]:
    """The normal-force shares of contacts on `obj` (`internal_forces`), or a one-line refusal naming the grasp."""
    try:
        return internal_forces(points, normals, obj.position, margin * obj.friction).shares
    except SmarthandError as exc:
        raise SmarthandError(f"the {grasp} of {_where(obj)} cannot hold: {exc}") from None


def _plan_closing(hand, obj, grasp, fingers, guesses, pad_radius, clearance, press, link_radius, margin) -> GraspPlan:
    """Close each finger onto the surface; the forces' shares from the balance (module docstring)."""
    found = [
        _close_onto(hand, obj, grasp, name, guesses[name], pad_radius, clearance, press, link_radius)
        for name in fingers
    ]
    shares = _balance(grasp, obj, [f[1] for f in found], [f[2] for f in found], margin)
    parts = tuple(_part(hand, *f[:7], share=share, reach=f[7]) for f, share in zip(found, shares))
    return GraspPlan(grasp, obj, parts, 0.0)


def _plan_lateral(hand, obj, fingers, guesses, pad_radius, clearance, press, link_radius, margin) -> GraspPlan:
    """The thumb's pad closes onto the object, held against the side of the support finger (module docstring)."""
    grasp = "lateral_pinch"
    thumb, support = fingers
    radius = 1e-3 if link_radius is None else link_radius
    q = guesses[support]
    points = hand_link_points(hand, support, q)
    samples = _link_samples(points, 81)
    depth = obj.signed_distance(samples) - radius
    k = int(np.argmin(depth))
    touching = np.flatnonzero(depth <= depth[k] + 1e-4)  # where the side lies along the object: its middle
    k = int(touching[np.argmin(np.abs(touching - touching.mean()))])
    if not -press - 1e-12 <= depth[k] <= _SIDE_GAP:
        raise SmarthandError(
            f"the {grasp} of {_where(obj)} is unreachable: the side of finger {support!r} at its closed posture is "
            f"{depth[k] * 1e3:.2f} mm from the object (it must touch it: from -{press * 1e3:g} to "
            f"{_SIDE_GAP * 1e3:g} mm)"
        )
    n_side = -obj.surface_normal(samples[k])  # into the object, from the side
    contact = samples[k] + (depth[k] + radius) * n_side
    # the thumb starts where its pad would meet the far face straight across from the side's contact
    across = contact + n_side * np.linspace(0.0, 2.0 * max(obj.half_extents), 401)[:, None]
    exit_ = across[int(np.argmax(obj.signed_distance(across) > 0))]
    _, nearest = _solve(hand.finger(thumb), _frames(hand, thumb)[1](exit_ + pad_radius * n_side), guesses[thumb])
    start = nearest.q[0]  # Newton's nearest posture, if the point itself is off the thumb's reach
    found = [_close_onto(hand, obj, grasp, thumb, start, pad_radius, clearance, press, link_radius)]
    if float(found[0][2] @ n_side) > -0.5:
        raise SmarthandError(
            f"the {grasp} of {_where(obj)} is unreachable: finger {thumb!r}'s pad meets a face not opposite the "
            f"side of finger {support!r}"
        )
    found.append((support, contact, n_side, points[-1], points[-1], q, q, 1.0))
    # the side touches along a segment (a capsule on a face): its two ends carry the support's forces
    ends = samples[[touching[0], touching[-1]]] + (depth[[touching[0], touching[-1]]] + radius)[:, None] * n_side
    _balance(grasp, obj, [found[0][1], *ends], [found[0][2], n_side, n_side], margin)
    parts = (_part(hand, *found[0][:7], reach=found[0][7]), _part(hand, *found[1][:7], regulated=False))
    return GraspPlan(grasp, obj, parts, 0.0)


def _plan_pinch(hand, obj, fingers, guesses, pad_radius, clearance, press, link_radius) -> GraspPlan:
    """The tip pinch (module docstring)."""
    grasp = "tip_pinch"
    chains = {name: hand.finger(name) for name in fingers}
    frames = {name: _frames(hand, name) for name in fingers}

    def to_hand(name, p):
        return frames[name][0](p)

    def to_base(name, p):
        return frames[name][1](p)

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
            parts.append(_part(hand, name, contact, n, pre, target, q_pre, q_target))
        if len(parts) == 2:
            order = {name: parts[i] for i, name in enumerate((minus, plus))}
            return GraspPlan(grasp, obj, tuple(order[name] for name in fingers), float(s))
    if not failed:
        worst = max(clashes, key=clashes.get)
        raise SmarthandError(
            f"the {grasp} of {_where(obj)} is unreachable: the "
            f"links of finger {worst!r} would pass through the object at every height its pad reaches"
        )
    worst = max(failed, key=failed.get)
    raise SmarthandError(
        f"the {grasp} of {_where(obj)} is unreachable: finger "
        f"{worst!r} cannot place its pad on the object's face within its joint limits at any height"
    )
