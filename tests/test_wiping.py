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
    q = arm.place(tips, np.tile(-table.normal, (6, 1)))
    tip, axis = arm.tool(q)
    assert_allclose(tip, tips, atol=1e-8)
    assert_allclose(axis, np.tile(-table.normal, (6, 1)), atol=1e-8)
    assert arm.chain.within_limits(q).all()


def test_inputs_are_checked(arm):
    with pytest.raises(ValueError, match="roll must be a finite number"):
        Table(float("nan"))
    with pytest.raises(ValueError, match="same shape"):
        arm.place(np.zeros((2, 3)), np.ones((3, 3)))
    with pytest.raises(ValueError, match="table must be a Table"):
        make_wiping((20.0, 0.0), 2, 5)
    with pytest.raises(ValueError, match="max_offset"):
        make_wiping(Table(), 2, 5, max_offset=-0.01)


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
    q0 = arm.place(tips, np.tile(-table.normal, (3, 1)))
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


def test_projected_policy_carries_to_a_new_table(arm):
    from cclearn import PolicyLearner, metrics
    from cclearn.experiments.wiping import TRAINING_TABLES, ProjectedPolicy

    data = [make_wiping(t, 6, 100, arm=arm, random_state=k) for k, t in enumerate(TRAINING_TABLES)]
    X = np.vstack([d.X for d in data])
    U_ns = np.vstack([d.U_ns for d in data])
    N = np.vstack([d.N for d in data])
    new = make_wiping(Table(-6.0, 5.0), 3, 100, arm=arm, random_state=9)
    policy = ProjectedPolicy(30, linear_features=True, random_state=0).fit(X, U_ns, N)
    transferred = metrics.ncpe(new.N, new.Pi, policy.predict(new.X))
    # π̃ = 0 scores 1 (measured 0.11); the one-direction objective of PolicyLearner on the
    # same data does far worse here (measured 2.8)
    assert transferred < 0.2
    howard = PolicyLearner("rbf", 30, random_state=0).fit(X, U_ns)
    assert metrics.ncpe(new.N, new.Pi, howard.predict(new.X)) > 5 * transferred
    with pytest.raises(ValueError, match="projections"):
        ProjectedPolicy(30).fit(X, U_ns, N[:, :3])


def test_the_table_is_learnt_from_joint_states_and_velocities(arm):
    from cclearn import ProjectionLearner
    from cclearn.experiments.wiping import _learnt_normal, _step1

    table = Table(20.0, 0.0, -0.04)
    data = make_wiping(table, 20, 150, arm=arm, random_state=3)
    learner = ProjectionLearner(
        "selection",
        jacobian=arm.chain.jacobian_function(),
        null_space=_step1(50),
        refine=False,
        random_state=0,
    ).fit(data.X, data.U)
    assert learner.n_constraints_ == 3
    normal = _learnt_normal(learner.constraint_.selection_)
    assert np.degrees(np.arccos(abs(normal @ table.normal))) < 15.0


def test_wiping_experiment_end_to_end(tmp_path):
    from cclearn.cli._reproduce import reproduce_names
    from cclearn.experiments import EXPERIMENTS, wiping

    assert EXPERIMENTS["wiping"] is wiping.run and "wiping" in reproduce_names()
    # a small protocol: the plumbing, the ground truth and the metrics, not the accuracy
    # (measured by the two tests above and by the full run)
    summary = wiping.run(tmp_path, trials=1, jobs=1, progress=False, n_trajectories=5, n_steps=60)
    content = json.loads((tmp_path / "wiping.json").read_text())
    assert content["trials"] == 1 and content["n_trajectories"] == 5
    assert (tmp_path / "wiping.png").read_bytes().startswith(b"\x89PNG")
    assert "| new tilt |" in (tmp_path / "wiping.md").read_text()
    assert summary["truth_on_table"]["distance_m"] < 1e-3
    assert summary["truth_on_table"]["tilt_deg"] < 0.05
    for scenario in wiping.SCENARIOS:
        errors = summary["errors"][scenario]
        assert set(errors) == set(wiping.VARIANTS)
        # a policy that does nothing is centimetres off the true path
        assert errors["zero"]["path_m"]["mean"] > 0.02
        for variant in errors.values():
            assert variant["path_m"]["mean"] <= variant["max_m"]["mean"] + 1e-12
    first = content["first_trial"]["paths"]
    assert np.shape(first["new_tilt"]["true"]) == (1, 61, 3)


def test_the_wiping_guide_quotes_what_the_summary_tool_prints_from_the_results():
    """docs/guides/wiping.md quotes figures of tools/wiping_summary.py (runaways, the worst
    trial, a correlation) read from docs/results/wiping.json: both must agree."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location(
        "wiping_summary", root / "tools" / "wiping_summary.py"
    )
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    result = json.loads((root / "docs" / "results" / "wiping.json").read_text(encoding="utf-8"))
    lines = tool.summary(result)
    guide = (root / "docs" / "guides" / "wiping.md").read_text(encoding="utf-8")
    guide = " ".join(guide.split())
    trials = result["trials"]
    runaway = lines[0].split(" trials ran away")[0].split(": ")[1]  # "1 of 50"
    assert f"({runaway} on the new tilt for the pooled π̃)" in guide
    correlation = lines[0].rsplit(" ", 1)[1]
    assert f"(correlation {correlation};" in guide and f"Over the {trials} trials" in guide
    low, high = lines[2].rsplit(": ", 1)[1].split(" to ")
    assert f"means over trials from {low} to {high}" in guide
