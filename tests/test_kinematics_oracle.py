"""cclearn.kinematics against roboticstoolbox-python (the oracle, a test-only dependency):
forward kinematics, Jacobian and joint limits of our Panda and iiwa 14 against the
toolbox's models of the same arms, and our URDF reader on the real iiwa URDF it ships.

The toolbox computes one configuration per call; 40 configurations per arm are enough to
cover every joint's range."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn.kinematics import SerialChain, iiwa14, panda

rtb = pytest.importorskip(
    "roboticstoolbox", reason="the oracle: pip install roboticstoolbox-python (in cclearn[test])"
)
spatialmath = pytest.importorskip("spatialmath", reason="comes with roboticstoolbox-python")

ATOL = 1e-12  # metres and radians; both sides compute in float64 from the same numbers


def _oracle(model, q, end=None):
    """Poses (n, 4, 4) and base-frame Jacobians (n, 6, 7) from the toolbox, one by one."""
    kwargs = {} if end is None else {"end": end}
    poses = np.stack([np.asarray(model.fkine(row, **kwargs).A) for row in q])
    jacobians = np.stack([np.asarray(model.jacob0(row, **kwargs)) for row in q])
    return poses, jacobians


def _compare(chain, model, q, end=None):
    poses, jacobians = _oracle(model, q, end)
    assert_allclose(chain.forward_kinematics(q), poses, rtol=0, atol=ATOL)
    assert_allclose(chain.jacobian(q), jacobians, rtol=0, atol=ATOL)


def test_panda_matches_the_toolbox_dh_model():
    model = rtb.models.DH.Panda()
    hand = np.array(model.tool.A)
    model.tool = spatialmath.SE3()  # its default tool is the Franka Hand; ours is the flange
    chain = panda()
    q = chain.random_configurations(40, random_state=0)
    _compare(chain, model, q)
    # and with the toolbox's hand as our tool
    model.tool = spatialmath.SE3(hand)
    _compare(panda(tool=hand), model, q)


def test_panda_matches_the_toolbox_urdf_model_at_the_flange():
    model = rtb.models.URDF.Panda()  # franka_description's panda_arm.xacro
    chain = panda()
    _compare(chain, model, chain.random_configurations(40, random_state=1), end="panda_link8")
    assert_allclose(chain.lower, model.qlim[0], rtol=0, atol=0)
    assert_allclose(chain.upper, model.qlim[1], rtol=0, atol=0)


def test_iiwa14_matches_the_toolbox_urdf_model_at_the_flange():
    model = rtb.models.URDF.LBR()  # kuka_experimental's lbr_iiwa_14_r820
    chain = iiwa14()
    _compare(chain, model, chain.random_configurations(40, random_state=2), end="tool0")
    assert_allclose(chain.lower, model.qlim[0], rtol=0, atol=0)
    assert_allclose(chain.upper, model.qlim[1], rtol=0, atol=0)


def test_the_iiwa_urdf_read_by_from_urdf_is_our_iiwa14():
    pytest.importorskip("yourdfpy", reason="from_urdf needs yourdfpy (cclearn[urdf])")
    rtbdata = pytest.importorskip("rtbdata", reason="the toolbox's data files (rtb-data)")
    path = (
        Path(rtbdata.__file__).parent
        / "xacro/kuka_description/kuka_lbr_iiwa/urdf/lbr_iiwa_14_r820.urdf"
    )
    read = SerialChain.from_urdf(path, "base_link", "tool0")
    chain = iiwa14()
    assert read.joint_names == chain.joint_names
    assert_allclose(read.lower, chain.lower, rtol=0, atol=0)
    assert_allclose(read.upper, chain.upper, rtol=0, atol=0)
    q = chain.random_configurations(200, random_state=3)
    assert_allclose(read.forward_kinematics(q), chain.forward_kinematics(q), rtol=0, atol=1e-14)
    assert_allclose(read.jacobian(q), chain.jacobian(q), rtol=0, atol=1e-14)
