"""S chosen by the refinement (``refine="rank"``, ``cclearn._refine.refine_rank``)."""

import copy
import warnings

import numpy as np
import pytest
from conftest import outputs_by_thread_count
from numpy.testing import assert_allclose

from cclearn import (
    ConstraintModel,
    IdentifiabilityWarning,
    NullSpaceComponent,
    ProjectionLearner,
    metrics,
)
from cclearn._refine import (
    RANK_DOUBT,
    RANK_SHARE,
    RANK_TOL,
    doubtful_rejection,
    first_rows,
    non_smooth_shares,
    rank_trace_text,
    refine_rank,
)
from cclearn.kinematics import iiwa14
from cclearn.systems import make_point_on_surface, make_seven_dof


def _planes(n_action, n_constraints, seed, n_trajectories=30):
    data = make_point_on_surface(
        n_trajectories, n_action, "plane", n_constraints=n_constraints, random_state=seed
    )
    step1 = NullSpaceComponent(16, random_state=seed).fit(data.X, data.U)
    U_ts, U_ns = step1.decompose(data.X, data.U)
    return data, step1, U_ns, U_ts


def test_first_rows_is_the_fit_that_stopped_there():
    data, _, U_ns, U_ts = _planes(4, 2, 0)
    full = ConstraintModel("state_independent", n_constraints=3, random_state=0)
    full.fit(data.X, U_ns, U_ts)
    for n_rows in (1, 2):
        alone = ConstraintModel("state_independent", n_constraints=n_rows, random_state=0)
        alone.fit(data.X, U_ns, U_ts)
        part = first_rows(full, n_rows)
        assert part.n_constraints_ == n_rows and full.n_constraints_ == 3
        assert_allclose(part.predict_projection(data.X), alone.predict_projection(data.X))
    assert first_rows(full, 0).predict_projection(data.X[:2]) == pytest.approx(
        np.broadcast_to(np.eye(4), (2, 4, 4))
    )
    with pytest.raises(ValueError, match="n_rows must be from 0 to 3"):
        first_rows(full, 4)


@pytest.mark.parametrize("n_action, n_constraints", [(3, 1), (4, 2), (5, 3)])
def test_rank_by_refinement_on_planes(n_action, n_constraints):
    for seed in range(2):
        data, step1, U_ns, U_ts = _planes(n_action, n_constraints, seed)
        full = ConstraintModel("state_independent", n_constraints=n_action, random_state=seed)
        full.fit(data.X, U_ns, U_ts)
        before = copy.deepcopy(full.weights_)
        model, result = refine_rank(full, step1, data.X, data.U, update_null_space=False)
        assert model.n_constraints_ == n_constraints, result.rank_costs
        assert np.array_equal(full.weights_, before)  # the full fit is not modified
        # the motion each kept row took out of Ñ u was mostly not smooth (task motion),
        # that of the row rejected next almost all smooth (null-space motion)
        falls = non_smooth_shares(result.rank_costs, result.rank_energies)
        assert len(falls) == n_constraints + 1
        assert np.all(falls[:-1] > 0.2) and falls[-1] < 0.02
        # a rule that keeps nothing gives S = 0 (the test can fail)
        empty, _ = refine_rank(full, step1, data.X, data.U, share=1.0, update_null_space=False)
        assert empty.n_constraints_ == 0


def test_rank_by_refinement_where_step_2_overcounts():
    """7-joint arm, position and two tilt rows (S = 5): two free directions carrying 2 % of
    the motion, which step 1 mostly misses; eq. (9) then takes a sixth row, E does not."""
    arm = iiwa14()
    train = make_seven_dof("position_tilt", 20, 40, arm=arm, random_state=5)
    test = make_seven_dof("position_tilt", 20, 40, arm=arm, random_state=6)
    options = dict(kind="selection", n_basis=60, jacobian=arm.jacobian_function(), tol=3e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = ProjectionLearner(**options, refine=True, random_state=0).fit(train.X, train.U)
        ranked = ProjectionLearner(**options, refine="rank", random_state=0)
        ranked.fit(train.X, train.U)
    assert plain.n_constraints_ == 6 and ranked.n_constraints_ == 5  # measured
    assert ranked.refinement_["step2_n_constraints"] == plain.n_constraints_
    nppe = metrics.nppe(test.N, ranked.predict_projection(test.X), test.Pi, test.U)
    plain_nppe = metrics.nppe(test.N, plain.predict_projection(test.X), test.Pi, test.U)
    assert nppe < 1e-3 and nppe < plain_nppe
    assert len(ranked.refinement_["rank_costs"]) == 7  # 0 … 5 kept, 6 rejected


def test_refine_rank_with_fixed_rank_is_refine_true():
    data = make_point_on_surface(20, 3, "plane", random_state=1)
    options = dict(kind="state_independent", n_basis=16, n_constraints=1, random_state=0)
    one = ProjectionLearner(**options, refine=True).fit(data.X, data.U)
    two = ProjectionLearner(**options, refine="rank").fit(data.X, data.U)
    assert_allclose(one.predict_projection(data.X), two.predict_projection(data.X))
    assert "rank_costs" not in two.refinement_


def test_refine_rank_is_checked():
    data = make_point_on_surface(10, 3, "plane", random_state=1)
    with pytest.raises(ValueError, match="refine='rank' needs"):
        ProjectionLearner("state_independent", 8, method="closed_form", refine="rank").fit(
            data.X, data.U
        )
    data2, step1, U_ns, U_ts = _planes(3, 1, 0)
    full = ConstraintModel("state_independent", n_constraints=3).fit(data2.X, U_ns, U_ts)
    with pytest.raises(ValueError, match="tol must be"):
        refine_rank(full, step1, data2.X, data2.U, tol=-1.0)
    with pytest.raises(ValueError, match="share must be"):
        refine_rank(full, step1, data2.X, data2.U, share="high")


def test_doubtful_rejection_is_a_rejected_row_that_took_out_non_smooth_motion():
    # E with 0, 1 and 2 rows; P falls by 0.05 per row: the second row is rejected on its
    # share (fall of E / 0.05 < RANK_SHARE) unless its fall is at least 0.0025
    def doubt(fall, n_kept=1):
        return doubtful_rejection([0.01, 0.005, 0.005 - fall], [1.0, 0.95, 0.9], n_kept)

    # it lowered E by 20 % of E(0), as constraint rows do, with 4 % of its motion not smooth
    assert doubt(0.002) == pytest.approx((0.04, 0.2))
    assert doubt(1.01 * RANK_DOUBT * 0.01) is not None
    assert doubt(0.99 * RANK_DOUBT * 0.01) is None  # as little as a row too many
    assert doubt(0.5 * RANK_TOL * 0.01) is None  # rejected for taking out almost nothing
    assert doubt(1.01 * RANK_SHARE * 0.05) is None  # not rejected on its share
    assert doubt(0.002, n_kept=2) is None  # no row was rejected


def test_rank_trace_text_gives_each_rows_fall_and_share():
    text = rank_trace_text([0.01, 0.005, 0.003], [1.0, 0.95, 0.9])
    falls, shares = text.split("not smooth")
    assert falls.startswith("rows tried: fall of E / E(0)")
    assert [float(v) for v in falls.split("[")[1].split("]")[0].split()] == [0.5, 0.2]
    assert [float(v) for v in shares.strip(" []").split()] == [0.1, 0.04]


def _sphere_recipe(seed):
    data = make_point_on_surface(30, 5, "sphere", random_state=seed)
    model = ProjectionLearner(
        n_basis=16,
        linear_features=True,
        refine="rank",
        refine_basis=200,
        refine_removal=0.01,
        task_weight="auto",
        constraint=ConstraintModel("vector_field", 1, linear_features=True),
        random_state=seed,
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model.fit(data.X, data.U)
    undecided = [
        w for w in caught
        if issubclass(w.category, IdentifiabilityWarning) and "undecided" in str(w.message)
    ]  # fmt: skip
    return model, undecided


def test_an_undecided_rank_rule_warns_and_says_why():
    """A sphere in R⁵ from 30 trajectories (``benchmarks/sphere_kinds.py --n-action 5
    --trajectories 30 --shares``): the 200 smooth functions absorb most of the task motion,
    and for seed 2 the rule rejects the true row at 3.7 % not smooth (S = 0); for seed 0 it
    keeps it at 14 % and rejects the next at −0.2 %, without a warning."""
    missed, warned = _sphere_recipe(2)
    assert missed.n_constraints_ == 0
    assert len(warned) == 1, [str(w.message) for w in warned]
    message = str(warned[0].message)
    assert "S = 0 may be too low" in message and "refine_basis" in message
    assert missed.constraint_.identifiability_ == "rank rule undecided"
    trace = missed.refinement_["rank_costs"], missed.refinement_["rank_energies"]
    assert doubtful_rejection(*trace, 0) is not None
    found, quiet = _sphere_recipe(0)
    assert found.n_constraints_ == 1 and not quiet
    assert found.constraint_.identifiability_ is None


_THREAD_SCRIPT = """
import sys
from cclearn import ProjectionLearner
from cclearn.systems import make_point_on_surface
data = make_point_on_surface(20, 4, "plane", n_constraints=2, random_state=3)
model = ProjectionLearner("state_independent", 16, refine="rank", random_state=5)
model.fit(data.X, data.U)
sys.stdout.write(str(model.n_constraints_) + model.predict_projection(data.X).tobytes().hex())
"""


def test_same_seed_same_model_whatever_the_thread_count():
    outputs = outputs_by_thread_count(_THREAD_SCRIPT)
    assert outputs[0] == outputs[1] and outputs[0].startswith("2")


def test_cli_fit_refine_rank_prints_the_shares(tmp_path):
    import subprocess
    import sys

    from cclearn import load

    data = make_point_on_surface(20, 4, "plane", n_constraints=2, random_state=3)
    np.savez(tmp_path / "d.npz", X=data.X, U=data.U)
    common = ["fit", tmp_path / "d.npz", "--states", "X", "--actions", "U"]
    common += ["--kind", "state_independent"]
    for refine in ("rank", "off"):
        run = subprocess.run(
            [sys.executable, "-m", "cclearn.cli", *map(str, common)]
            + ["--refine", refine, "--out", str(tmp_path / f"{refine}.npz")],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert run.returncode == 0, run.stderr
        assert "constraints found: 2" in run.stdout
        assert ("chosen by the refinement" in run.stdout) == (refine == "rank")
    assert load(tmp_path / "off.npz").refinement_ is None
    assert len(load(tmp_path / "rank.npz").refinement_["rank_costs"]) == 4
