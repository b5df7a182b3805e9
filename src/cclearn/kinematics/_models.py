"""Two real 7-joint arms: the Franka Emika Panda and the KUKA LBR iiwa 14 R820.

Every number below comes from the cited public source and is checked in the tests
(``tests/test_kinematics_oracle.py``) against roboticstoolbox-python's models of the same
arms: forward kinematics and Jacobian at random configurations, and the joint limits.

Franka Emika Panda
    Modified (Craig) DH parameters, flange and joint limits from Franka's Control
    Interface documentation, "Robot and interface specifications" (frankaemika.github.io/
    docs/control_parameters.html, the table "Denavit–Hartenberg parameters" and the
    joint-space limits); the same numbers are the joint origins of franka_description's
    ``panda_arm.xacro`` (as shipped in rtb-data 2.0.0, ``qut_frankie_description``).
    The end effector is the flange frame ``panda_link8``: 0.107 m along the axis of joint
    7 from its frame, **without** the Franka Hand (pass its transform as ``tool``).

KUKA LBR iiwa 14 R820
    Joint origins, axes and position limits of the URDF ``lbr_iiwa_14_r820_macro.xacro`` of
    ROS-Industrial's kuka_experimental (package ``kuka_lbr_iiwa_support``), as shipped in
    rtb-data 2.0.0 (``kuka_description/kuka_lbr_iiwa``): link lengths 0.36, 0.42, 0.40 and
    0.126 m, and ∓0.43624 mm offsets along x at joints 2 and 4, kept here as in the
    source. Joint 4 turns about −y. The base frame is
    ``base_link`` (the robot's foot, joint 1 at its origin); the end effector is the
    media flange frame ``tool0``, 0.126 m along the axis of joint 7 from joint 6, with no
    tool (pass one as ``tool``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._chain import SerialChain
from ._frames import check_transform, transform

__all__ = ["iiwa14", "panda"]

# (a_{i-1}, alpha_{i-1}, d_i, theta_offset_i), Craig's convention, metres and radians
_PANDA_DH = (
    (0.0, 0.0, 0.333, 0.0),
    (0.0, -np.pi / 2, 0.0, 0.0),
    (0.0, np.pi / 2, 0.316, 0.0),
    (0.0825, np.pi / 2, 0.0, 0.0),
    (-0.0825, -np.pi / 2, 0.384, 0.0),
    (0.0, np.pi / 2, 0.0, 0.0),
    (0.088, np.pi / 2, 0.0, 0.0),
)
_PANDA_FLANGE_D = 0.107
_PANDA_UPPER = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
_PANDA_LOWER = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)

# joint origin (xyz; every rpy is 0), axis and symmetric limit of each joint
_IIWA14_JOINTS = (
    ((0.0, 0.0, 0.0), (0, 0, 1), 2.9668),
    ((-0.00043624, 0.0, 0.36), (0, 1, 0), 2.0942),
    ((0.0, 0.0, 0.0), (0, 0, 1), 2.9668),
    ((0.00043624, 0.0, 0.42), (0, -1, 0), 2.0942),
    ((0.0, 0.0, 0.0), (0, 0, 1), 2.9668),
    ((0.0, 0.0, 0.4), (0, 1, 0), 2.0942),
    ((0.0, 0.0, 0.0), (0, 0, 1), 3.0541),
)
_IIWA14_FLANGE = (0.0, 0.0, 0.126)


def _with_tool(flange, tool: ArrayLike | None):
    return flange if tool is None else flange @ check_transform(tool, "tool")


def panda(tool: ArrayLike | None = None) -> SerialChain:
    """The Franka Emika Panda arm (7 joints), end effector at the flange ``panda_link8``.

    Parameters
    ----------
    tool : array-like of shape (4, 4), optional
        A rigid transform from the flange to the tool centre point (e.g. the Franka Hand).

    Returns
    -------
    SerialChain
        Base frame ``panda_link0``; joint limits of the Franka documentation.
    """
    flange = transform(translation=[0.0, 0.0, _PANDA_FLANGE_D])
    return SerialChain.from_dh(
        _PANDA_DH,
        convention="modified",
        lower=_PANDA_LOWER,
        upper=_PANDA_UPPER,
        tool=_with_tool(flange, tool),
        joint_names=[f"panda_joint{i}" for i in range(1, 8)],
        name="Franka Emika Panda",
    )


def iiwa14(tool: ArrayLike | None = None) -> SerialChain:
    """The KUKA LBR iiwa 14 R820 (7 joints), end effector at the flange ``tool0``.

    Parameters
    ----------
    tool : array-like of shape (4, 4), optional
        A rigid transform from the flange to the tool centre point.

    Returns
    -------
    SerialChain
        Base frame ``base_link``; position limits of the kuka_experimental URDF
        (±170°, ±120°, ±170°, ±120°, ±170°, ±120°, ±175°).
    """
    origins = np.stack([transform(translation=xyz) for xyz, _, _ in _IIWA14_JOINTS])
    axes = np.array([axis for _, axis, _ in _IIWA14_JOINTS], dtype=np.float64)
    limits = np.array([limit for _, _, limit in _IIWA14_JOINTS])
    return SerialChain(
        origins,
        axes,
        lower=-limits,
        upper=limits,
        flange=_with_tool(transform(translation=_IIWA14_FLANGE), tool),
        joint_names=[f"joint_a{i}" for i in range(1, 8)],
        name="KUKA LBR iiwa 14 R820",
    )
