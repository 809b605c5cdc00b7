r"""Hands, objects and their MuJoCo settings as MJCF text (strings only: no file is read or written here).

MuJoCo is the contact plant of `smarthand.simulation.contact`; this module only writes its model, with
`xml.etree.ElementTree` as `smarthand.models.urdf` does, every float written with ``repr`` (MuJoCo reads it back
bit for bit). No MuJoCo import is needed to write a model.

A hand becomes, in MuJoCo's world (z up, gravity :math:`(0, 0, -g)`)::

    worldbody
      palm (fixed body: the hand's orientation R world <- hand, `Hand.rotation`)
        <finger>_base (fixed: the finger's mount)
          <link 1> (hinge joint 1 at the joint placement) ... <link n> (hinge joint n)
      <object> (free joint; its pose given in the hand frame, turned into the world's)

* **Links.** Each moving link is a body whose frame is the joint frame at :math:`q = 0` (``pos`` the joint's
  ``xyz``, ``quat`` its ``rpy``) with a hinge about the joint's axis and an ``<inertial pos mass fullinertia>``:
  the link's mass, centre of mass and full inertia tensor about it, as smarthand stores them
  (``balanceinertia`` and ``inertiafromgeom`` off, so MuJoCo takes them as written). Joints have no armature,
  damping or friction loss. Limits are written (``range``, ``limited``) unless ``limits=False``.
* **Motors.** A ``<motor>`` on every joint, gear 1, ``ctrllimited="false"``: the control is the joint torque
  [N m], unlimited.
* **Couplings** :math:`q = S\theta` (the index's :math:`q_3 = 0.7\,q_2`) become joint ``<equality>``
  constraints ``polycoef="0 s 0 0 0"`` between a coupled joint and its driver (the same driver/multiplier
  structure as URDF's ``<mimic>``, `smarthand.models.urdf`), with `MujocoSettings.coupling_solref` and
  ``coupling_solimp``. MuJoCo's default (``solref="0.02 1"``) is far too soft for these light links: under
  contact :math:`q_3 - 0.7 q_2` reached -0.31 rad with it, -5e-4 rad with ``solref="0.002 1"
  solimp="0.99 0.999 0.001"`` (issue 14, measured with MuJoCo 4.0). ``coupling="actuated"`` leaves them out: every
  joint is then driven by its own motor, as in smarthand's engine, where the coupling lives in the reference.
* **Collision geoms.** A capsule along each link (from its joint to the next joint, or to the fingertip; radius
  `MujocoSettings.link_radius`), a sphere pad at the fingertip (`MujocoSettings.pad_radius`). Finger geoms have
  ``contype="1" conaffinity="0"``, objects ``contype="1" conaffinity="1"``: fingers touch objects, never each
  other (the paper's two fingers share one plane and would overlap), objects touch fingers and each other.
  ``link_collisions=False`` makes only the pads touch (the links' capsules are then visual only).
* **Objects** (`GraspObject`): a free body with a box, cylinder or sphere geom of the object's size, mass and
  friction, and its inertia in closed form (a box :math:`m(b^2 + c^2)/12`, ..., a cylinder
  :math:`m(3r^2 + h^2)/12` and :math:`m r^2/2` about its axis, a sphere :math:`2 m r^2 / 5`).
* **The support** is a ``<weld>`` equality of each object to the world, named ``<object>_support``, holding the
  object at its initial pose (as stiff as the couplings: it sags 0.4 um under a 10 g object); the plant removes
  it by deactivating the equality (``data.eq_active``). A weld
  rather than a table: nothing the fingers could touch, and removal is one flag, at an exact time.
* **Settings** (`MujocoSettings`): the step and integrator (1 ms, RK4), the friction cone (elliptic), ``impratio``
  (10) and ``noslip_iterations`` (20) that stop an object creeping out of a pinch, contact ``margin`` 0 (a margin
  holds the pads millimetres from the object). Each is a documented default with a test, and a scenario option:
  the ``[mujoco]`` table, `Scenario.mujoco`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError
from smarthand.models.scenario import Scenario
from smarthand.models.spatial import Hand, SpatialFinger, rpy_matrix
from smarthand.models.urdf import mimic_joints

__all__ = [
    "CONES",
    "COUPLING_MODES",
    "INTEGRATORS",
    "OBJECT_SHAPES",
    "GraspObject",
    "MujocoSettings",
    "hand_to_mjcf",
    "rotation_quaternion",
    "square_object",
]

#: The shapes a `GraspObject` may have.
OBJECT_SHAPES = ("box", "cylinder", "sphere")
#: MuJoCo integrators a `MujocoSettings` may name (MJCF ``<option integrator>``).
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
#: How a coupling is written: as equality constraints, or left to the joints' own motors.
COUPLING_MODES = ("equality", "actuated")
#: Friction cones MuJoCo offers (MJCF ``<option cone>``).
CONES = ("elliptic", "pyramidal")


def _floats(values: Sequence[float]) -> str:
    return " ".join(repr(float(v)) for v in values)


def _positive(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SmarthandError(f"`{name}` must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise SmarthandError(f"`{name}` must be finite and > 0, got {value!r}")
    return v


def _choice(value, name: str, options: Sequence[str]) -> str:
    if value not in options:
        raise SmarthandError(f"`{name}` must be one of {list(options)}, got {value!r}")
    return value


@dataclass(frozen=True)
class MujocoSettings:
    """MuJoCo options of a contact model: each a documented default (issue 14, measured with MuJoCo 4.0).

    Attributes
    ----------
    timestep : float
        MuJoCo's step [s], default 1 ms. Explicit control loops on link inertias of ~1e-6 kg m^2 go unstable at
        5 ms; 1-2 ms work.
    integrator : {"RK4", "Euler", "implicit", "implicitfast"}
        Default ``"RK4"``: the free-motion agreement with smarthand's RK4 engine needs it.
    cone : {"elliptic", "pyramidal"}
        Friction cone, default elliptic: with the pyramidal cone and ``impratio=1`` objects creep out of a pinch.
    impratio : float
        Ratio of frictional to normal constraint impedance, default 10 (> 0).
    noslip_iterations : int
        Iterations of MuJoCo's no-slip solver, default 20 (>= 0).
    margin : float
        Contact margin of every geom [m], default 0 (>= 0): a margin > 0 holds the pads that far from the object.
    coupling_solref : tuple of float, shape (2,)
        ``solref`` of the coupling equalities (time constant [s], damping ratio), default (0.002, 1).
    coupling_solimp : tuple of float, shape (3,)
        ``solimp`` of the coupling equalities, default (0.99, 0.999, 0.001).
    pad_radius : float
        Radius of the fingertip pad sphere [m], default 1.5 mm.
    link_radius : float
        Radius of the links' capsules [m], default 1 mm.
    friction : float
        Sliding friction coefficient of the finger geoms, default 1. An object's geom has ``priority="1"``, so
        its own friction (`GraspObject.friction`), ``condim`` and ``solref`` govern its contacts with the
        fingers (without it MuJoCo takes the larger of the two coefficients, and an object of friction 0.32 was
        held by the pads' 1.0).
    torsional_friction : float
        Torsional friction of every geom [m] (the torque about the contact normal is at most this times the
        normal force), default 1 mm: a soft pad's contact patch. Pads have ``condim="4"``, so that a pinch
        resists the object's spin about the grip axis: with point contacts (``condim="3"``) a 10 g cube pinched
        1.5 mm below its centre of mass turned over about the axis 1.3 s after its release.
    contact_solref : tuple of float, shape (2,)
        ``solref`` of every geom's contacts (time constant [s], damping ratio), default (0.004, 1): with MuJoCo's
        0.02 s the pads of a 1 N pinch sank 2.3 mm into a 10 g cube; 0.004 s (twice the largest step of 2 ms,
        MuJoCo's lower bound) sinks them about 16 times less.
    """

    timestep: float = 1e-3
    integrator: str = "RK4"
    cone: str = "elliptic"
    impratio: float = 10.0
    noslip_iterations: int = 20
    margin: float = 0.0
    coupling_solref: tuple[float, float] = (0.002, 1.0)
    coupling_solimp: tuple[float, float, float] = (0.99, 0.999, 0.001)
    pad_radius: float = 1.5e-3
    link_radius: float = 1e-3
    friction: float = 1.0
    torsional_friction: float = 1e-3
    contact_solref: tuple[float, float] = (0.004, 1.0)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("timestep", "impratio", "pad_radius", "link_radius", "friction", "torsional_friction"):
            set_(self, name, _positive(getattr(self, name), name))
        _choice(self.integrator, "integrator", INTEGRATORS)
        _choice(self.cone, "cone", CONES)
        if not (isinstance(self.noslip_iterations, int) and self.noslip_iterations >= 0):
            raise SmarthandError(f"`noslip_iterations` must be an int >= 0, got {self.noslip_iterations!r}")
        margin = float(self.margin)
        if not (math.isfinite(margin) and margin >= 0):
            raise SmarthandError(f"`margin` must be finite and >= 0 [m], got {self.margin!r}")
        set_(self, "margin", margin)
        for name, size in (("coupling_solref", 2), ("coupling_solimp", 3), ("contact_solref", 2)):
            values = tuple(float(v) for v in getattr(self, name))
            if len(values) != size or not all(math.isfinite(v) for v in values):
                raise SmarthandError(f"`{name}` must be {size} finite numbers, got {getattr(self, name)!r}")
            set_(self, name, values)


@dataclass(frozen=True)
class GraspObject:
    """A rigid object to grasp: a free body in MuJoCo, held by a removable support (a weld) until released.

    Attributes
    ----------
    shape : {"box", "cylinder", "sphere"}
    size : tuple of float
        A box's full edge lengths (3,) [m] along its own axes; a cylinder's (diameter, height) [m], its axis
        along its own z; a sphere's (diameter,) [m].
    mass : float
        [kg], > 0.
    friction : float
        Sliding friction coefficient, > 0.
    position : tuple of float, shape (3,)
        The centre in the hand frame [m].
    name : str
        The MuJoCo body's name, default ``"object"``.
    rpy : tuple of float, shape (3,)
        The object's axes in the hand frame as URDF's roll-pitch-yaw [rad] (`smarthand.models.spatial.rpy_matrix`);
        default aligned with the hand frame's (e.g. ``(pi/2, 0, 0)`` lays a cylinder's axis along the hand's y).
    """

    shape: str
    size: tuple[float, ...]
    mass: float
    friction: float
    position: tuple[float, float, float]
    name: str = "object"
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        _choice(self.shape, "shape", OBJECT_SHAPES)
        need = {"box": 3, "cylinder": 2, "sphere": 1}[self.shape]
        size = tuple(self.size) if isinstance(self.size, (tuple, list)) else (self.size,)
        if len(size) != need:
            raise SmarthandError(f"`size` of a {self.shape} must have {need} entries [m], got {self.size!r}")
        set_(self, "size", tuple(_positive(v, "size") for v in size))
        set_(self, "mass", _positive(self.mass, "mass"))
        set_(self, "friction", _positive(self.friction, "friction"))
        pos = tuple(float(v) for v in self.position)
        if len(pos) != 3 or not all(math.isfinite(v) for v in pos):
            raise SmarthandError(f"`position` must be 3 finite numbers [m], got {self.position!r}")
        set_(self, "position", pos)
        if not isinstance(self.name, str) or not self.name:
            raise SmarthandError(f"`name` must be a non-empty string, got {self.name!r}")
        try:
            rpy = tuple(float(v) for v in self.rpy)
        except (TypeError, ValueError):
            rpy = ()
        if len(rpy) != 3 or not all(math.isfinite(v) for v in rpy):
            raise SmarthandError(f"`rpy` must be 3 finite angles [rad], got {self.rpy!r}")
        set_(self, "rpy", rpy)

    @property
    def rotation(self) -> NDArray[np.float64]:
        """The rotation hand <- object, ``rpy_matrix(rpy)``, shape (3, 3)."""
        return rpy_matrix(self.rpy)

    def signed_distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """The signed distance of points from the object's surface (negative inside) [m].

        Parameters
        ----------
        points : array_like, shape (..., 3)
            Points in the hand frame [m].

        Returns
        -------
        ndarray, shape (...)
        """
        x = (np.asarray(points, dtype=float) - np.asarray(self.position)) @ self.rotation
        if self.shape == "sphere":
            return np.linalg.norm(x, axis=-1) - 0.5 * self.size[0]
        if self.shape == "cylinder":
            d = np.stack(
                [np.hypot(x[..., 0], x[..., 1]) - 0.5 * self.size[0], np.abs(x[..., 2]) - 0.5 * self.size[1]], -1
            )
        else:
            d = np.abs(x) - np.asarray(self.half_extents)
        return np.linalg.norm(np.maximum(d, 0.0), axis=-1) + np.minimum(d.max(axis=-1), 0.0)

    def surface_normal(self, point: ArrayLike) -> NDArray[np.float64]:
        """The outward unit normal of the surface nearest `point` (the gradient of `signed_distance`).

        Parameters
        ----------
        point : array_like, shape (3,)
            A point outside the object, in the hand frame [m].

        Returns
        -------
        ndarray, shape (3,)
        """
        p = np.asarray(point, dtype=float)
        h = 1e-7  # central differences: the distance is piecewise linear or spherical, exact to ~1e-9
        g = np.array([self.signed_distance(p + h * e) - self.signed_distance(p - h * e) for e in np.eye(3)])
        norm = float(np.linalg.norm(g))
        if not norm > 0:
            raise SmarthandError(f"`point` {p.tolist()} has no nearest surface direction (the object's centre)")
        return g / norm

    @property
    def half_extents(self) -> tuple[float, float, float]:
        """Half the object's extent along its own x, y, z (the hand frame's where ``rpy`` is zero) [m]."""
        if self.shape == "box":
            return tuple(0.5 * s for s in self.size)
        if self.shape == "cylinder":
            r = 0.5 * self.size[0]
            return (r, r, 0.5 * self.size[1])
        r = 0.5 * self.size[0]
        return (r, r, r)

    @property
    def inertia(self) -> tuple[float, float, float]:
        """Principal moments about the centre, along the object's axes [kg m^2] (closed forms)."""
        m = self.mass
        if self.shape == "box":
            a, b, c = self.size
            return (m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12)
        if self.shape == "cylinder":
            r, h = 0.5 * self.size[0], self.size[1]
            side = m * (3 * r * r + h * h) / 12
            return (side, side, 0.5 * m * r * r)
        r = 0.5 * self.size[0]
        return (0.4 * m * r * r,) * 3


def square_object(scenario: Scenario, *, mass: float | None = None, friction: float | None = None) -> GraspObject:
    """The paper's object of figure 4: the scenario's square (``object_side``, ``object_center``) as a cube.

    Parameters
    ----------
    scenario : Scenario
        Its ``object_side`` [m] is the cube's edge, ``object_center`` (x, y) [m] the centre in the fingers'
        plane (z = 0).
    mass : float, optional
        [kg]; default the scenario's ``figures.object_mass`` (10 g).
    friction : float, optional
        Sliding friction coefficient; default the scenario's ``figures.object_friction`` (1).

    Returns
    -------
    GraspObject
    """
    side = float(scenario.object_side)
    x, y = (float(v) for v in scenario.object_center)
    mass = scenario.object_mass if mass is None else mass
    friction = scenario.object_friction if friction is None else friction
    return GraspObject("box", (side, side, side), mass, friction, (x, y, 0.0), name="square")


def rotation_quaternion(R) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method), w >= 0.

    Parameters
    ----------
    R : array_like, shape (3, 3)
        A rotation.

    Returns
    -------
    tuple of float, shape (4,)
    """
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = (0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s)
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = ((R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s)
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = ((R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = ((R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s)
    sign = -1.0 if q[0] < 0 else 1.0
    norm = math.sqrt(sum(v * v for v in q))
    return tuple(sign * v / norm for v in q)


def _rpy_quaternion(rpy: Sequence[float]) -> tuple[float, float, float, float]:
    # R = Rz(y) Ry(p) Rx(r): the product of the three axis quaternions, exact in closed form
    r, p, y = (0.5 * float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return (
        cy * cp * cr + sy * sp * sr,
        cy * cp * sr - sy * sp * cr,
        cy * sp * cr + sy * cp * sr,
        sy * cp * cr - cy * sp * sr,
    )


def _next_point(finger: SpatialFinger, k: int) -> tuple[float, float, float]:
    """Where link k ends, in its frame: the next joint's origin, or the fingertip."""
    return finger.joints[k + 1].xyz if k + 1 < finger.n_joints else finger.tip


_FINGER_RGBA = "0.85 0.7 0.55 1"
_PAD_RGBA = "0.8 0.3 0.3 1"
_OBJECT_RGBA = "0.2 0.45 0.8 1"


def _write_finger(parent: ET.Element, finger: SpatialFinger, settings: MujocoSettings, *, limits: bool,
                  link_collisions: bool) -> None:  # fmt: skip
    body = parent
    margin = repr(settings.margin)
    friction = f"{settings.friction!r} {settings.torsional_friction!r} 0.0001"
    solref = _floats(settings.contact_solref)
    for k, (joint, link) in enumerate(zip(finger.joints, finger.links)):
        body = ET.SubElement(
            body, "body", name=link.name, pos=_floats(joint.xyz), quat=_floats(_rpy_quaternion(joint.rpy))
        )
        (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = link.inertia
        ET.SubElement(
            body, "inertial", pos=_floats(link.com), mass=repr(link.mass),
            fullinertia=_floats((ixx, iyy, izz, ixy, ixz, iyz)),
        )  # fmt: skip
        attrs = {"name": joint.name, "type": "hinge", "pos": "0 0 0", "axis": _floats(joint.axis)}
        if limits:
            attrs |= {"limited": "true", "range": _floats((joint.lower, joint.upper))}
        else:
            attrs |= {"limited": "false"}
        ET.SubElement(body, "joint", attrs)
        end = _next_point(finger, k)
        collide = {"contype": "1", "conaffinity": "0"} if link_collisions else {"contype": "0", "conaffinity": "0"}
        if np.linalg.norm(end) > 0:
            ET.SubElement(
                body, "geom", {"name": f"{link.name}_capsule", "type": "capsule", "fromto": _floats((0, 0, 0, *end)),
                               "size": repr(settings.link_radius), "margin": margin, "friction": friction,
                               "solref": solref, "rgba": _FINGER_RGBA, "group": "1"} | collide,
            )  # fmt: skip
    ET.SubElement(
        body, "geom", name=f"{finger.name}_pad", type="sphere", pos=_floats(finger.tip),
        size=repr(settings.pad_radius), contype="1", conaffinity="0", condim="4", margin=repr(settings.margin),
        friction=friction, solref=solref, rgba=_PAD_RGBA, group="1",
    )  # fmt: skip
    ET.SubElement(body, "site", name=f"{finger.name}_tip", pos=_floats(finger.tip), size="0.0005")


def _write_object(world: ET.Element, obj: GraspObject, hand: Hand, settings: MujocoSettings) -> None:
    R = hand.rotation
    pos = R @ np.asarray(obj.position)
    body = ET.SubElement(
        world, "body", name=obj.name, pos=_floats(pos), quat=_floats(rotation_quaternion(R @ obj.rotation))
    )
    ET.SubElement(body, "freejoint", name=f"{obj.name}_free")
    ET.SubElement(body, "inertial", pos="0 0 0", mass=repr(obj.mass), diaginertia=_floats(obj.inertia))
    if obj.shape == "box":
        size = _floats(obj.half_extents)
    elif obj.shape == "cylinder":
        size = _floats((0.5 * obj.size[0], 0.5 * obj.size[1]))
    else:
        size = repr(0.5 * obj.size[0])
    ET.SubElement(
        body, "geom", name=f"{obj.name}_geom", type=obj.shape, size=size, contype="1", conaffinity="1",
        priority="1", condim="4",
        margin=repr(settings.margin), friction=f"{obj.friction!r} {settings.torsional_friction!r} 0.0001",
        solref=_floats(settings.contact_solref), rgba=_OBJECT_RGBA,
    )  # fmt: skip
    ET.SubElement(body, "site", name=f"{obj.name}_centre", pos="0 0 0", size="0.0005")


def hand_to_mjcf(
    hand: Hand,
    *,
    objects: Sequence[GraspObject] = (),
    settings: MujocoSettings | None = None,
    limits: bool = True,
    coupling: str = "equality",
    link_collisions: bool = True,
) -> str:
    """MJCF text of a hand with motors, contact geoms and objects (see the module docstring).

    Parameters
    ----------
    hand : Hand
    objects : sequence of GraspObject, optional
        Free bodies, each welded to the world (its support) until the plant releases it.
    settings : MujocoSettings, optional
        Default ``MujocoSettings()``.
    limits : bool
        Write the joint limits (default). smarthand's engine has none: its oracle runs use ``False``.
    coupling : {"equality", "actuated"}
        Couplings as joint equality constraints (default), or left out (every joint its own motor).
    link_collisions : bool
        Whether the links' capsules touch objects (default) or only the pads do.

    Returns
    -------
    mjcf : str
        The XML document.
    """
    if not isinstance(hand, Hand):
        raise SmarthandError(f"`hand` must be a Hand, got {type(hand).__name__}")
    settings = MujocoSettings() if settings is None else settings
    if not isinstance(settings, MujocoSettings):
        raise SmarthandError(f"`settings` must be a MujocoSettings or None, got {type(settings).__name__}")
    _choice(coupling, "coupling", COUPLING_MODES)
    objects = tuple(objects)
    for i, obj in enumerate(objects):
        if not isinstance(obj, GraspObject):
            raise SmarthandError(f"`objects[{i}]` must be a GraspObject, got {type(obj).__name__}")
    names = [o.name for o in objects]
    taken = {hand.palm.name} | {lk.name for f in hand.fingers for lk in f.links}
    clash = sorted({s for s in names if names.count(s) > 1} | (set(names) & taken))
    if clash:
        raise SmarthandError(f"`objects` names must be unique and differ from the hand's links; repeated: {clash}")

    root = ET.Element("mujoco", model=hand.name)
    ET.SubElement(root, "compiler", angle="radian", balanceinertia="false", inertiafromgeom="false",
                  fusestatic="false", discardvisual="false")  # fmt: skip
    ET.SubElement(
        root, "option", timestep=repr(settings.timestep), integrator=settings.integrator, cone=settings.cone,
        impratio=repr(settings.impratio), noslip_iterations=str(settings.noslip_iterations),
        gravity=_floats((0.0, 0.0, -hand.g)),
    )  # fmt: skip
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", offwidth="960", offheight="720")
    ET.SubElement(visual, "map", znear="0.001")
    ET.SubElement(visual, "headlight", ambient="0.4 0.4 0.4", diffuse="0.6 0.6 0.6")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 0 1", dir="0 0 -1", directional="true")
    palm = ET.SubElement(
        world, "body", name=hand.palm.name, pos="0 0 0", quat=_floats(rotation_quaternion(hand.rotation))
    )
    for finger, mount in zip(hand.fingers, hand.mounts):
        base = ET.SubElement(palm, "body", name=f"{finger.name}_base", pos=_floats(mount.xyz),
                             quat=_floats(_rpy_quaternion(mount.rpy)))  # fmt: skip
        _write_finger(base, finger, settings, limits=limits, link_collisions=link_collisions)
    for obj in objects:
        _write_object(world, obj, hand, settings)
    equality = ET.Element("equality")
    if coupling == "equality":
        for finger in hand.fingers:
            for joint, mimic in zip(finger.joints, mimic_joints(finger)):
                if mimic is None:
                    continue
                ET.SubElement(
                    equality, "joint", name=f"{joint.name}_coupling", joint1=joint.name, joint2=mimic[0],
                    polycoef=_floats((0.0, mimic[1], 0.0, 0.0, 0.0)), solref=_floats(settings.coupling_solref),
                    solimp=_floats(settings.coupling_solimp),
                )  # fmt: skip
    for obj in objects:
        # body1 the world, body2 the object: with body2 omitted (the world) MuJoCo 4.0 did not hold the pose
        ET.SubElement(
            equality, "weld", name=f"{obj.name}_support", body1="world", body2=obj.name,
            solref=_floats(settings.coupling_solref), solimp=_floats(settings.coupling_solimp),
        )  # fmt: skip
    if len(equality):
        root.append(equality)
    actuator = ET.SubElement(root, "actuator")
    for finger in hand.fingers:
        for joint in finger.joints:
            ET.SubElement(actuator, "motor", name=f"{joint.name}_motor", joint=joint.name, gear="1",
                          ctrllimited="false")  # fmt: skip
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"
