"""The 7-joint arm data (cclearn.systems.make_seven_dof) and ``cclearn reproduce lwr``."""

import json

import numpy as np
import pytest

from cclearn import ConstraintModel
from cclearn.experiments import EXPERIMENTS, lwr
from cclearn.kinematics import iiwa14, panda
from cclearn.systems import SEVEN_DOF_CONSTRAINTS, make_seven_dof
from cclearn.systems.seven_dof import (
    LIMIT_MARGIN,
    REST_POSTURES,
    joint_limit_policy,
    orientation_error,
)


# ------------------------------------------------------------------------ generator
@pytest.mark.parametrize("constraint", list(SEVEN_DOF_CONSTRAINTS))
def test_generator_ground_truth(constraint):
    data = make_seven_dof(constraint, 6, 20, random_state=3)
    rows = SEVEN_DOF_CONSTRAINTS[constraint]
    assert data.X.shape == (120, 7) and data.A.shape == (120, len(rows), 7)
    # A = Λ_S J, A u = b, u = A⁺b + Nπ with N π in the null space of A
    np.testing.assert_allclose(data.A, iiwa14().jacobian(data.X, rows), atol=1e-12)
    np.testing.assert_allclose(np.einsum("nsq,nq->ns", data.A, data.U), data.b, atol=1e-10)
    np.testing.assert_allclose(np.einsum("nsq,nq->ns", data.A, data.U_ns), 0.0, atol=1e-10)
    np.testing.assert_allclose(data.U_ns, np.einsum("nij,nj->ni", data.N, data.Pi), atol=1e-12)
    np.testing.assert_allclose(data.U, data.U_ts + data.U_ns, atol=1e-12)
    # Euler steps q ← q + dt u within each trajectory
    X = data.X.reshape(6, 20, 7)
    U = data.U.reshape(6, 20, 7)
    np.testing.assert_allclose(X[:, 1:], X[:, :-1] + 0.05 * U[:, :-1], atol=1e-12)
    # the task part varies between trajectories: one target each
    assert len(np.unique(data.info["targets"][:, 0, 3])) == 6


def test_generator_is_seeded_and_does_not_share_memory():
    one = make_seven_dof("wiping", 4, 10, random_state=7)
    two = make_seven_dof("wiping", 4, 10, random_state=7)
    other = make_seven_dof("wiping", 4, 10, random_state=8)
    np.testing.assert_array_equal(one.U, two.U)
    assert not np.allclose(one.U, other.U)


@pytest.mark.parametrize("chain", [iiwa14(), panda()], ids=["iiwa14", "panda"])
def test_trajectories_stay_within_limits_and_away_from_singularities(chain):
    for constraint in SEVEN_DOF_CONSTRAINTS:
        data = make_seven_dof(constraint, 50, 50, arm=chain, random_state=0)
        states = np.concatenate([data.X, data.info["final_states"]])
        assert chain.within_limits(states).all()
        # the full 6 × 7 Jacobian keeps rank 6 by a wide margin along every path
        assert np.linalg.svd(chain.jacobian(data.X), compute_uv=False).min() > 0.05


def test_joint_limit_term_pushes_back_from_the_limits():
    chain = iiwa14()
    q = np.zeros((3, 7))
    q[0, 1] = chain.upper[1] - LIMIT_MARGIN / 2  # inside the upper band of joint 2
    q[1, 3] = chain.lower[3] + LIMIT_MARGIN / 4  # inside the lower band of joint 4
    push = joint_limit_policy(q, chain.lower, chain.upper)
    assert push[0, 1] == pytest.approx(-0.25) and push[1, 3] == pytest.approx(0.5625)
    np.testing.assert_array_equal(push[2], 0.0)
    assert np.count_nonzero(push) == 2
    # joint 7 (the flange's spin, free under the position constraint) with its rest
    # inside the band: the term holds it below the rest, and every state stays inside
    rest = np.deg2rad(REST_POSTURES[chain.name])
    rest[6] = chain.upper[6] - LIMIT_MARGIN / 2
    centre = rest.copy()
    centre[6] = chain.upper[6] - LIMIT_MARGIN
    data = make_seven_dof("position", 10, 50, rest=rest, start_centre=centre, random_state=1)
    assert chain.within_limits(data.X).all()
    final = data.info["final_states"][:, 6]
    assert np.all(final < rest[6] - 0.01) and np.all(final > chain.upper[6] - LIMIT_MARGIN)


def test_orientation_error_is_sin_angle_times_axis():
    angle = 0.4
    turn = np.array(
        [[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]
    )
    error = orientation_error(np.eye(3)[None], turn[None])
    np.testing.assert_allclose(error, [[0.0, 0.0, np.sin(angle)]], atol=1e-15)


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"constraint": "elbow"}, "constraint must be one of"),
        ({"constraint": [0, 0]}, "rows must be distinct integers in 0..5"),
        ({"constraint": [6]}, "rows must be distinct integers in 0..5"),
        ({"rest": np.zeros(6)}, "rest must be 7 joint angles within the limits"),
        ({"start_centre": np.zeros(3)}, "start_centre must be 7 joint angles"),
        ({"dt": 0.0}, "dt must be > 0"),
    ],
)
def test_generator_rejects_bad_parameters(params, message):
    with pytest.raises(ValueError, match=message):
        make_seven_dof(**{"n_trajectories": 2, "n_steps": 3, **params})


# --------------------------------------------------- S on a 7-D problem, 0 to 6 rows
@pytest.mark.parametrize("n_constraints", range(7))
def test_selection_finds_every_number_of_rows_from_0_to_6(n_constraints):
    """Step 2 (learn Λ) on the true components of the 7-joint arm, S rows of the six
    operational-space ones selected: the number of rows comes out right for every S.
    (With ũ_ns learnt by step 1, see the lwr results: step 1 is what fails.)"""
    rows = tuple(range(n_constraints))
    data = make_seven_dof(rows, 20, 30, random_state=n_constraints)
    model = ConstraintModel(
        kind="selection",
        jacobian=iiwa14().jacobian_function(),
        tol=lwr.LAMBDA_TOL,
        random_state=0,
    ).fit(data.X, data.U_ns, data.U_ts if n_constraints else None)
    assert model.n_constraints_ == n_constraints
    if n_constraints:
        # the learnt rows span the selected coordinates
        selected = np.zeros(6)
        selected[list(rows)] = 1.0
        np.testing.assert_allclose(np.sum(model.selection_**2, axis=0), selected, atol=1e-6)


# ---------------------------------------------------------------- the experiment
def test_lwr_is_registered():
    assert EXPERIMENTS["lwr"] is lwr.run


def test_lwr_end_to_end(tmp_path):
    # the protocol's data and step 1, learn α's constraint on 10 basis functions (fast)
    summary = lwr.run(
        tmp_path,
        trials=1,
        jobs=1,
        constraints=["position"],
        constraint_basis=10,
        progress=False,
    )
    content = json.loads((tmp_path / "lwr.json").read_text())
    assert content == json.loads(json.dumps(summary))
    assert (tmp_path / "lwr.png").stat().st_size > 0
    entry = content["position"]
    assert entry["true_n_constraints"] == 3 and entry["rows"] == [0, 1, 2]
    for method in lwr.METHODS:
        assert len(entry["n_constraints"][method]) == 1
        assert entry[method]["s_right"] in (0.0, 1.0)
    # step 2 on the true components is exact: a broken selection fit fails this
    assert entry["n_constraints"]["lambda_true"] == [3]
    assert entry["lambda_true"]["nppe"]["mean"] < 1e-12
    # from step 1's ũ_ns (measured: NNCE 0.012 against 0.07 for ũ_ns = 0; learn Λ S = 3,
    # NPPE 1.6e-4 against 0.07 for Ñ = 0 and 0.7 for Ñ = I)
    assert entry["nnce"]["mean"] < 0.5 * entry["baseline"]["nnce"]["mean"]
    assert entry["n_constraints"]["lambda"] == [3]
    assert entry["lambda"]["nppe"]["mean"] < 1e-3
    # cclearn's learn Λ: S and Λ by the refinement, far below the paper's method here
    assert entry["n_constraints"]["lambda_refined"] == [3]
    assert entry["lambda_refined"]["nppe"]["mean"] < 1e-5
    assert entry["nnce_refined"]["mean"] < entry["nnce"]["mean"]
    table = (tmp_path / "lwr.md").read_text()
    assert "learn Λ (true u_ns)" in table and "v_x, v_y, v_z; S = 3" in table


def test_the_arms_guide_quotes_what_the_summary_tool_prints_from_the_results():
    """docs/guides/arms.md quotes tools/lwr_summary.py's figures of docs/results/lwr.json
    (S right and NPPE means of cclearn's learn Λ): both must agree."""
    import importlib.util
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("lwr_summary", root / "tools" / "lwr_summary.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    result = json.loads((root / "docs" / "results" / "lwr.json").read_text(encoding="utf-8"))
    lines = tool.summary(result)
    guide = " ".join((root / "docs" / "guides" / "arms.md").read_text(encoding="utf-8").split())
    met = [line for line in lines[:5] if line.split(" (")[0] != "position_tilt"]
    means = [re.search(r"NPPE mean (\S+),", line)[1] for line in met]
    quoted = re.search(r"NPPE means of (\S+), (\S+), (\S+) and (\S+), \d+ to \d+ times", guide)
    assert [float(m) for m in quoted.groups()] == pytest.approx([float(m) for m in means])
    tilt = lines[4]
    right = re.search(r"cclearn S right (\d+)/(\d+)", tilt)
    assert f"On `position_tilt` S is right in {right[1]} of {right[2]} trials" in guide
    assert "meets the goal on 4 of 5" in lines[5] and "four of the five constraints" in guide


def test_the_arms_guide_shows_the_published_lwr_table_row_for_row():
    """docs/guides/arms.md copies docs/results/lwr.md's table: a regenerated lwr.md that
    the guide does not show fails here (its run-time caption aside)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    table = (root / "docs" / "results" / "lwr.md").read_text(encoding="utf-8")
    guide = (root / "docs" / "guides" / "arms.md").read_text(encoding="utf-8")
    rows = [line for line in table.splitlines() if line.startswith("|")]
    assert len(rows) == 2 + 5 * 5, len(rows)  # header, rule, five rows per constraint
    missing = [row for row in rows if row not in guide.splitlines()]
    assert not missing, f"the arms guide does not show {missing}"
    caption = next(line for line in table.splitlines() if line.startswith("Errors are raw"))
    assert caption.rsplit(" Run time", 1)[0] in guide
