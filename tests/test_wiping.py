"""The wiping system (cclearn.systems.wiping) and `cclearn reproduce wiping`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn.systems.wiping import CIRCLE_RADIUS, Table, WipingArm, make_wiping


@pytest.fixture(scope="module")
def arm():
    return WipingArm()


@pytest.mark.parametrize("table", [Table(), Table(25.0, -15.0, 0.03), Table(-30.0, 30.0)])
def test_table_frame_is_orthonormal_and_tilted(table):
    frame = np.vstack([table.tangents, table.normal])
    assert_allclose(frame @ frame.T, np.eye(3), atol=1e-12)
    assert_allclose(np.cross(*table.tangents), table.normal, atol=1e-12)
    tilt = np.degrees(np.arccos(table.normal[2]))
    assert tilt <= abs(table.roll) + abs(table.pitch) + 1e-9
    assert_allclose(table.selection @ table.selection.T, np.eye(3), atol=1e-12)
    assert_allclose(table.point[2] - Table().point[2], table.height, atol=1e-15)


def test_place_puts_the_tool_on_the_table(arm):
    table = Table(20.0, -10.0, 0.02)
    phase = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    tips = table.point + 0.1 * np.stack([np.cos(phase), np.sin(phase)], 1) @ table.tangents
    q = arm.place(table, tips, np.tile(-table.normal, (6, 1)))
    tip, axis = arm.tool(q)
    assert_allclose(tip, tips, atol=1e-8)
    assert_allclose(axis, np.tile(-table.normal, (6, 1)), atol=1e-8)
    assert arm.chain.within_limits(q).all()


def test_demonstrations_satisfy_the_constraint_and_are_seeded(arm):
    table = Table(15.0, -10.0, 0.02)
    data = make_wiping(table, 3, 60, arm=arm, random_state=0)
    assert data.X.shape == (180, 7) and data.A.shape == (180, 3, 7)
    assert_allclose(np.einsum("nij,nj->ni", data.A, data.U), data.b, atol=1e-10)
    assert_allclose(data.U, data.U_ts + data.U_ns, atol=1e-12)
    assert_allclose(np.einsum("nij,nj->ni", data.N, data.Pi), data.U_ns, atol=1e-12)
    assert_allclose(data.A, arm.constraint(data.X, table), atol=1e-12)
    assert arm.chain.within_limits(data.info["states"].reshape(-1, 7)).all()
    again = make_wiping(table, 3, 60, arm=arm, random_state=0)
    other = make_wiping(table, 3, 60, arm=arm, random_state=1)
    assert_allclose(again.X, data.X, rtol=0, atol=0)
    assert np.max(np.abs(other.X - data.X)) > 1e-2
    # the task part varies between demonstrations: different pressing offsets
    assert np.ptp(data.info["offsets"]) > 1e-3


def test_true_rollout_wipes_circles_on_the_table(arm):
    table = Table(-20.0, 12.0, -0.03)
    phase = np.array([0.3, 2.0, 4.0])
    tips = table.point + CIRCLE_RADIUS * np.stack([np.cos(phase), np.sin(phase)], 1) @ (
        table.tangents
    )
    q0 = arm.place(table, tips, np.tile(-table.normal, (3, 1)))
    states = arm.rollout(q0, 300, table)["states"]
    tip, axis = arm.tool(states.reshape(-1, 7))
    distance = (tip - table.point) @ table.normal
    assert np.max(np.abs(distance)) < 1e-3
    tilt = np.degrees(np.arccos(np.clip(-axis @ table.normal, -1, 1)))
    assert np.max(tilt) < 0.05
    radius = np.linalg.norm(tip - table.point - distance[:, None] * table.normal, axis=1)
    assert 0.8 * CIRCLE_RADIUS < radius.min() and radius.max() < 1.3 * CIRCLE_RADIUS
    # 6 s of a 6 s circle: the tip goes round (angle swept > 300°)
    in_plane = (tip - table.point) @ table.tangents.T
    swept = np.unwrap(np.arctan2(in_plane[:, 1], in_plane[:, 0]).reshape(3, -1), axis=1)
    assert np.all(np.abs(swept[:, -1] - swept[:, 0]) > np.radians(300))
    assert arm.chain.within_limits(states.reshape(-1, 7)).all()


def test_projected_policy_recovers_the_null_space_policy(arm):
    from cclearn import metrics
    from cclearn.experiments.wiping import ProjectedPolicy

    tables = [Table(15.0, 0.0), Table(-15.0, 0.0)]
    data = [make_wiping(t, 4, 60, arm=arm, random_state=k) for k, t in enumerate(tables)]
    X = np.vstack([d.X for d in data])
    U_ns = np.vstack([d.U_ns for d in data])
    N = np.vstack([d.N for d in data])
    policy = ProjectedPolicy(30, random_state=0).fit(X, U_ns, N)
    fitted = metrics.ncpe(N, np.vstack([d.Pi for d in data]), policy.predict(X))
    assert fitted < 0.02
    with pytest.raises(ValueError, match="projections"):
        ProjectedPolicy(30).fit(X, U_ns, N[:, :3])


def test_wiping_experiment_end_to_end(tmp_path):
    from cclearn.cli._reproduce import reproduce_names
    from cclearn.experiments import EXPERIMENTS, wiping

    assert EXPERIMENTS["wiping"] is wiping.run and "wiping" in reproduce_names()
    summary = wiping.run(
        tmp_path, trials=1, jobs=1, progress=False, n_trajectories=10, n_steps=100
    )
    content = json.loads((tmp_path / "wiping.json").read_text())
    assert content["trials"] == 1 and content["n_trajectories"] == 10
    assert (tmp_path / "wiping.png").read_bytes().startswith(b"\x89PNG")
    assert "| new tilt |" in (tmp_path / "wiping.md").read_text()
    errors = summary["errors"]
    # the ground truth stays on the new tables
    assert summary["truth_on_table"]["distance_m"] < 1e-3
    for scenario in ("new_tilt", "new_centre"):
        pooled = errors[scenario]["pooled"]["path_m"]["mean"]
        # π̃ = 0 (a learner that learnt nothing) is far off; the pooled π̃ is not
        assert pooled < 0.5 * errors[scenario]["zero"]["path_m"]["mean"]
        assert pooled < 0.03
    normals = [entry["normal_deg"]["mean"] for entry in summary["tables"]]
    assert np.median(normals) < 15.0
