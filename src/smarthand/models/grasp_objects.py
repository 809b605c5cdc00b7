"""The default objects of each hand preset's multi-finger grasps (``data/grasp_objects.toml``).

A tip pinch takes the scenario's square (`smarthand.simulation.contact.grasp.default_grasp_object`); a tripod,
lateral pinch, cylindrical or spherical grasp takes the object its hand preset names for it here: shape, size,
mass, friction and pose, chosen so that the hand can close on it (the data file says how they were found).
"""

from __future__ import annotations

import tomllib
from functools import cache
from importlib import resources

from smarthand._validation import SmarthandError
from smarthand.models.mjcf import GraspObject

__all__ = ["grasp_object", "grasp_objects"]

_KEYS = {"name", "shape", "size", "mass", "friction", "position", "rpy"}


@cache
def grasp_objects() -> dict[str, dict[str, GraspObject]]:
    """Every hand preset's default grasp objects, ``{hand: {grasp: GraspObject}}``.

    Returns
    -------
    dict
    """
    text = resources.files("smarthand.models").joinpath("data/grasp_objects.toml").read_text(encoding="utf-8")
    data = tomllib.loads(text)
    data.pop("schema_version", None)
    out: dict[str, dict[str, GraspObject]] = {}
    for hand, grasps in data.items():
        out[hand] = {}
        for grasp, spec in grasps.items():
            unknown = set(spec) - _KEYS
            if unknown:
                raise SmarthandError(f"grasp_objects.toml [{hand}.{grasp}] has unknown keys {sorted(unknown)}")
            out[hand][grasp] = GraspObject(
                spec["shape"], tuple(spec["size"]), spec["mass"], spec["friction"], tuple(spec["position"]),
                name=spec.get("name", spec["shape"]), rpy=tuple(spec.get("rpy", (0.0, 0.0, 0.0))),
            )  # fmt: skip
    return out


def grasp_object(hand: str, grasp: str) -> GraspObject:
    """The default object of grasp type `grasp` for the hand preset named `hand`.

    Parameters
    ----------
    hand : str
        A hand preset's name (`smarthand.models.spatial.Hand.name`).
    grasp : str
        A grasp type other than the tip pinch.

    Returns
    -------
    GraspObject

    Raises
    ------
    SmarthandError
        Where the preset names no object for the grasp (one line).
    """
    known = grasp_objects().get(hand, {})
    if grasp not in known:
        raise SmarthandError(
            f"hand {hand!r} has no default object for a {grasp} (it has for {sorted(known) or 'no grasp'}): "
            "pass one to simulate_grasp (obj=GraspObject(...): shape, size, pose)"
        )
    return known[grasp]
