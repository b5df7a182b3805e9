"""``ConstraintModel(objective="auto")``: eq. (9) fits the rows where eq. (7) cannot pin rows
that turn with x (S < Q − 1), eq. (7) where it can (issue 8, must 3; the module notes of
cclearn._constraints)."""

import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import outputs_by_thread_count

from cclearn import ConstraintModel, ProjectionLearner, load, save
from cclearn.metrics import nppe
from cclearn.systems import make_point_on_surface, make_toy


def _quiet_fit(estimator, *arrays):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the warnings are not what is tested here
        return estimator.fit(*arrays)


def _fits_by_objective(data):
    """ConstraintModel fitted with each row objective on the true components of ``data``."""
    arrays = (data.X, data.U_ns, data.U_ts)
    return {
        objective: _quiet_fit(
            ConstraintModel(n_basis=20, objective=objective, random_state=0), *arrays
        )  # fmt: skip
        for objective in ("ns", "combined", "auto")
    }


@pytest.fixture(scope="module")
def plane_in_r4():
    """One plane in R^4 (S = 1, three free directions), 30 trajectories, noise-free."""
    return make_point_on_surface(30, 4, n_constraints=1, random_state=0)


@pytest.fixture(scope="module")
def learnt_plane_in_r4(plane_in_r4):
    """(X, ũ_ns, ũ_ts) of step 1 on that plane, and the seed of its step 2: the shrunken
    ũ_ns on which eq. (7)'s rows keep S = 2 and eq. (9)'s S = 1."""
    data = plane_in_r4
    learner = _quiet_fit(
        ProjectionLearner(n_basis=20, objective="ns", refine=False, random_state=0),
        data.X, data.U,
    )  # fmt: skip
    U_ts, U_ns = learner.decompose(data.X, data.U)
    assert learner.n_constraints_ == 2
    return (data.X, U_ns, U_ts), learner.constraint_.random_state


def test_auto_keeps_one_row_on_a_plane_where_eq_7_rows_keep_two(plane_in_r4):
    """With step 1's ũ_ns, a row of eq. (7) may tilt (any row orthogonal to ũ_ns(x) at
    each x zeroes it) and leave task variation that eq. (9) keeps a second row for."""
    data = plane_in_r4
    fits = {
        objective: _quiet_fit(
            ProjectionLearner(n_basis=20, objective=objective, random_state=0), data.X, data.U
        )
        for objective in ("ns", "auto")
    }
    assert fits["ns"].n_constraints_ == 2  # the over-count of the default rows
    auto = fits["auto"]
    assert auto.n_constraints_ == 1
    assert auto.constraint_.row_objective_ == "combined"
    error = {name: nppe(data.N, fit.predict_projection(data.X), data.Pi, data.U)
             for name, fit in fits.items()}  # fmt: skip
    assert error["auto"] < 0.01 < 0.1 < error["ns"]


def test_auto_returns_the_rows_of_eq_7_bit_for_bit_where_S_is_q_minus_1():
    """Two planes in R^3: one free direction, where eq. (7) pins the rows (and eq. (9)'s
    rows, fitted on the same true components, are worse). The task variation moves along
    both normals, which shows S >= Q - 1 before any fit: one run, eq. (7)'s."""
    data = make_point_on_surface(30, 3, n_constraints=2, random_state=0)
    fits = _fits_by_objective(data)
    auto, ns = fits["auto"], fits["ns"]
    assert auto.n_constraints_ == ns.n_constraints_ == 2
    assert auto.row_objective_ == "ns"
    np.testing.assert_array_equal(auto.weights_, ns.weights_)
    np.testing.assert_array_equal(auto.frames_, ns.frames_)
    assert auto.n_iter_ == ns.n_iter_  # one run
    error = {name: nppe(data.N, fit.predict_projection(data.X), data.Pi, data.U)
             for name, fit in fits.items()}  # fmt: skip
    assert error["auto"] == error["ns"] < 1e-8 < error["combined"]


def test_where_the_task_variation_does_not_settle_it_eq_9_runs_first(monkeypatch):
    """The same two planes with the lower bound from the task variation taken away: eq.
    (9)'s rows leave one free direction, so eq. (7)'s are fitted as well and returned, the
    default's bit for bit, and both runs are counted."""
    import cclearn._constraints as constraints

    data = make_point_on_surface(30, 3, n_constraints=2, random_state=0)
    arrays = (data.X, data.U_ns, data.U_ts)
    ns = _quiet_fit(ConstraintModel(n_basis=20, objective="ns", random_state=0), *arrays)
    monkeypatch.setattr(constraints, "task_span_rank", lambda spectrum: 0)
    auto = _quiet_fit(ConstraintModel(n_basis=20, objective="auto", random_state=0), *arrays)
    assert auto.row_objective_ == "ns"
    np.testing.assert_array_equal(auto.weights_, ns.weights_)
    assert auto.n_iter_ > ns.n_iter_


def test_eq_9_rows_fewer_than_the_task_variation_shows_are_refused_at_q_minus_1():
    """Five planes in R^6 (S = Q − 1), 20 trajectories: the weakest task direction is too
    weak for the check (bound 4), so both runs are made. Eq. (9)'s rows keep 3, fewer than
    the bound, where eq. (7)'s keep 5 and leave one free direction: eq. (7)'s are
    returned, the default's bit for bit."""
    from cclearn._step2 import task_span_rank

    data = make_point_on_surface(20, 6, n_constraints=5, random_state=0)
    fits = _fits_by_objective(data)
    auto, ns = fits["auto"], fits["ns"]
    assert task_span_rank(auto.task_span_) == 4
    assert (ns.n_constraints_, fits["combined"].n_constraints_) == (5, 3)
    assert (auto.row_objective_, auto.n_constraints_) == ("ns", 5)
    np.testing.assert_array_equal(auto.weights_, ns.weights_)
    assert auto.n_iter_ > ns.n_iter_  # both runs are counted


def test_eq_9_rows_fewer_than_the_task_variation_shows_are_refused_below_q_minus_1(
    monkeypatch, learnt_plane_in_r4
):
    """Step 1's components of one plane in R^4: eq. (9)'s one row is kept, unless the
    task variation showed more constraint directions than that (here forced to 2), when
    eq. (7)'s rows are, though they leave two directions free."""
    import cclearn._constraints as constraints

    arrays, seed = learnt_plane_in_r4
    auto = _quiet_fit(ConstraintModel(n_basis=20, objective="auto", random_state=seed), *arrays)
    ns = _quiet_fit(ConstraintModel(n_basis=20, objective="ns", random_state=seed), *arrays)
    assert (auto.row_objective_, auto.n_constraints_, ns.n_constraints_) == ("combined", 1, 2)
    assert auto.n_iter_ > ns.n_iter_  # both runs are counted
    monkeypatch.setattr(constraints, "task_span_rank", lambda spectrum: 2)
    forced = _quiet_fit(
        ConstraintModel(n_basis=20, objective="auto", random_state=seed), *arrays
    )  # fmt: skip
    assert forced.row_objective_ == "ns"
    np.testing.assert_array_equal(forced.weights_, ns.weights_)


@pytest.mark.parametrize(
    ("kept_ns", "kept_combined", "lower", "pinned", "expected"),
    [
        (2, 1, 0, 3, True),  # eq. (7)'s over-count below Q - 1
        (2, 1, 2, 3, False),  # eq. (9)'s fewer than the bound, below Q - 1 too
        (3, 1, 1, 4, True),
        (5, 3, 4, 5, False),  # at Q - 1, eq. (9)'s fewer than the bound
        (5, 4, 4, 5, True),  # at Q - 1, eq. (9)'s no fewer than the bound
        (6, 4, 5, 6, False),
        (2, 2, 0, 3, False),  # the same S: eq. (7)'s, the more precise
        (1, 2, 0, 3, True),  # eq. (9)'s more rows, still two directions free
        (1, 3, 0, 3, False),  # eq. (9)'s leave one free direction
    ],
)
def test_when_auto_keeps_the_rows_of_eq_9(kept_ns, kept_combined, lower, pinned, expected):
    from cclearn._constraints import _keeps_eq_9_rows

    assert _keeps_eq_9_rows(kept_ns, kept_combined, lower, pinned) is expected


def test_where_both_objectives_find_the_same_S_the_rows_of_eq_7_are_kept(plane_in_r4):
    """The true components of one plane in R^4: both find S = 1, and eq. (7)'s rows are
    returned, bit for bit."""
    data = plane_in_r4
    arrays = (data.X, data.U_ns, data.U_ts)
    auto = _quiet_fit(ConstraintModel(n_basis=20, objective="auto", random_state=0), *arrays)
    ns = _quiet_fit(ConstraintModel(n_basis=20, objective="ns", random_state=0), *arrays)
    combined = _quiet_fit(
        ConstraintModel(n_basis=20, objective="combined", random_state=0), *arrays
    )  # fmt: skip
    assert auto.n_constraints_ == ns.n_constraints_ == combined.n_constraints_ == 1
    assert auto.row_objective_ == "ns"
    np.testing.assert_array_equal(auto.weights_, ns.weights_)


def test_the_default_objective_is_auto():
    assert ConstraintModel().objective == ProjectionLearner().objective == "auto"


@pytest.mark.parametrize("same_as", ["combined", "ns"])
def test_a_generator_ends_as_the_run_kept_left_it(same_as, learnt_plane_in_r4):
    """A Generator given as random_state is threaded on as by the objective whose rows are
    returned (the run on eq. (9) draws from a copy of it): eq. (9)'s on step 1's
    components of a plane in R^4, eq. (7)'s on two planes in R^3."""
    if same_as == "combined":
        arrays, _ = learnt_plane_in_r4
    else:
        data = make_point_on_surface(20, 3, n_constraints=2, random_state=3)
        arrays = (data.X, data.U_ns, data.U_ts)
    generators = [np.random.default_rng(7), np.random.default_rng(7)]
    auto = _quiet_fit(ConstraintModel(n_basis=20, objective="auto",
                                      random_state=generators[0]), *arrays)  # fmt: skip
    same = _quiet_fit(ConstraintModel(n_basis=20, objective=same_as,
                                      random_state=generators[1]), *arrays)  # fmt: skip
    assert auto.row_objective_ == same_as
    np.testing.assert_array_equal(auto.weights_, same.weights_)
    assert generators[0].random() == generators[1].random()


@pytest.mark.parametrize(
    "case",
    ["two actions", "no task part", "constant rows"],
)
def test_auto_is_eq_7_alone_where_one_run_decides(case, plane_in_r4):
    """Q = 2 (eq. (7) pins the only row), data without ũ_ts (no eq. (9) to fit with) and
    constant rows (eq. (7) pins a constant row): one run, the default's, bit for bit."""
    if case == "two actions":
        data = make_toy(150, "limit_cycle", random_state=0)
        arrays, params = (data.X, data.U_ns, data.U_ts), {"n_basis": 16}
    elif case == "no task part":
        data = plane_in_r4
        arrays, params = (data.X, data.U_ns), {"n_basis": 20}
    else:
        data = plane_in_r4
        arrays, params = (data.X, data.U_ns, data.U_ts), {"kind": "state_independent"}
    ns = _quiet_fit(ConstraintModel(objective="ns", random_state=0, **params), *arrays)
    auto = _quiet_fit(ConstraintModel(objective="auto", random_state=0, **params), *arrays)
    assert auto.row_objective_ == "ns"
    assert auto.n_iter_ == ns.n_iter_
    np.testing.assert_array_equal(auto.weights_, ns.weights_)
    assert auto.n_constraints_ == ns.n_constraints_


@pytest.mark.parametrize(("n_constraints", "expected"), [(1, "combined"), (3, "ns")])
def test_auto_with_a_fixed_S_takes_the_objective_that_S_calls_for(
    plane_in_r4, n_constraints, expected
):
    data = plane_in_r4
    arrays = (data.X, data.U_ns, data.U_ts)
    auto = ConstraintModel(n_basis=20, objective="auto", n_constraints=n_constraints,
                           random_state=0).fit(*arrays)  # fmt: skip
    same = ConstraintModel(n_basis=20, objective=expected, n_constraints=n_constraints,
                           random_state=0).fit(*arrays)  # fmt: skip
    assert auto.row_objective_ == expected
    assert auto.n_iter_ == same.n_iter_
    np.testing.assert_array_equal(auto.weights_, same.weights_)


def test_row_objective_is_saved_and_old_files_get_their_objective(plane_in_r4, tmp_path):
    data = plane_in_r4
    model = ConstraintModel(n_basis=20, objective="auto", n_constraints=1, random_state=0)
    model.fit(data.X, data.U_ns, data.U_ts)
    save(model, tmp_path / "auto.npz")
    loaded = load(tmp_path / "auto.npz")
    assert loaded.objective == "auto" and loaded.row_objective_ == "combined"
    np.testing.assert_array_equal(loaded.predict_projection(data.X),
                                  model.predict_projection(data.X))  # fmt: skip
    # a file written before objective="auto" existed: its rows used its objective
    old = Path(__file__).resolve().parent / "data" / "models" / "constraint_state_dependent.npz"
    assert (
        "row_objective_" not in np.load(old, allow_pickle=False)["__metadata__"].tobytes().decode()
    )
    assert load(old).row_objective_ == load(old).objective == "ns"


def test_task_span_is_recorded_saved_and_absent_where_not_asked(tmp_path):
    data = make_point_on_surface(30, 3, n_constraints=2, random_state=0)
    arrays = (data.X, data.U_ns, data.U_ts)
    model = _quiet_fit(ConstraintModel(n_basis=20, random_state=0), *arrays)
    assert model.task_span_.shape == (3,) and np.isclose(model.task_span_.sum(), 1.0)
    save(model, tmp_path / "span.npz")
    np.testing.assert_array_equal(load(tmp_path / "span.npz").task_span_, model.task_span_)
    fixed = _quiet_fit(ConstraintModel(n_basis=20, n_constraints=2, random_state=0), *arrays)
    assert fixed.task_span_ is None
    old = Path(__file__).resolve().parent / "data" / "models" / "constraint_state_dependent.npz"
    assert load(old).task_span_ is None


def test_eq_9_without_a_task_part_is_eq_7(plane_in_r4):
    """Without ũ_ts the task terms are zero: "combined" fits the rows of "ns" (it raised
    an einsum error before)."""
    data = plane_in_r4
    fits = [
        _quiet_fit(
            ConstraintModel(n_basis=20, objective=objective, random_state=0), data.X, data.U_ns
        )  # fmt: skip
        for objective in ("ns", "combined")
    ]
    np.testing.assert_array_equal(fits[0].weights_, fits[1].weights_)


_THREAD_SCRIPT = """
import sys, warnings
warnings.simplefilter("ignore")
from cclearn import ProjectionLearner
from cclearn.systems import make_point_on_surface
data = make_point_on_surface(12, 4, n_constraints=1, random_state=1)
model = ProjectionLearner(n_basis=12, objective="auto", random_state=2).fit(data.X, data.U)
sys.stdout.write(model.constraint_.row_objective_ + str(model.n_constraints_) + ":")
sys.stdout.write(model.predict_projection(data.X).tobytes().hex())
"""


def test_auto_gives_the_same_model_whatever_the_thread_count():
    outputs = outputs_by_thread_count(_THREAD_SCRIPT)
    assert outputs[0] == outputs[1]


def test_auto_is_a_valid_objective_and_others_are_not():
    with pytest.raises(ValueError, match="objective must be one of"):
        ConstraintModel(objective="automatic").fit(np.zeros((20, 2)), np.ones((20, 2)))
