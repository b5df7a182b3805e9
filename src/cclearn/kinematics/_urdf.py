"""Read the serial chain between two links of a URDF file.

The file is parsed by `yourdfpy <https://github.com/clemense/yourdfpy>`_ (the optional
extra ``cclearn[urdf]``); this module only walks its joints from the tip link back to the
base link. A URDF joint places its child frame at ``origin`` (xyz, then roll-pitch-yaw
about the parent's fixed axes) in the parent frame and, for a revolute or continuous joint,
turns the child about ``axis`` (in the child = joint frame) by q. Fixed joints are folded
into the next joint's origin (or into the flange after the last joint); prismatic,
floating, planar and mimic joints are not supported.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["UrdfChain", "read_urdf_chain"]

_MOVING = ("revolute", "continuous")


@dataclass
class UrdfChain:
    """The pieces of a :class:`~cclearn.kinematics.SerialChain` read from a URDF file."""

    origins: NDArray[np.float64]
    axes: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    flange: NDArray[np.float64]
    joint_names: tuple[str, ...]
    name: str


def _load(path: str | os.PathLike):
    try:
        import yourdfpy
    except ImportError as exc:  # an optional dependency
        raise ImportError(
            "reading URDF files needs yourdfpy: pip install 'cclearn[urdf]'."
        ) from exc
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"URDF file not found: {path!r}.")
    return yourdfpy.URDF.load(
        path,
        build_scene_graph=False,
        build_collision_scene_graph=False,
        load_meshes=False,
        load_collision_meshes=False,
    )


def _path_of_joints(robot, base_link: str, tip_link: str) -> list:
    links = {link.name for link in robot.links}
    for role, link in (("base_link", base_link), ("tip_link", tip_link)):
        if link not in links:
            shown = ", ".join(sorted(links))
            raise ValueError(f"{role} {link!r} is not a link of the URDF; its links: {shown}.")
    by_child = {joint.child: joint for joint in robot.joints}
    path, link = [], tip_link
    while link != base_link:
        if link not in by_child:
            raise ValueError(
                f"tip_link {tip_link!r} does not descend from base_link {base_link!r} "
                f"(reached the root {link!r} going up from the tip)."
            )
        joint = by_child[link]
        path.append(joint)
        link = joint.parent
    return path[::-1]


def _unit_axis(joint) -> NDArray[np.float64]:
    axis = np.array([1.0, 0.0, 0.0] if joint.axis is None else joint.axis, dtype=np.float64)
    norm = np.linalg.norm(axis)
    if axis.shape != (3,) or not np.isfinite(norm) or norm == 0:
        raise ValueError(f"joint {joint.name!r} has an invalid axis {joint.axis!r}.")
    return axis / norm


def read_urdf_chain(path: str | os.PathLike, base_link: str, tip_link: str) -> UrdfChain:
    """Joint origins, axes and limits of the chain from ``base_link`` to ``tip_link``.

    Parameters
    ----------
    path : str or path-like
        A URDF file (meshes are not read).
    base_link, tip_link : str
        Link names; the chain's base frame is ``base_link``, its end effector ``tip_link``.

    Returns
    -------
    UrdfChain

    Raises
    ------
    ValueError
        If the file is missing, a link is not in it, the tip does not descend from the
        base, a joint on the way is of an unsupported type or mimics another, or the chain
        has no revolute or continuous joint.
    """
    robot = _load(path).robot
    origins, axes, lower, upper, names = [], [], [], [], []
    pending = np.eye(4)  # fixed transforms since the last moving joint
    for joint in _path_of_joints(robot, base_link, tip_link):
        origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
        if joint.type == "fixed":
            pending = pending @ origin
            continue
        if joint.type not in _MOVING:
            raise ValueError(
                f"joint {joint.name!r} is {joint.type!r}; only revolute, continuous and fixed "
                "joints are supported."
            )
        if joint.mimic is not None:
            raise ValueError(f"joint {joint.name!r} mimics another joint; not supported.")
        origins.append(pending @ origin)
        pending = np.eye(4)
        axes.append(_unit_axis(joint))
        limit = joint.limit
        bounded = joint.type == "revolute" and limit is not None
        low = limit.lower if bounded and limit.lower is not None else -np.inf
        high = limit.upper if bounded and limit.upper is not None else np.inf
        lower.append(float(low))
        upper.append(float(high))
        names.append(joint.name)
    if not origins:
        raise ValueError(
            f"the chain from {base_link!r} to {tip_link!r} has no revolute or continuous joint."
        )
    return UrdfChain(
        origins=np.stack(origins),
        axes=np.stack(axes),
        lower=np.array(lower),
        upper=np.array(upper),
        flange=pending,
        joint_names=tuple(names),
        name=str(robot.name),
    )
