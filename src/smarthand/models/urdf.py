r"""Hands and spatial fingers as URDF text, and back (strings only: no file is read or written here).

Writing (`hand_to_urdf`, `finger_to_urdf`) builds the XML with `xml.etree.ElementTree`, every float written with
``repr`` so that it reads back bit for bit. A hand becomes::

    palm --<finger>_mount (fixed: the mount pose)--> <finger>_base
         --joint 1 (revolute)--> link 1 -- ... --joint n (revolute)--> link n
         --<finger>_tip_joint (fixed: the tip point)--> <finger>_tip

for every finger; a lone finger (`finger_to_urdf`) starts at its ``<finger>_base`` link. A moving link has an
``<inertial>`` whose origin is its centre of mass (``rpy`` zero) with the full inertia tensor; each revolute joint
has its ``<origin xyz rpy>``, ``<axis>`` and ``<limit lower upper effort velocity>`` (`URDF_EFFORT`,
`URDF_VELOCITY`: placeholders URDF requires, not part of the model, not read back).

The coupling :math:`q = S\theta` becomes URDF ``<mimic>`` joints: each column of :math:`S` needs a *driver*, a row
whose only nonzero entry is 1 in that column (the joint whose angle *is* the coordinate), the drivers in column
order; every other row must hold a single nonzero entry :math:`s` and becomes ``<mimic joint="driver"
multiplier="s" offset="0"/>``. The paper's index finger, ``((1, 0), (0, 1), (0, 0.7))``, writes joint 3 as a mimic
of joint 2 with multiplier 0.7. Any other coupling is refused.

Reading (`hand_from_urdf`, `finger_from_urdf`) parses with ROS's URDF parser for Python, ``urdf_parser_py``
(PyPI ``urdf-parser-py``, an optional dependency: ``pip install 'smarthand[urdf]'``), which keeps ``xyz`` and
``rpy`` as the numbers written (parsers that store a pose as a matrix cannot give them back exactly). Each finger
is the chain from the palm link to a leaf: at most one fixed joint (the mount), one or more revolute joints
(``continuous`` ones only with explicit limits), at most one fixed joint to the fingertip link, whose origin is the
tip point. The finger's name is the fingertip link's without a trailing ``_tip`` (the leaf link's name if the
chain ends at a revolute joint, with the tip at that link's origin). Anything else is refused with one line
naming the joint or link: prismatic, floating or planar joints, a fixed joint between revolute ones, a link with
two parents or a closed loop, a branch below the palm, a moving link without ``<inertial>``, a fingertip link
with one, a mimic with an offset or of a joint outside the finger. An inertial of a finger's fixed base link is
fixed to the palm and ignored.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np

from smarthand._validation import SmarthandError
from smarthand.models.spatial import (
    STANDARD_GRAVITY,
    Hand,
    Mount,
    Palm,
    SpatialFinger,
    SpatialJoint,
    SpatialLink,
    rpy_matrix,
)

__all__ = [
    "URDF_EFFORT",
    "URDF_VELOCITY",
    "finger_from_urdf",
    "finger_to_urdf",
    "hand_from_urdf",
    "hand_to_urdf",
    "mimic_joints",
]

#: The ``effort`` written in every ``<limit>`` [N m]: URDF requires one; smarthand's models carry none.
URDF_EFFORT = 10.0
#: The ``velocity`` written in every ``<limit>`` [rad/s]: URDF requires one; smarthand's models carry none.
URDF_VELOCITY = 10.0


# --- writing -----------------------------------------------------------------------------------------------


def _floats(values: Sequence[float]) -> str:
    return " ".join(repr(float(v)) for v in values)


def _origin(parent: ET.Element, xyz: Sequence[float], rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=_floats(xyz), rpy=_floats(rpy))


def _inertial(parent: ET.Element, mass: float, com: Sequence[float], inertia) -> None:
    el = ET.SubElement(parent, "inertial")
    _origin(el, com)
    ET.SubElement(el, "mass", value=repr(float(mass)))
    (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = inertia
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    ET.SubElement(el, "inertia", {k: repr(float(v)) for k, v in zip(names, (ixx, ixy, ixz, iyy, iyz, izz))})


def _fixed(robot: ET.Element, name: str, parent: str, child: str, xyz, rpy=(0.0, 0.0, 0.0)) -> None:
    el = ET.SubElement(robot, "joint", name=name, type="fixed")
    ET.SubElement(el, "parent", link=parent)
    ET.SubElement(el, "child", link=child)
    _origin(el, xyz, rpy)


def mimic_joints(finger: SpatialFinger) -> list[tuple[str, float] | None]:
    """The coupling q = S theta as mimic relations (URDF's ``<mimic>``, MuJoCo's joint equalities).

    Parameters
    ----------
    finger : SpatialFinger

    Returns
    -------
    list
        For each joint, ``None`` (a driver: its angle is an independent coordinate) or ``(driver, multiplier)``,
        the joint following ``multiplier`` times the driver's angle.

    Raises
    ------
    SmarthandError
        If the coupling is not of that form (one line saying why).
    """
    S = finger.coupling_matrix
    n, k = S.shape
    drivers: list[int] = []
    for j in range(k):
        rows = [i for i in range(n) if S[i, j] == 1.0 and np.count_nonzero(S[i]) == 1]
        if not rows:
            raise SmarthandError(
                f"coupling of finger {finger.name!r} cannot be written as URDF mimic joints: column {j} has no row "
                "whose only nonzero entry is 1 (the joint driven by that coordinate)"
            )
        drivers.append(rows[0])
    if drivers != sorted(drivers):
        raise SmarthandError(
            f"coupling of finger {finger.name!r} cannot be written as URDF mimic joints: the driving joints "
            f"{[finger.joints[d].name for d in drivers]} must come in the order of the columns"
        )
    out: list[tuple[str, float] | None] = []
    for i in range(n):
        if i in drivers:
            out.append(None)
            continue
        nz = np.flatnonzero(S[i])
        if len(nz) != 1:
            raise SmarthandError(
                f"coupling of finger {finger.name!r} cannot be written as URDF mimic joints: joint "
                f"{finger.joints[i].name!r} depends on {len(nz)} coordinates (a mimic follows exactly one joint)"
            )
        out.append((finger.joints[drivers[nz[0]]].name, float(S[i, nz[0]])))
    return out


def _generated_names(finger: SpatialFinger, *, mounted: bool) -> tuple[str, str, str, str]:
    names = (f"{finger.name}_base", f"{finger.name}_tip", f"{finger.name}_mount", f"{finger.name}_tip_joint")
    taken = {lk.name for lk in finger.links} | {j.name for j in finger.joints}
    checked = names if mounted else (names[0], names[1], names[3])
    clash = [s for s in checked if s in taken]
    if clash:
        raise SmarthandError(
            f"finger {finger.name!r} has a link or joint named {clash[0]!r}, a name the URDF writer gives to the "
            "finger's base, tip or their fixed joints; rename it"
        )
    return names


def _write_chain(robot: ET.Element, finger: SpatialFinger, base: str) -> None:
    _, tip_link, _, tip_joint = _generated_names(finger, mounted=False)
    mimics = mimic_joints(finger)
    parent = base
    for joint, link, mimic in zip(finger.joints, finger.links, mimics):
        el = ET.SubElement(robot, "joint", name=joint.name, type="revolute")
        ET.SubElement(el, "parent", link=parent)
        ET.SubElement(el, "child", link=link.name)
        _origin(el, joint.xyz, joint.rpy)
        ET.SubElement(el, "axis", xyz=_floats(joint.axis))
        limit = {"lower": repr(joint.lower), "upper": repr(joint.upper)}
        ET.SubElement(el, "limit", limit | {"effort": repr(URDF_EFFORT), "velocity": repr(URDF_VELOCITY)})
        if mimic is not None:
            ET.SubElement(el, "mimic", joint=mimic[0], multiplier=repr(mimic[1]), offset="0")
        body = ET.SubElement(robot, "link", name=link.name)
        _inertial(body, link.mass, link.com, link.inertia)
        parent = link.name
    _fixed(robot, tip_joint, parent, tip_link, finger.tip)
    ET.SubElement(robot, "link", name=tip_link)


def _text(robot: ET.Element) -> str:
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def finger_to_urdf(finger: SpatialFinger) -> str:
    """URDF text of one finger, rooted at its base link ``<finger>_base`` (see the module docstring).

    Parameters
    ----------
    finger : SpatialFinger

    Returns
    -------
    urdf : str
        The XML document.
    """
    base, *_ = _generated_names(finger, mounted=False)
    robot = ET.Element("robot", name=finger.name)
    ET.SubElement(robot, "link", name=base)
    _write_chain(robot, finger, base)
    return _text(robot)


def hand_to_urdf(hand: Hand) -> str:
    """URDF text of a hand: the palm, each finger on a fixed mount joint (see the module docstring).

    The hand's orientation and gravity are not part of URDF; pass them again to `hand_from_urdf`.

    Parameters
    ----------
    hand : Hand

    Returns
    -------
    urdf : str
        The XML document.
    """
    robot = ET.Element("robot", name=hand.name)
    palm = ET.SubElement(robot, "link", name=hand.palm.name)
    if hand.palm.mass is not None:
        _inertial(palm, hand.palm.mass, hand.palm.com, hand.palm.inertia)
    generated = {hand.palm.name} | {lk.name for f in hand.fingers for lk in f.links}
    generated |= {j.name for f in hand.fingers for j in f.joints}
    for finger, mount in zip(hand.fingers, hand.mounts):
        base, tip, mount_joint, tip_joint = _generated_names(finger, mounted=True)
        clash = sorted({base, tip, mount_joint, tip_joint} & generated)
        if clash:
            raise SmarthandError(
                f"hand {hand.name!r} already uses the name {clash[0]!r} that the URDF writer gives to finger "
                f"{finger.name!r}'s base, tip or their fixed joints; rename it"
            )
        generated |= {base, tip, mount_joint, tip_joint}
        _fixed(robot, mount_joint, hand.palm.name, base, mount.xyz, mount.rpy)
        ET.SubElement(robot, "link", name=base)
        _write_chain(robot, finger, base)
    return _text(robot)


# --- reading -----------------------------------------------------------------------------------------------


def _parse(text: str):
    try:
        from urdf_parser_py.urdf import URDF
    except ImportError:
        raise SmarthandError(
            "reading URDF needs the optional parser urdf-parser-py: pip install 'smarthand[urdf]'"
        ) from None
    if not isinstance(text, str):
        raise SmarthandError(f"`text` must be the URDF document as a str, got {type(text).__name__}")
    try:
        return URDF.from_xml_string(text)
    except Exception as exc:  # the parser raises its own ParseError, lxml's, or ValueError on bad numbers
        raise SmarthandError(f"`text` is not a valid URDF: {' '.join(str(exc).split())}") from None


def _pose(origin) -> tuple[tuple[float, ...], tuple[float, ...]]:
    if origin is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    xyz = (0.0, 0.0, 0.0) if origin.xyz is None else tuple(float(v) for v in origin.xyz)
    rpy = (0.0, 0.0, 0.0) if origin.rpy is None else tuple(float(v) for v in origin.rpy)
    return xyz, rpy


def _body(inertial) -> tuple[float, tuple[float, ...], np.ndarray]:
    """Mass, centre of mass and inertia about it, in the link frame, of a parsed ``<inertial>``."""
    com, rpy = _pose(inertial.origin)
    i = inertial.inertia  # the parser requires <mass> and <inertia> with all six entries
    inertia = np.array([[i.ixx, i.ixy, i.ixz], [i.ixy, i.iyy, i.iyz], [i.ixz, i.iyz, i.izz]], dtype=float)
    if any(rpy):  # an inertial frame turned from the link's: the tensor in the link's axes
        R = rpy_matrix(rpy)
        inertia = R @ inertia @ R.T
    return float(inertial.mass), com, inertia


def _chains(robot, palm_link: str) -> list[list]:
    links = {lk.name: lk for lk in robot.links}
    if palm_link not in links:
        raise SmarthandError(f"`palm_link` {palm_link!r} is not a link of the URDF; its links are {sorted(links)}")
    parents: dict[str, object] = {}
    children: dict[str, list] = {}
    for joint in robot.joints:
        for role in ("parent", "child"):
            if getattr(joint, role) not in links:
                raise SmarthandError(
                    f"joint {joint.name!r} names {role} link {getattr(joint, role)!r}, which the URDF does not have"
                )
        if joint.child in parents:
            raise SmarthandError(
                f"link {joint.child!r} is the child of joints {parents[joint.child].name!r} and {joint.name!r}: "
                "closed loops are not supported"
            )
        parents[joint.child] = joint
        children.setdefault(joint.parent, []).append(joint)
    chains, seen = [], {palm_link}
    for first in children.get(palm_link, []):
        chain, joint = [], first
        while True:
            if joint.child in seen:
                raise SmarthandError(f"joint {joint.name!r} closes a loop back to link {joint.child!r}")
            seen.add(joint.child)
            chain.append(joint)
            below = children.get(joint.child, [])
            if not below:
                break
            if len(below) > 1:
                raise SmarthandError(
                    f"link {joint.child!r} branches into joints {[j.name for j in below]}: a finger must be a chain "
                    "from the palm to a leaf"
                )
            joint = below[0]
        chains.append(chain)
    if not chains:
        raise SmarthandError(f"`palm_link` {palm_link!r} has no child joint: the URDF holds no finger below it")
    return chains


def _finger(chain: list, links: dict) -> tuple[SpatialFinger, Mount]:
    for joint in chain:
        if joint.type not in ("revolute", "continuous", "fixed"):
            raise SmarthandError(
                f"joint {joint.name!r} is {joint.type}: only revolute joints (and fixed mounts and tips) are supported"
            )
    kinds = ["fixed" if j.type == "fixed" else "revolute" for j in chain]
    mount_joint = chain[0] if kinds[0] == "fixed" else None
    tip_joint = chain[-1] if kinds[-1] == "fixed" and len(chain) > 1 else None
    moving = chain[(mount_joint is not None) : len(chain) - (tip_joint is not None)]
    for joint in moving:
        if joint.type == "fixed":
            raise SmarthandError(
                f"joint {joint.name!r} is fixed between other joints of a finger: only a fixed mount (first) and a "
                "fixed tip (last) are supported"
            )
    if not moving:
        raise SmarthandError(f"the chain through joint {chain[0].name!r} has no revolute joint: it is not a finger")
    joints, bodies, names = [], [], [j.name for j in moving]
    for joint in moving:
        limit = joint.limit
        if limit is None or limit.lower is None or limit.upper is None:
            raise SmarthandError(f"joint {joint.name!r} has no <limit lower upper>: joint limits are required")
        if joint.type == "continuous" and limit.lower == limit.upper == 0.0:  # the parser's defaults
            raise SmarthandError(
                f"joint {joint.name!r} is continuous without limits: give it <limit lower upper> (joint limits are "
                "required)"
            )
        xyz, rpy = _pose(joint.origin)
        axis = (1.0, 0.0, 0.0) if joint.axis is None else tuple(float(v) for v in joint.axis)
        try:
            joints.append(SpatialJoint(joint.name, axis, float(limit.lower), float(limit.upper), xyz=xyz, rpy=rpy))
        except SmarthandError as exc:
            raise SmarthandError(f"joint {joint.name!r}: {exc}") from None
        link = links[joint.child]
        if link.inertial is None:
            raise SmarthandError(f"link {link.name!r}, moved by joint {joint.name!r}, has no <inertial>")
        try:
            mass, com, inertia = _body(link.inertial)
            bodies.append(SpatialLink(link.name, mass, com, inertia))
        except (SmarthandError, TypeError) as exc:
            raise SmarthandError(f"link {link.name!r}: invalid <inertial>: {exc}") from None
    coupling = None
    mimics = [j.mimic for j in moving]
    if any(m is not None for m in mimics):
        drivers = [j.name for j, m in zip(moving, mimics) if m is None]
        S = np.zeros((len(moving), len(drivers)))
        for i, (joint, mimic) in enumerate(zip(moving, mimics)):
            if mimic is None:
                S[i, drivers.index(joint.name)] = 1.0
                continue
            if mimic.offset not in (None, 0.0):
                raise SmarthandError(
                    f"joint {joint.name!r} mimics with offset {mimic.offset}: only linear couplings (offset 0) are "
                    "supported"
                )
            if mimic.joint not in drivers:
                why = "a mimic joint" if mimic.joint in names else "not a joint of the same finger"
                raise SmarthandError(f"joint {joint.name!r} mimics {mimic.joint!r}, which is {why}")
            S[i, drivers.index(mimic.joint)] = 1.0 if mimic.multiplier is None else float(mimic.multiplier)
        coupling = tuple(tuple(float(v) for v in row) for row in S)
    if tip_joint is not None:
        tip_link = links[tip_joint.child]
        if tip_link.inertial is not None:
            raise SmarthandError(
                f"link {tip_link.name!r}: an <inertial> on the fixed fingertip link is not supported (put the mass "
                "in the last moving link)"
            )
        tip, _ = _pose(tip_joint.origin)
        leaf = tip_link.name
    else:
        tip, leaf = (0.0, 0.0, 0.0), moving[-1].child
    name = leaf[: -len("_tip")] if leaf.endswith("_tip") and len(leaf) > len("_tip") else leaf
    mount = Mount(*_pose(mount_joint.origin)) if mount_joint is not None else Mount()
    return SpatialFinger(name, tuple(joints), tuple(bodies), tip, coupling), mount


def hand_from_urdf(text: str, palm_link: str, *, orientation="paper", g: float = STANDARD_GRAVITY) -> Hand:
    """The hand of a URDF document: each finger the chain from `palm_link` to a leaf (see the module docstring).

    Parameters
    ----------
    text : str
        The URDF document.
    palm_link : str
        The name of the palm's link.
    orientation : str or array_like, optional
        The hand's orientation in the world, as for `Hand` (URDF has none). Default ``"paper"``.
    g : float, optional
        Gravitational acceleration [m/s^2].

    Returns
    -------
    Hand

    Raises
    ------
    SmarthandError
        If the parser is not installed, the text is not URDF, or it holds what a hand cannot (one line naming the
        joint or link).
    """
    robot = _parse(text)
    links = {lk.name: lk for lk in robot.links}
    fingers, mounts = [], []
    for chain in _chains(robot, palm_link):
        finger, mount = _finger(chain, links)
        fingers.append(finger)
        mounts.append(mount)
    palm = links[palm_link]
    if palm.inertial is None:
        body = Palm(palm_link)
    else:
        try:
            body = Palm(palm_link, *_body(palm.inertial))
        except (SmarthandError, TypeError) as exc:
            raise SmarthandError(f"link {palm_link!r}: invalid <inertial>: {exc}") from None
    return Hand(robot.name, tuple(fingers), tuple(mounts), body, orientation, g)


def finger_from_urdf(text: str, base_link: str) -> SpatialFinger:
    """The one finger of a URDF document rooted at `base_link` (as `finger_to_urdf` writes it).

    Parameters
    ----------
    text : str
        The URDF document.
    base_link : str
        The link the finger's chain starts from (its base frame).

    Returns
    -------
    SpatialFinger
    """
    hand = hand_from_urdf(text, base_link)
    if len(hand.fingers) != 1 or hand.mounts[0] != Mount():
        raise SmarthandError(
            f"`base_link` {base_link!r} must carry exactly one finger, on no mount joint; it carries "
            f"{list(hand.finger_names)}"
        )
    return hand.fingers[0]
