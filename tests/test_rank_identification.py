"""The number of constraints S on problems that identify it, and warnings where they do not
(issue 8): a point in R^Q on planes or a sphere (cclearn.systems.make_point_on_surface)."""

import warnings

import numpy as np
import pytest
from conftest import outputs_by_thread_count

import cclearn
from cclearn import ConstraintModel, IdentifiabilityWarning, ProjectionLearner
from cclearn.metrics import nppe
from cclearn.systems import make_arm, make_point_on_surface, make_toy


def _fit(data, kind, n_basis=16, **params):
    return ProjectionLearner(kind=kind, n_basis=n_basis, random_state=0, **params).fit(
        data.X, data.U
    )


# ------------------------------------------------------------------------ generator
def test_generator_shapes_and_ground_truth():
    data = make_point_on_surface(5, 4, "plane", n_constraints=2, n_steps=7, random_state=1)
    assert data.X.shape == (35, 4) and data.A.shape == (35, 2, 4) and data.b.shape == (35, 2)
    np.testing.assert_array_equal(data.trajectory, np.repeat(np.arange(5), 7))
    # u = A⁺b + N π with A u_ns = 0, and the rows are Euler steps of each trajectory
    np.testing.assert_allclose(data.U, data.U_ts + data.U_ns, atol=1e-12)
    np.testing.assert_allclose(np.einsum("nsq,nq->ns", data.A, data.U_ns), 0.0, atol=1e-12)
    np.testing.assert_allclose(data.X[1:7], data.X[:6] + 0.05 * data.U[:6], atol=1e-12)
    sphere = make_point_on_surface(3, 3, "sphere", random_state=1)
    radial = sphere.X / np.linalg.norm(sphere.X, axis=1, keepdims=True)
    np.testing.assert_allclose(sphere.A[:, 0], radial, atol=1e-12)


def test_generator_free_motion():
    """n_constraints=0 on planes: no constraint, u = π (a problem whose S is 0)."""
    data = make_point_on_surface(4, 3, n_constraints=0, n_steps=6, random_state=3)
    assert data.A.shape == (24, 0, 3) and data.b.shape == (24, 0)
    np.testing.assert_array_equal(data.U, data.Pi)
    np.testing.assert_array_equal(data.U_ts, 0.0)
    np.testing.assert_array_equal(data.N, np.broadcast_to(np.eye(3), (24, 3, 3)))


def test_generator_task_modes():
    per = make_point_on_surface(6, 3, random_state=2)
    fixed = make_point_on_surface(6, 3, task="fixed", random_state=2)
    none = make_point_on_surface(6, 3, task="none", random_state=2)
    assert len(np.unique(per.info["targets"])) == 6
    assert len(np.unique(fixed.info["targets"])) == 1
    np.testing.assert_array_equal(none.U_ts, 0.0)


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"n_action": 1}, "n_action must be an integer >= 2, got 1"),
        ({"surface": "cube"}, "surface must be one of"),
        ({"task": "random"}, "task must be one of"),
        ({"n_constraints": 3}, "n_constraints must be an integer from 0 to 2"),
        ({"n_constraints": -1}, "n_constraints must be an integer from 0 to 2"),
        ({"surface": "sphere", "n_constraints": 2}, "from 1 to 1 for surface='sphere'"),
        ({"n_trajectories": 0}, "n_trajectories must be a positive integer; got 0"),
        ({"dt": -0.1}, "dt must be > 0"),
    ],
)
def test_generator_rejects_bad_parameters(params, message):
    with pytest.raises(ValueError, match=message):
        make_point_on_surface(**{"n_trajectories": 3, "n_action": 3, **params})


# ---------------------------------------------------------- unidentifiable: warnings
def test_no_task_part_warns_and_names_the_reason():
    data = make_point_on_surface(30, 3, "plane", task="none", random_state=0)
    with pytest.warns(
        IdentifiabilityWarning, match=r"no task part.*b = 0.*n_constraints"
    ) as caught:
        model = _fit(data, "state_independent")
    assert model.constraint_.identifiability_ == "no task part"
    assert caught[0].message.reason == "no task part"  # the reason, for code to read


def test_task_part_fixed_by_the_state_warns_and_names_the_reason():
    data = make_point_on_surface(30, 3, "plane", task="fixed", random_state=0)
    with pytest.warns(IdentifiabilityWarning, match=r"task part fixed by the state.*differ"):
        model = _fit(data, "state_independent")
    assert model.constraint_.identifiability_ == "task part fixed by the state"


def test_no_warning_when_s_is_fixed():
    data = make_point_on_surface(30, 3, "plane", task="none", random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        _fit(data, "state_independent", n_constraints=1)


def test_no_warning_on_the_paper_toy_data():
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        for seed in range(3):
            data = make_toy(150, "limit_cycle", random_state=seed)
            model = _fit(data, "state_independent")
            assert model.n_constraints_ == 1
            assert model.constraint_.identifiability_ is None


def test_no_warning_on_the_paper_arm_data():
    data = make_arm("xz", 20, random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        model = _fit(data, "state_dependent", n_basis=40)
    assert model.n_constraints_ == 2


# -------------------------------------------------------------- thread count
_THREAD_SCRIPT = """
import sys
from cclearn import ProjectionLearner
from cclearn.systems import make_arm
data = make_arm("xz", 12, random_state=3)
model = ProjectionLearner("state_dependent", 30, random_state=5).fit(data.X, data.U)
sys.stdout.write(str(model.n_constraints_) + ":")
sys.stdout.write(model.predict_projection(data.X).tobytes().hex())
"""


def test_same_seed_same_projection_whatever_the_thread_count():
    outputs = outputs_by_thread_count(_THREAD_SCRIPT)
    assert outputs[0] == outputs[1]


# ------------------------------------------------------------- identifiable: S right
def _shrunk(data, keep, rng):
    """ũ_ns = P(x) u_ns, P the projection onto ``keep`` directions of the null space: with
    two or more free directions an exact, smooth zero of eq. (5) learn-uns besides u_ns (the
    step-1 solutions that made S come out too large); ũ_ts = u − ũ_ns."""
    directions = np.einsum("nqr,rk->nqk", data.N, rng.standard_normal((data.U.shape[1], keep)))
    frame, _ = np.linalg.qr(directions)
    U_ns = np.einsum("nqk,nk->nq", frame, np.einsum("nqk,nq->nk", frame, data.U_ns))
    return U_ns, data.U - U_ns


@pytest.mark.parametrize(("n_action", "n_constraints"), [(3, 1), (4, 2)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rank_rule_sees_through_a_shrunk_null_space_component(n_action, n_constraints, seed):
    """The smooth null-space motion that ũ_ns misses sits in ũ_ts; it lowers eq.
    (9) learn-n-with-tasks on raw ũ_ts (the old rule then found S = n_action − 1 here) but not
    on the part that varies between demonstrations."""
    data = make_point_on_surface(30, n_action, n_constraints=n_constraints, random_state=seed)
    U_ns, U_ts = _shrunk(data, 1, np.random.default_rng(seed))
    model = ConstraintModel("state_independent", 16, random_state=seed).fit(data.X, U_ns, U_ts)
    assert model.n_constraints_ == n_constraints
    rows = model.predict_constraint(data.X[:1])[0]
    # the rows found span the planes' normals
    np.testing.assert_allclose(
        rows @ data.A[0].T @ data.A[0] @ rows.T, np.eye(n_constraints), atol=1e-3
    )


@pytest.mark.parametrize(
    ("surface", "n_action", "n_constraints", "kind"),
    [
        ("plane", 3, 1, "state_independent"),
        ("plane", 5, 2, "state_independent"),
        ("plane", 7, 1, "state_independent"),
        ("sphere", 3, 1, "state_dependent"),
        # rows that may turn with x on a plane that leaves four directions free: the two
        # runs of objective="auto" over-count (eq. (7): 3, eq. (9): 2) and the refinement
        # chooses S (next test)
        ("plane", 5, 1, "state_dependent"),
    ],
)
def test_projection_learner_finds_the_number_of_constraints(
    surface, n_action, n_constraints, kind
):
    data = make_point_on_surface(
        30, n_action, surface, n_constraints=n_constraints, random_state=0
    )
    n_basis = {3: 16, 5: 24, 7: 32}[n_action]
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        model = _fit(data, kind, n_basis=n_basis)
    assert model.n_constraints_ == n_constraints


def test_where_the_two_row_objectives_disagree_the_refinement_chooses_s(tmp_path):
    """Planes in R^5 with S = 1, rows that may turn with x: step 1's ũ_ns has shrunk, an
    error direction carries task variation, and step 2's rule keeps eq. (9)'s two rows
    (eq. (7)'s run kept three). ProjectionLearner then chooses S as refine="rank" does,
    from the three rows, and finds the one constraint; without the refinement step 2's
    S stands."""
    data = make_point_on_surface(30, 5, "plane", n_constraints=1, random_state=0)
    model = _fit(data, "state_dependent", n_basis=24)
    assert model.refinement_["row_counts"] == {"ns": 3, "combined": 2}
    assert model.refinement_["step2_n_constraints"] == 2
    assert model.n_constraints_ == 1 and len(model.refinement_["rank_costs"]) == 3
    # the rule's S stands: one local direction carries the task variation
    assert model.refinement_["rank_rule"] == 1 and model.refinement_["task_span_floor"] == 1
    projection = model.predict_projection(data.X)
    assert nppe(data.N, projection, data.Pi, data.U) < 0.05
    paper = _fit(data, "state_dependent", n_basis=24, refine=False)
    assert paper.n_constraints_ == 2 and paper.refinement_ is None
    assert paper.constraint_.row_counts_ == {"ns": 3, "combined": 2}
    paper.save(tmp_path / "model.npz")  # both runs' S are saved with the model
    assert cclearn.load(tmp_path / "model.npz").constraint_.row_counts_ == {"ns": 3, "combined": 2}


def test_strong_task_directions_are_a_floor_under_the_refinements_s():
    """Planes in R^7 with S = 3 from 30 trajectories: the 32 smooth functions absorb part
    of the third row's task motion, and the refinement's rule keeps two rows, but three
    local directions carry the task variation (the third 0.069 of it). S is then step
    2's own (eq. (9)'s run kept 3, eq. (7)'s 6), its model and its warnings, refined."""
    data = make_point_on_surface(30, 7, "plane", n_constraints=3, random_state=0)
    model = _fit(data, "state_dependent", n_basis=32)
    assert model.refinement_["row_counts"] == {"ns": 6, "combined": 3}
    assert model.refinement_["rank_rule"] == 2
    assert model.refinement_["task_span_floor"] == 3
    assert model.n_constraints_ == 3 == model.constraint_.n_constraints_
    assert model.constraint_.row_counts_ == {"ns": 6, "combined": 3}  # step 2's model
    by_hand = _fit(data, "state_dependent", n_basis=32, refine=False).refine_fit(data.X, data.U)
    np.testing.assert_array_equal(
        model.predict_projection(data.X), by_hand.predict_projection(data.X)
    )
    assert nppe(data.N, model.predict_projection(data.X), data.Pi, data.U) < 0.6


_ARM_THREAD_SCRIPT = """
import sys
from cclearn import ProjectionLearner
from cclearn.systems import make_arm
data = make_arm("xtheta", 50, random_state=0)
model = ProjectionLearner("state_dependent", 100, random_state=0).fit(data.X, data.U)
sys.stdout.write(model.predict_projection(data.X).tobytes().hex())
"""


def test_paper_sized_arm_fit_does_not_depend_on_the_thread_count():
    """The arm of Table 2 at full size (2,500 rows, 100 RBFs), refinement included: its
    SVD ran multi-threaded before and the published 2-thread results differed from
    1-thread ones (the small problem above did not show it)."""
    outputs = outputs_by_thread_count(_ARM_THREAD_SCRIPT)
    assert outputs[0] == outputs[1]
