"""SerialChain.from_urdf on a small URDF written here: fixed joints folded in, continuous
joints unbounded, branches ignored, and a clear ValueError for what is not supported."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn.kinematics import SerialChain
from cclearn.kinematics._frames import rpy_transform

yourdfpy = pytest.importorskip("yourdfpy", reason="from_urdf needs yourdfpy (cclearn[urdf])")

# origin xyz and rpy of each joint of the test robot
ORIGINS = {
    "mount": ((0.1, 0.0, 0.2), (0.0, 0.0, 0.5)),
    "j1": ((0.0, 0.0, 0.3), (0.1, 0.2, 0.3)),
    "j2": ((0.2, 0.0, 0.0), (-0.4, 0.0, 0.7)),
    "bracket": ((0.0, 0.1, 0.0), (0.0, 1.2, 0.0)),
    "j3": ((0.0, 0.0, 0.25), (0.3, -0.6, 0.9)),
    "flange": ((0.0, 0.0, 0.05), (0.0, 0.0, 0.0)),
}

URDF = """<?xml version="1.0"?>
<robot name="toy">
  <link name="world"/><link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/>
  <link name="l4"/><link name="tip"/><link name="side"/><link name="slider"/><link name="copy"/>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="base"/>{mount}
  </joint>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>{j1}<axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="continuous">
    <parent link="l1"/><child link="l2"/>{j2}<axis xyz="0 2 2"/>
  </joint>
  <joint name="bracket" type="fixed">
    <parent link="l2"/><child link="l3"/>{bracket}
  </joint>
  <joint name="j3" type="revolute">
    <parent link="l3"/><child link="l4"/>{j3}<axis xyz="1 0 0"/>
    <limit lower="-2.0" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="l4"/><child link="tip"/>{flange}
  </joint>
  <joint name="side_joint" type="revolute">
    <parent link="l1"/><child link="side"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="l2"/><child link="slider"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.1" effort="1" velocity="1"/>
  </joint>
  <joint name="mimic_joint" type="revolute">
    <parent link="l1"/><child link="copy"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="j1"/>
  </joint>
</robot>
"""


def _origin_tag(xyz, rpy):
    return f'<origin xyz="{" ".join(map(str, xyz))}" rpy="{" ".join(map(str, rpy))}"/>'


@pytest.fixture
def urdf_path(tmp_path):
    path = tmp_path / "toy.urdf"
    path.write_text(URDF.format(**{k: _origin_tag(*v) for k, v in ORIGINS.items()}))
    return path


def _transform(name):
    return rpy_transform(*ORIGINS[name])


def _expected_chain(base_in_world: bool) -> SerialChain:
    first = _transform("j1")
    if base_in_world:
        first = _transform("mount") @ first
    return SerialChain(
        np.stack([first, _transform("j2"), _transform("bracket") @ _transform("j3")]),
        [[0, 0, 1], [0, 1, 1], [1, 0, 0]],
        lower=[-1.0, -np.inf, -2.0],
        upper=[1.5, np.inf, 0.5],
        flange=_transform("flange"),
    )


@pytest.mark.parametrize("base", ["base", "world"])
def test_urdf_chain_is_the_chain_of_its_joints(urdf_path, base):
    chain = SerialChain.from_urdf(urdf_path, base, "tip")
    expected = _expected_chain(base_in_world=base == "world")
    assert chain.name == "toy"
    assert chain.joint_names == ("j1", "j2", "j3")
    # yourdfpy's matrices from rpy against ours: the fixed-axis x-y-z convention of URDF
    assert_allclose(chain.origins, expected.origins, rtol=0, atol=1e-15)
    assert_allclose(chain.axes, expected.axes, rtol=0, atol=1e-15)
    assert_allclose(chain.flange, expected.flange, rtol=0, atol=1e-15)
    assert_allclose(chain.lower, expected.lower)
    assert_allclose(chain.upper, expected.upper)
    q = np.random.default_rng(0).uniform(-2, 2, (25, 3))
    assert_allclose(chain.jacobian(q), expected.jacobian(q), rtol=0, atol=1e-14)


def test_a_tip_link_ending_in_a_moving_joint_has_no_flange(urdf_path):
    chain = SerialChain.from_urdf(urdf_path, "base", "l2")
    assert chain.n_joints == 2
    assert_allclose(chain.flange, np.eye(4), atol=0)


def test_urdf_tool_is_applied_after_the_tip(urdf_path):
    tool = rpy_transform([0.0, 0.0, 0.1], [0.0, 0.0, 1.0])
    plain = SerialChain.from_urdf(urdf_path, "base", "tip")
    tooled = SerialChain.from_urdf(urdf_path, "base", "tip", tool=tool)
    q = np.random.default_rng(1).uniform(-1, 1, (5, 3))
    assert_allclose(tooled.forward_kinematics(q), plain.forward_kinematics(q) @ tool, atol=1e-15)


def test_rpy_is_roll_then_pitch_then_yaw_about_fixed_axes():
    # roll π/2 about x leaves x alone and turns y into z; yaw π/2 about z then turns x into y
    R = rpy_transform([0, 0, 0], [np.pi / 2, 0.0, np.pi / 2])[:3, :3]
    assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    assert_allclose(R @ [0, 1, 0], [0, 0, 1], atol=1e-15)


@pytest.mark.parametrize(
    ("base", "tip", "message"),
    [
        ("base", "slider", "'slide' is 'prismatic'"),
        ("base", "copy", "mimics"),
        ("base", "nowhere", "tip_link 'nowhere' is not a link"),
        ("nowhere", "tip", "base_link 'nowhere' is not a link"),
        ("l2", "l1", "does not descend from base_link 'l2'"),
        ("side", "tip", "does not descend"),
        ("l4", "tip", "no revolute or continuous joint"),
    ],
)
def test_unsupported_chains_are_rejected(urdf_path, base, tip, message):
    with pytest.raises(ValueError, match=message):
        SerialChain.from_urdf(urdf_path, base, tip)


def test_a_missing_file_is_rejected(tmp_path):
    with pytest.raises(ValueError, match="URDF file not found"):
        SerialChain.from_urdf(tmp_path / "none.urdf", "base", "tip")
