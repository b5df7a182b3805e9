"""ProjectionLearner's steps as nested estimators: reachable parameters, same results."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, KFold

import cclearn
from cclearn import ClosedFormConstraint, ConstraintModel, NullSpaceComponent, ProjectionLearner
from cclearn.systems import ThreeLinkArm, make_arm, make_toy

SMALL = dict(n_basis=16, n_restarts=1)


@pytest.fixture(scope="module")
def toy():
    return make_toy(80, "limit_cycle", random_state=0)


def _nested(**null_space):
    return ProjectionLearner(
        null_space=NullSpaceComponent(**SMALL, **null_space),
        constraint=ConstraintModel("state_independent"),
        random_state=0,
    )


def test_documented_arguments_are_still_the_parameters():
    names = set(ProjectionLearner().get_params(deep=False))
    assert names >= {
        "kind", "n_basis", "constraint_basis", "objective", "rank_objective", "n_constraints",
        "tol", "jacobian", "linear_features", "width_scale", "n_restarts", "random_state",
        "method", "refine",
    }  # fmt: skip
    assert names - {"null_space", "constraint"} == set(
        ProjectionLearner(null_space=NullSpaceComponent()).get_params(deep=False)
    ) - {"null_space", "constraint"}
    assert ProjectionLearner().null_space is None
    assert ProjectionLearner().constraint is None


def test_deep_parameters_list_every_parameter_of_both_steps():
    params = _nested().get_params(deep=True)
    for name in NullSpaceComponent().get_params():
        assert f"null_space__{name}" in params
    for name in ConstraintModel().get_params():
        assert f"constraint__{name}" in params
    assert params["null_space__first_rcond"] == 1e-3
    assert params["constraint__screen_iter"] == 10
    closed = ProjectionLearner(constraint=ClosedFormConstraint()).get_params(deep=True)
    assert closed["constraint__ridge"] == 1e-10


def test_set_params_reaches_the_fit(toy):
    model = _nested().set_params(null_space__max_iter=3, constraint__max_iter=7)
    model.fit(toy.X, toy.U)
    assert model.null_space_.max_iter == 3
    assert model.constraint_.max_iter == 7
    # the fitted step is the given one, with the seed drawn from random_state
    direct = NullSpaceComponent(**SMALL, max_iter=3, random_state=model.null_space_.random_state)
    direct.fit(toy.X, toy.U)
    default = _nested().fit(toy.X, toy.U)
    assert model.null_space_.random_state == default.null_space_.random_state
    assert not np.array_equal(default.null_space_.weights_, direct.weights_)
    # refinement re-estimates ũ_ns, so compare with a model fitted without it
    plain = _nested().set_params(null_space__max_iter=3, refine=False).fit(toy.X, toy.U)
    assert_array_equal(plain.null_space_.weights_, direct.weights_)


def test_given_default_steps_fit_exactly_as_the_documented_arguments(toy):
    for kind in ("state_independent", "state_dependent"):
        documented = ProjectionLearner(kind, **SMALL, random_state=0).fit(toy.X, toy.U)
        given = ProjectionLearner(
            null_space=NullSpaceComponent(**SMALL),
            constraint=ConstraintModel(kind, n_basis=16),
            random_state=0,
        ).fit(toy.X, toy.U)
        assert given.n_constraints_ == documented.n_constraints_
        assert given.refinement_ == documented.refinement_
        assert_array_equal(given.predict_projection(toy.X), documented.predict_projection(toy.X))
        assert_array_equal(given.predict_null_space(toy.X), documented.predict_null_space(toy.X))


def test_given_closed_form_step_chooses_the_method(toy):
    documented = ProjectionLearner(**SMALL, method="closed_form", random_state=0)
    given = ProjectionLearner(**SMALL, constraint=ClosedFormConstraint(n_basis=16), random_state=0)
    documented.fit(toy.X, toy.U)
    given.fit(toy.X, toy.U)
    assert isinstance(given.constraint_, ClosedFormConstraint)
    assert given.refinement_ is None  # refine="auto" skips the closed form
    assert_array_equal(given.predict_projection(toy.X), documented.predict_projection(toy.X))
    with pytest.raises(ValueError, match="refine=True needs method='iterative'"):
        clone(given).set_params(refine=True).fit(toy.X, toy.U)


def test_fit_leaves_the_given_steps_unfitted_and_unchanged(toy):
    model = _nested(max_iter=4)
    before = model.get_params(deep=True)
    model.fit(toy.X, toy.U)
    assert model.get_params(deep=True) == before
    assert not hasattr(model.null_space, "weights_")
    assert model.null_space.random_state is None
    assert model.null_space_ is not model.null_space


def test_a_step_with_its_own_seed_keeps_it(toy):
    model = _nested(random_state=7).fit(toy.X, toy.U)
    assert model.null_space_.random_state == 7
    assert model.constraint_.random_state != 7  # drawn from the learner's random_state


def test_clone_copies_the_nested_configuration():
    model = _nested(max_iter=4, first_rcond=1e-2)
    copy = clone(model)
    assert copy.null_space is not model.null_space
    assert copy.get_params(deep=True).keys() == model.get_params(deep=True).keys()
    assert copy.get_params()["null_space__max_iter"] == 4
    assert copy.get_params()["null_space__first_rcond"] == 1e-2


def _null_space_cost(estimator, X, U):
    return estimator.null_space_.score(X, U)


def test_grid_search_over_a_nested_parameter(toy):
    search = GridSearchCV(
        ProjectionLearner(
            "state_independent",
            null_space=NullSpaceComponent(**SMALL),
            refine=False,
            random_state=0,
        ),
        {"null_space__width_scale": [0.5, 1.0]},
        scoring=_null_space_cost,  # ProjectionLearner has no score of its own
        cv=KFold(2),
    )
    search.fit(toy.X, toy.U)
    assert [p["null_space__width_scale"] for p in search.cv_results_["params"]] == [0.5, 1.0]
    best = search.best_params_["null_space__width_scale"]
    assert search.best_estimator_.null_space_.width_scale == best
    assert search.best_estimator_.null_space_.width_scale_ == best


def test_nested_parameter_of_a_step_left_to_the_arguments_says_what_to_do():
    with pytest.raises(ValueError, match=r"null_space=NullSpaceComponent\(\)"):
        ProjectionLearner().set_params(null_space__max_iter=3)
    model = ProjectionLearner().set_params(null_space=NullSpaceComponent(), null_space__max_iter=3)
    assert model.null_space.max_iter == 3


@pytest.mark.parametrize(
    "arguments, message",
    [
        (dict(n_basis=8, null_space=NullSpaceComponent()), "null_space__n_basis"),
        (dict(width_scale=0.5, null_space=NullSpaceComponent()), "null_space__width_scale"),
        (dict(n_restarts=2, null_space=NullSpaceComponent()), "null_space__n_restarts"),
        (dict(kind="selection", constraint=ConstraintModel()), "constraint__kind"),
        (dict(constraint_basis=4, constraint=ConstraintModel()), "constraint__n_basis"),
        (dict(tol=0.1, constraint=ClosedFormConstraint()), "constraint__tol"),
        (dict(objective="ts", constraint=ClosedFormConstraint()), "has no objective"),
        (dict(method="closed_form", constraint=ConstraintModel()), "disagrees"),
        (dict(null_space=ConstraintModel()), "null_space must be a NullSpace"),
        (dict(constraint=NullSpaceComponent()), "constraint must be a Constraint"),
        (dict(constraint="iterative"), "constraint must be"),
    ],
)
def test_an_argument_and_a_given_step_setting_the_same_thing_is_refused(toy, arguments, message):
    with pytest.raises(ValueError, match=message):
        ProjectionLearner(**arguments).fit(toy.X, toy.U)


# four iterations of step 1 leave rows far from the constraint, which the fit says
@pytest.mark.filterwarnings("ignore:.*rows within the noise:cclearn.IdentifiabilityWarning")
def test_save_and_load_keep_the_nested_configuration(tmp_path, toy):
    model = _nested(max_iter=4, first_rcond=1e-2).fit(toy.X, toy.U)
    model.save(tmp_path / "nested.npz")
    loaded = cclearn.load(tmp_path / "nested.npz")
    assert isinstance(loaded.null_space, NullSpaceComponent)
    assert isinstance(loaded.constraint, ConstraintModel)
    assert not hasattr(loaded.null_space, "weights_")
    assert loaded.null_space.get_params() == model.null_space.get_params()
    assert loaded.constraint.get_params() == model.constraint.get_params()
    assert_array_equal(loaded.predict_projection(toy.X), model.predict_projection(toy.X))
    # and a refit of the loaded configuration gives the same model
    refit = loaded.fit(toy.X, toy.U)
    assert_array_equal(refit.predict_projection(toy.X), model.predict_projection(toy.X))


def test_nested_selection_step_needs_its_jacobian_again(tmp_path):
    arm = ThreeLinkArm()
    data = make_arm("xz", n_trajectories=4, n_steps=15, random_state=0)
    model = ProjectionLearner(
        null_space=NullSpaceComponent(**SMALL),
        constraint=ConstraintModel("selection", jacobian=arm.jacobian),
        random_state=0,
    ).fit(data.X, data.U)
    model.save(tmp_path / "selection.npz")
    with pytest.raises(ValueError, match="jacobian"):
        cclearn.load(tmp_path / "selection.npz")
    loaded = cclearn.load(tmp_path / "selection.npz", jacobian=arm.jacobian)
    assert loaded.constraint.jacobian == arm.jacobian  # the same bound method
    assert loaded.jacobian is None  # the learner's own argument stays unset
    assert_array_equal(loaded.predict_projection(data.X), model.predict_projection(data.X))


@pytest.mark.parametrize(
    "arguments, message",
    [
        (dict(objective="ns"), "ClosedFormConstraint has no objective"),
        (dict(rank_objective="ns"), "ClosedFormConstraint has no rank_objective"),
    ],
)
def test_algorithm_1_objectives_are_refused_with_the_closed_form(toy, arguments, message):
    """They used to be ignored silently: the closed form has no row objective."""
    with pytest.raises(ValueError, match=message):
        ProjectionLearner(method="closed_form", **arguments).fit(toy.X, toy.U)
