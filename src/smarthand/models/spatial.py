r"""Spatial fingers and hands: serial chains of revolute joints in 3D, mounted on a palm (constant data).

A `SpatialFinger` is a chain in its own *base frame*. Joint ``k`` sits at a fixed placement in the frame of
link ``k-1`` (link 0 is the base frame): a translation ``xyz`` and a rotation given by URDF's ``rpy``,
:math:`R = R_z(y) R_y(p) R_x(r)` (fixed axes x, y, z, in that order). Link ``k``'s frame is the joint frame
turned by :math:`q_k` about the unit ``axis`` (given in the joint frame), so that

.. math:: T_k = T_{k-1}\, (R(\mathrm{rpy}_k), \mathrm{xyz}_k)\, \mathrm{Rot}(a_k, q_k), \qquad T_0 = 1,

as in URDF, where a child link's frame is its parent joint's frame. Each link carries a mass, a centre of
mass and a 3x3 inertia about that centre, all in the link's frame. The fingertip is a point of the last link.

A `Hand` is a palm carrying named fingers, each at a mount pose (``xyz``, ``rpy``) of its base frame in the
*hand frame*, and an orientation of the hand in the world (world z up, gravity
:math:`-g\,\hat z_\mathrm{world}`). The hand frame is fixed to the palm:

* x runs distally, from the wrist along the middle finger's metacarpal;
* z is the palm's normal, pointing out of the palm (volar side);
* y = z x x completes a right-handed frame (toward the little finger of a right hand).

Named orientations (`ORIENTATIONS`, each the rotation world <- hand):

``"palm_down"``  palm facing the floor, fingers horizontal: gravity :math:`(0, 0, +g)` in the hand frame;
``"palm_up"``    palm facing the ceiling, fingers horizontal: gravity :math:`(0, 0, -g)`;
``"palm_sideways"``  handshake posture, thumb up (little finger down), fingers horizontal: :math:`(0, +g, 0)`;
``"paper"``      the planar paper's convention: gravity :math:`(0, -g, 0)`, along -y of every finger plane
                 mounted with the identity (the default).

A finger's gravity in its base frame is :math:`g_b = R_\mathrm{mount}^T g_\mathrm{hand}` (`Hand.finger_gravity`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand import _limits
from smarthand._validation import SmarthandError
from smarthand.models.finger import CoupledJoints, Finger, _vector, checked_coupling

__all__ = [
    "ORIENTATIONS",
    "PLANAR_AXIAL_FRACTION",
    "STANDARD_GRAVITY",
    "Hand",
    "Mount",
    "Palm",
    "SpatialFinger",
    "SpatialJoint",
    "SpatialLink",
    "rpy_matrix",
    "spatial_from_planar",
]

#: Gravitational acceleration used when none is given [m/s^2] (hands and `smarthand.dynamics`).
STANDARD_GRAVITY = 9.81

#: The planar finger as a spatial chain: the moment of inertia about the link's own axis (x) is this fraction
#: of the in-plane one, :math:`I_{xx} = 0.1\,I_{zz}`, and :math:`I_{yy} = I_{zz}` (a slender link). Neither
#: enters planar motion; both make the inertia positive definite and satisfy the triangle inequality.
PLANAR_AXIAL_FRACTION = 0.1

#: Relative tolerance of the inertia checks (symmetry, triangle inequality) and of a rotation's orthonormality.
_TOL = 1e-12

#: Named orientations of the hand, as rotations world <- hand (columns: the hand's axes in the world).
ORIENTATIONS: dict[str, tuple[tuple[float, ...], ...]] = {
    "palm_down": ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0)),
    "palm_up": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "palm_sideways": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0)),
    "paper": ((1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
}


def rpy_matrix(rpy: ArrayLike) -> NDArray[np.float64]:
    r"""Rotation of URDF's roll-pitch-yaw, :math:`R = R_z(y)\,R_y(p)\,R_x(r)` (fixed axes x, then y, then z).

    Parameters
    ----------
    rpy : array_like, shape (3,)
        Roll, pitch and yaw [rad].

    Returns
    -------
    R : ndarray, shape (3, 3)
        The rotation, mapping coordinates in the rotated frame to the parent frame.
    """
    r, p, y = (float(v) for v in np.asarray(rpy, dtype=float).reshape(3))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _name(value, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise SmarthandError(f"`{what}` must be a non-empty string, got {value!r}")
    return value


def _matrix3(values, name: str) -> NDArray[np.float64]:
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise SmarthandError(f"`{name}` must be a 3x3 matrix of numbers, got {values!r}") from None
    if arr.shape != (3, 3):
        raise SmarthandError(f"`{name}` must have shape (3, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SmarthandError(f"`{name}` must be finite, got {arr.tolist()}")
    return arr


def _rows(arr: NDArray[np.float64]) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in arr)


@dataclass(frozen=True)
class SpatialJoint:
    """A revolute joint: its placement in the parent link's frame, its axis and its limits.

    Attributes
    ----------
    name : str
        The joint's name (unique in a hand: it names the URDF joint).
    axis : tuple of float, shape (3,)
        Rotation axis in the joint frame; normalised on input (a zero vector is refused).
    lower, upper : float
        Joint limits [rad], ``lower < upper``.
    xyz : tuple of float, shape (3,)
        Origin of the joint frame in the parent link's frame [m]. Default: the parent's origin.
    rpy : tuple of float, shape (3,)
        Orientation of the joint frame relative to the parent link's frame, URDF's roll-pitch-yaw
        (`rpy_matrix`) [rad]. Default: aligned.
    """

    name: str
    axis: tuple[float, float, float]
    lower: float
    upper: float
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        _name(self.name, "name")
        axis = _vector(self.axis, f"joints[{self.name}].axis", 3)
        norm = math.sqrt(sum(a * a for a in axis))
        if norm == 0.0:
            raise SmarthandError(f"`axis` of joint {self.name!r} must be a nonzero vector, got {axis}")
        # an axis already unit to rounding is kept bit for bit: normalising is idempotent, a re-read joint equal
        set_(self, "axis", axis if abs(norm - 1.0) <= 1e-12 else tuple(a / norm for a in axis))
        set_(self, "xyz", _vector(self.xyz, f"joints[{self.name}].xyz", 3))
        set_(self, "rpy", _vector(self.rpy, f"joints[{self.name}].rpy", 3))
        lo, hi = _vector((self.lower, self.upper), f"joints[{self.name}].limits", 2)
        if not lo < hi:
            raise SmarthandError(f"limits of joint {self.name!r} must have lower < upper, got ({lo}, {hi}) rad")
        set_(self, "lower", lo)
        set_(self, "upper", hi)

    @property
    def rotation(self) -> NDArray[np.float64]:
        """The placement's rotation parent <- joint, ``rpy_matrix(rpy)``, shape (3, 3)."""
        return rpy_matrix(self.rpy)


@dataclass(frozen=True)
class SpatialLink:
    """A rigid link: mass, centre of mass and inertia, in the link's frame (the frame of its joint).

    Attributes
    ----------
    name : str
        The link's name (unique in a hand: it names the URDF link).
    mass : float
        Mass [kg], > 0.
    com : tuple of float, shape (3,)
        Centre of mass in the link frame [m].
    inertia : tuple of tuple of float, shape (3, 3)
        Inertia tensor about the centre of mass, axes of the link frame [kg m^2]: symmetric, positive
        definite, and its principal moments satisfy the triangle inequality (each at most the sum of the others).
    """

    name: str
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        _name(self.name, "name")
        (mass,) = _vector((self.mass,), f"links[{self.name}].mass", 1)
        if not mass > 0:
            raise SmarthandError(f"`mass` of link {self.name!r} must be > 0 [kg], got {mass}")
        set_(self, "mass", mass)
        set_(self, "com", _vector(self.com, f"links[{self.name}].com", 3))
        inertia = _matrix3(self.inertia, f"links[{self.name}].inertia")
        scale = float(np.abs(inertia).max())
        asym = float(np.abs(inertia - inertia.T).max())
        if asym > _TOL * scale:
            raise SmarthandError(
                f"`inertia` of link {self.name!r} must be symmetric; max |I - I.T| is {asym:.3g} kg m^2"
            )
        inertia = 0.5 * (inertia + inertia.T) if asym else inertia
        moments = np.linalg.eigvalsh(inertia)
        if not moments[0] > 0:
            raise SmarthandError(
                f"`inertia` of link {self.name!r} must be positive definite; its smallest principal moment is "
                f"{moments[0]:.3g} kg m^2"
            )
        excess = moments[2] - moments[0] - moments[1]
        if excess > _TOL * scale:
            raise SmarthandError(
                f"`inertia` of link {self.name!r} must satisfy the triangle inequality; its largest principal "
                f"moment {moments[2]:.3g} exceeds the sum of the others {moments[0] + moments[1]:.3g} kg m^2"
            )
        set_(self, "inertia", _rows(inertia))

    @property
    def inertia_matrix(self) -> NDArray[np.float64]:
        """The inertia about the centre of mass, shape (3, 3) [kg m^2]."""
        return np.array(self.inertia)


@dataclass(frozen=True)
class SpatialFinger(CoupledJoints):
    r"""A finger as a spatial serial chain of ``n`` revolute joints, in its base frame.

    Joint ``k`` moves link ``k`` (`SpatialJoint`, `SpatialLink`); see the module docstring for the frames.

    Attributes
    ----------
    name : str
        A label, e.g. ``"index"`` (unique in a hand).
    joints : tuple of SpatialJoint, shape (n,)
        ``1 <= n <= 5`` (`smarthand._limits.MAX_LINKS`), names unique.
    links : tuple of SpatialLink, shape (n,)
        One per joint, names unique.
    tip : tuple of float, shape (3,)
        The fingertip point in the last link's frame [m].
    coupling : tuple of tuple of float, shape (n, k), optional
        Linear coupling :math:`q = S\,\theta` as for `Finger` (full column rank); default the identity.
    """

    name: str
    joints: tuple[SpatialJoint, ...]
    links: tuple[SpatialLink, ...]
    tip: tuple[float, float, float]
    coupling: tuple[tuple[float, ...], ...] | None = field(default=None)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        _name(self.name, "name")
        for attr, kind in (("joints", SpatialJoint), ("links", SpatialLink)):
            values = getattr(self, attr)
            if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
                raise SmarthandError(f"`{attr}` must be a sequence of {kind.__name__}, got {values!r}")
            if len(values) > _limits.MAX_LINKS:
                raise SmarthandError(
                    f"`{attr}` must have at most {_limits.MAX_LINKS} entries (the limit MAX_LINKS), got {len(values)}"
                )
            values = tuple(values)
            for i, v in enumerate(values):
                if not isinstance(v, kind):
                    raise SmarthandError(f"`{attr}[{i}]` must be a {kind.__name__}, got {type(v).__name__}")
            names = [v.name for v in values]
            repeated = sorted({s for s in names if names.count(s) > 1})
            if repeated:
                raise SmarthandError(f"`{attr}` names must be unique in finger {self.name!r}; repeated: {repeated}")
            set_(self, attr, values)
        n = len(self.joints)
        if n < 1:
            raise SmarthandError("`joints` must have at least one joint, got 0")
        if len(self.links) != n:
            raise SmarthandError(f"`links` must have {n} entries (one per joint), got {len(self.links)}")
        set_(self, "tip", _vector(self.tip, "tip", 3))
        set_(self, "coupling", checked_coupling(self.coupling, n))

    @classmethod
    def from_planar(cls, finger: Finger) -> SpatialFinger:
        """The planar `finger` as a spatial chain (`spatial_from_planar`).

        Parameters
        ----------
        finger : Finger

        Returns
        -------
        SpatialFinger
        """
        return spatial_from_planar(finger)

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return len(self.joints)

    @property
    def limits_array(self) -> NDArray[np.float64]:
        """Joint limits as an array, shape (n, 2) [rad]."""
        return np.array([(j.lower, j.upper) for j in self.joints])

    @property
    def reach(self) -> float:
        r"""An upper bound on the fingertip's distance from the first joint's origin (the knuckle) [m].

        :math:`\sum_{k \ge 2} \lVert x_k \rVert + \lVert t \rVert`, the joint offsets after the first and
        the tip point; for a planar finger (`from_planar`) it is ``Finger.reach``, the sum of the lengths.
        """
        return float(sum(np.linalg.norm(j.xyz) for j in self.joints[1:]) + np.linalg.norm(self.tip))


def spatial_from_planar(finger: Finger) -> SpatialFinger:
    r"""The planar `finger` as the exact special case of a spatial chain.

    Joint ``k`` turns about z; joint 1 sits at the finger's ``base`` in the z = 0 plane, joint ``k > 1`` at
    :math:`(L_{k-1}, 0, 0)` of link ``k-1``; link ``k`` has its centre of mass at :math:`(c_k, 0, 0)` and the
    inertia :math:`\mathrm{diag}(0.1\,I_k, I_k, I_k)` (`PLANAR_AXIAL_FRACTION`); the tip is :math:`(L_n, 0, 0)`.
    With gravity :math:`(0, -g, 0)` in the base frame its dynamics are the planar finger's. Joints are named
    ``<finger>_joint<k>``, links ``<finger>_link<k>``; limits and coupling are copied.

    Parameters
    ----------
    finger : Finger

    Returns
    -------
    SpatialFinger
    """
    n = finger.n_joints
    joints, links = [], []
    for k in range(n):
        xyz = (finger.base[0], finger.base[1], 0.0) if k == 0 else (finger.lengths[k - 1], 0.0, 0.0)
        lo, hi = finger.joint_limits[k]
        joints.append(SpatialJoint(f"{finger.name}_joint{k + 1}", (0.0, 0.0, 1.0), lo, hi, xyz=xyz))
        izz = finger.inertias[k]
        inertia = ((PLANAR_AXIAL_FRACTION * izz, 0.0, 0.0), (0.0, izz, 0.0), (0.0, 0.0, izz))
        links.append(SpatialLink(f"{finger.name}_link{k + 1}", finger.masses[k], (finger.com[k], 0.0, 0.0), inertia))
    return SpatialFinger(finger.name, tuple(joints), tuple(links), (finger.lengths[-1], 0.0, 0.0), finger.coupling)


@dataclass(frozen=True)
class Mount:
    """The pose of a finger's base frame in the hand (palm) frame.

    Attributes
    ----------
    xyz : tuple of float, shape (3,)
        Origin of the base frame in the hand frame [m].
    rpy : tuple of float, shape (3,)
        Orientation hand <- base as URDF's roll-pitch-yaw (`rpy_matrix`) [rad].
    """

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "xyz", _vector(self.xyz, "mount.xyz", 3))
        object.__setattr__(self, "rpy", _vector(self.rpy, "mount.rpy", 3))

    @property
    def rotation(self) -> NDArray[np.float64]:
        """The rotation hand <- base, shape (3, 3)."""
        return rpy_matrix(self.rpy)


@dataclass(frozen=True)
class Palm:
    """The palm: a name and, optionally, its inertial (which no finger's dynamics uses: the palm is fixed).

    Attributes
    ----------
    name : str
        The palm's link name.
    mass : float or None
        Mass [kg], > 0, or ``None`` (left out, with `inertia`).
    com : tuple of float, shape (3,)
        Centre of mass in the hand frame [m].
    inertia : tuple of tuple of float, shape (3, 3), or None
        Inertia about the centre of mass [kg m^2], valid as for `SpatialLink`; given with `mass` or not at all.
    """

    name: str = "palm"
    mass: float | None = None
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[tuple[float, float, float], ...] | None = None

    def __post_init__(self) -> None:
        _name(self.name, "palm.name")
        if (self.mass is None) != (self.inertia is None):
            raise SmarthandError(
                f"`palm.mass` and `palm.inertia` must be given together or both left out, got mass {self.mass!r}"
            )
        object.__setattr__(self, "com", _vector(self.com, "palm.com", 3))
        if self.mass is not None:
            body = SpatialLink(self.name, self.mass, self.com, self.inertia)  # the same checks as a link's
            object.__setattr__(self, "mass", body.mass)
            object.__setattr__(self, "inertia", body.inertia)


def _orientation(value) -> tuple[tuple[float, ...], ...]:
    if isinstance(value, str):
        if value not in ORIENTATIONS:
            raise SmarthandError(f"`orientation` must be one of {sorted(ORIENTATIONS)}, got {value!r}")
        return ORIENTATIONS[value]
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise SmarthandError(f"`orientation` must be a name, an rpy triple or a 3x3 rotation, got {value!r}") from None
    if arr.shape == (3,):
        if not np.all(np.isfinite(arr)):
            raise SmarthandError(f"`orientation` must be finite, got {arr.tolist()}")
        arr = rpy_matrix(arr)
    if arr.shape != (3, 3) or not np.all(np.isfinite(arr)):
        raise SmarthandError(f"`orientation` must be a name, an rpy triple (3,) or a rotation (3, 3), got {arr.shape}")
    err = float(np.abs(arr.T @ arr - np.eye(3)).max())
    if err > 1e-9 or np.linalg.det(arr) < 0:
        raise SmarthandError(
            f"`orientation` must be a rotation (orthonormal, det +1); max |R^T R - 1| is {err:.3g}, "
            f"det {np.linalg.det(arr):.3g}"
        )
    return _rows(arr)


@dataclass(frozen=True)
class Hand:
    r"""A palm with named fingers mounted on it, oriented in the world (see the module docstring for frames).

    Attributes
    ----------
    name : str
        The hand's name (the URDF robot's).
    fingers : tuple of SpatialFinger
        At least one; finger, joint and link names unique across the hand and distinct from the palm's.
    mounts : tuple of Mount
        One per finger, in the same order: the pose of each finger's base frame in the hand frame.
    palm : Palm
        Default: a massless palm named ``"palm"``.
    orientation : str, array_like of shape (3,) or (3, 3)
        The hand's orientation world <- hand: a name of `ORIENTATIONS`, an rpy triple [rad] or a rotation
        matrix; stored as the rotation. Default ``"paper"``.
    g : float
        Gravitational acceleration [m/s^2], >= 0, along world -z.
    """

    name: str
    fingers: tuple[SpatialFinger, ...]
    mounts: tuple[Mount, ...]
    palm: Palm = field(default_factory=Palm)
    orientation: tuple[tuple[float, ...], ...] | str = "paper"
    g: float = STANDARD_GRAVITY

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        _name(self.name, "name")
        fingers, mounts = tuple(self.fingers), tuple(self.mounts)
        if not fingers:
            raise SmarthandError("`fingers` must hold at least one SpatialFinger, got none")
        for i, f in enumerate(fingers):
            if not isinstance(f, SpatialFinger):
                raise SmarthandError(f"`fingers[{i}]` must be a SpatialFinger, got {type(f).__name__}")
        if len(mounts) != len(fingers):
            raise SmarthandError(f"`mounts` must have {len(fingers)} entries (one per finger), got {len(mounts)}")
        for i, m in enumerate(mounts):
            if not isinstance(m, Mount):
                raise SmarthandError(f"`mounts[{i}]` must be a Mount, got {type(m).__name__}")
        if not isinstance(self.palm, Palm):
            raise SmarthandError(f"`palm` must be a Palm, got {type(self.palm).__name__}")
        for what, names in (
            ("finger", [f.name for f in fingers]),
            ("joint", [j.name for f in fingers for j in f.joints]),
            ("link", [self.palm.name] + [lk.name for f in fingers for lk in f.links]),
        ):
            repeated = sorted({s for s in names if names.count(s) > 1})
            if repeated:
                raise SmarthandError(f"{what} names must be unique in hand {self.name!r}; repeated: {repeated}")
        set_(self, "fingers", fingers)
        set_(self, "mounts", mounts)
        set_(self, "orientation", _orientation(self.orientation))
        (g,) = _vector((self.g,), "g", 1)
        if g < 0:
            raise SmarthandError(f"`g` must be >= 0 [m/s^2], got {g}")
        set_(self, "g", g)

    @property
    def finger_names(self) -> tuple[str, ...]:
        """The fingers' names, in order."""
        return tuple(f.name for f in self.fingers)

    @property
    def rotation(self) -> NDArray[np.float64]:
        """The orientation world <- hand, shape (3, 3)."""
        return np.array(self.orientation)

    @property
    def gravity(self) -> NDArray[np.float64]:
        r"""Gravity in the hand frame, :math:`R^T (0, 0, -g)`, shape (3,) [m/s^2]."""
        return self.rotation.T @ np.array([0.0, 0.0, -self.g])

    def _index(self, name: str) -> int:
        names = self.finger_names
        if name not in names:
            raise SmarthandError(f"hand {self.name!r} has no finger {name!r}; its fingers are {list(names)}")
        return names.index(name)

    def finger(self, name: str) -> SpatialFinger:
        """The finger called `name`.

        Parameters
        ----------
        name : str

        Returns
        -------
        SpatialFinger
        """
        return self.fingers[self._index(name)]

    def mount(self, name: str) -> Mount:
        """The mount pose of the finger called `name`.

        Parameters
        ----------
        name : str

        Returns
        -------
        Mount
        """
        return self.mounts[self._index(name)]

    def finger_gravity(self, name: str) -> NDArray[np.float64]:
        r"""Gravity in the base frame of finger `name`, :math:`R_\mathrm{mount}^T g_\mathrm{hand}`.

        Parameters
        ----------
        name : str

        Returns
        -------
        gravity : ndarray, shape (3,)
            [m/s^2], the ``gravity`` argument of `smarthand.dynamics.spatial`'s functions for that finger.
        """
        return self.mount(name).rotation.T @ self.gravity

    def finger_down(self, name: str) -> NDArray[np.float64]:
        r"""The unit vector of gravity in the base frame of finger `name`, :math:`R_\mathrm{mount}^T R^T (0, 0, -1)`.

        Parameters
        ----------
        name : str

        Returns
        -------
        down : ndarray, shape (3,)
            Whatever `g` is (0 included).
        """
        return self.mount(name).rotation.T @ (self.rotation.T @ np.array([0.0, 0.0, -1.0]))
