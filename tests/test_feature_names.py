"""Models know their columns: ``feature_names_in_`` and ``action_names_``.

A model fitted on a named table (a pandas DataFrame, or the command line's NamedColumns)
keeps the names, puts the columns of a named X back into the fitted order, refuses a named
X with missing or other columns, takes a plain array by position, and keeps its names
through save and load. The DataFrame tests are skipped when pandas is not installed.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import cclearn
from cclearn import (
    ClosedFormConstraint,
    ConstraintModel,
    NullSpaceComponent,
    PolicyLearner,
    ProjectionLearner,
)
from cclearn._base import NamedColumns, column_names, column_order
from cclearn.systems import make_toy

STATES = ["x", "y"]
ACTIONS = ["vx", "vy"]
SMALL = dict(n_basis=3, n_restarts=1, random_state=0)


@pytest.fixture(scope="module")
def data():
    return make_toy(60, "limit_cycle", random_state=0)


def _swapped(table: NamedColumns) -> NamedColumns:
    return NamedColumns(table.values[:, ::-1], table.columns[::-1])


# every estimator: (estimator, how to fit it on (X, actions), its prediction)
def _fit_projection(model, X, data, names=ACTIONS):
    return model.fit(X, NamedColumns(data.U, names) if names else data.U)


def _fit_step2(model, X, data, names=ACTIONS):
    wrap = (lambda U: NamedColumns(U, names)) if names else (lambda U: U)
    return model.fit(X, wrap(data.U_ns), wrap(data.U_ts))


def _fit_policy(model, X, data, names=ACTIONS):
    return model.fit(X, NamedColumns(data.U_ns, names) if names else data.U_ns)


CASES = {
    "null_space": (lambda: NullSpaceComponent(**SMALL), _fit_projection, "predict"),
    "constraint": (
        lambda: ConstraintModel("state_dependent", n_basis=3, random_state=0),
        _fit_step2,
        "predict_projection",
    ),
    "closed_form": (
        lambda: ClosedFormConstraint("state_dependent", n_basis=3, random_state=0),
        _fit_step2,
        "predict_projection",
    ),
    "policy": (lambda: PolicyLearner(n_basis=3, random_state=0), _fit_policy, "predict"),
    "projection": (lambda: ProjectionLearner(**SMALL), _fit_projection, "predict_projection"),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def fitted(request, data):
    """(name, model fitted on named tables, model fitted on arrays, prediction method)."""
    make, fit, method = CASES[request.param]
    named = fit(make(), NamedColumns(data.X, STATES), data)
    plain = fit(make(), data.X, data, names=None)
    return request.param, named, plain, method


# ------------------------------------------------------------------ the helpers
def test_column_names_of_arrays_and_tables():
    assert column_names(np.zeros((2, 2)), "X") is None
    assert column_names([[1.0, 2.0]], "X") is None
    names = column_names(NamedColumns(np.zeros((1, 2)), ["a", "b"]), "X")
    assert names.dtype == object and names.tolist() == ["a", "b"]


def test_column_names_refuse_mixed_or_repeated_names():
    with pytest.raises(ValueError, match="must all be strings"):
        column_names(NamedColumns(np.zeros((1, 2)), ["a", 1]), "X")
    with pytest.raises(ValueError, match=r"repeats the column name\(s\) \['a'\]"):
        column_names(NamedColumns(np.zeros((1, 2)), ["a", "a"]), "X")


def test_column_order():
    fitted = np.array(["a", "b", "c"], dtype=object)
    assert column_order(fitted, None, "X") is None
    assert column_order(None, fitted, "X") is None
    assert column_order(fitted, fitted.copy(), "X") is None
    given = np.array(["c", "a", "b"], dtype=object)
    assert_array_equal(given[column_order(fitted, given, "X")], fitted)
    with pytest.raises(ValueError, match=r"missing \['c'\]; unexpected \['d'\]"):
        column_order(fitted, np.array(["a", "b", "d"], dtype=object), "X")
    with pytest.raises(ValueError, match=r"missing \['c'\]\. Expected the columns"):
        column_order(fitted, np.array(["a", "b"], dtype=object), "X")


def test_named_columns_need_one_name_per_column():
    with pytest.raises(ValueError, match=r"shape \(n_samples, 3\)"):
        NamedColumns(np.zeros((4, 2)), ["a", "b", "c"])


# ------------------------------------------------------------- the estimators
def test_names_are_recorded(fitted):
    name, model, plain, _ = fitted
    assert model.feature_names_in_.dtype == object
    assert model.feature_names_in_.tolist() == STATES
    assert model.action_names_.tolist() == ACTIONS
    assert not hasattr(plain, "feature_names_in_")
    assert not hasattr(plain, "action_names_")
    if name == "projection":  # the steps know them too, so that they can be used alone
        for step in (model.null_space_, model.constraint_):
            assert step.feature_names_in_.tolist() == STATES
            assert step.action_names_.tolist() == ACTIONS


def test_names_do_not_change_the_fit(fitted, data):
    _, model, plain, method = fitted
    assert_array_equal(getattr(model, method)(data.X), getattr(plain, method)(data.X))


def test_columns_in_another_order_are_reordered(fitted, data):
    _, model, _, method = fitted
    table = NamedColumns(data.X, STATES)
    expected = getattr(model, method)(table)
    assert_array_equal(getattr(model, method)(_swapped(table)), expected)
    assert_array_equal(getattr(model, method)(data.X), expected)  # arrays: by position


@pytest.mark.parametrize(
    "columns, message",
    [
        (["x", "z"], r"missing \['y'\]; unexpected \['z'\]"),
        (["x"], r"missing \['y'\]"),
        (["x", "y", "t"], r"unexpected \['t'\]"),
    ],
)
def test_other_columns_are_refused(fitted, data, columns, message):
    _, model, _, method = fitted
    values = np.zeros((3, len(columns)))
    with pytest.raises(ValueError, match=message):
        getattr(model, method)(NamedColumns(values, columns))


def test_a_model_without_names_takes_tables_by_position(fitted, data):
    _, _, plain, method = fitted
    swapped = _swapped(NamedColumns(data.X, STATES))
    assert_array_equal(getattr(plain, method)(swapped), getattr(plain, method)(data.X[:, ::-1]))


def test_refit_without_names_forgets_them(data):
    model = NullSpaceComponent(**SMALL).fit(NamedColumns(data.X, STATES), data.U)
    assert model.feature_names_in_.tolist() == STATES
    assert not hasattr(model, "action_names_")
    model.fit(data.X, data.U)
    assert not hasattr(model, "feature_names_in_")


def test_actions_are_reordered_by_name(data):
    model = NullSpaceComponent(**SMALL).fit(data.X, NamedColumns(data.U, ACTIONS))
    expected = model.decompose(data.X, data.U)
    swapped = NamedColumns(data.U[:, ::-1], ACTIONS[::-1])
    for got, want in zip(model.decompose(data.X, swapped), expected, strict=True):
        assert_array_equal(got, want)
    assert model.score(data.X, swapped) == model.score(data.X, data.U)
    with pytest.raises(ValueError, match=r"unexpected \['w'\]"):
        model.decompose(data.X, NamedColumns(data.U, ["vx", "w"]))


def test_step2_action_tables_must_agree(data):
    with pytest.raises(ValueError, match="name their columns differently"):
        ConstraintModel("state_independent", random_state=0).fit(
            data.X, NamedColumns(data.U_ns, ACTIONS), NamedColumns(data.U_ts, ["a", "b"])
        )


def test_callers_arrays_are_left_alone(data):
    X = data.X.copy()
    table = NamedColumns(X, STATES)
    model = NullSpaceComponent(**SMALL).fit(table, data.U)
    model.predict(_swapped(table))
    assert_array_equal(X, data.X)


# --------------------------------------------------------------- persistence
def test_names_survive_save_and_load(fitted, data, tmp_path):
    name, model, _, method = fitted
    path = tmp_path / f"{name}.npz"
    model.save(path)
    restored = cclearn.load(path)
    assert restored.feature_names_in_.dtype == object
    assert restored.feature_names_in_.tolist() == STATES
    assert restored.action_names_.tolist() == ACTIONS
    swapped = _swapped(NamedColumns(data.X, STATES))
    assert_array_equal(getattr(restored, method)(swapped), getattr(model, method)(data.X))
    if name == "projection":
        assert restored.null_space_.feature_names_in_.tolist() == STATES


def _metadata(path) -> dict:
    with np.load(path, allow_pickle=False) as archive:
        return json.loads(archive["__metadata__"].tobytes().decode("utf-8"))


def test_a_model_without_names_is_saved_as_before(fitted, tmp_path):
    _, named, plain, _ = fitted
    named.save(tmp_path / "named.npz")
    plain.save(tmp_path / "plain.npz")
    assert "names" in _metadata(tmp_path / "named.npz")["model"]
    assert "names" not in json.dumps(_metadata(tmp_path / "plain.npz"))
    assert not hasattr(cclearn.load(tmp_path / "plain.npz"), "feature_names_in_")


# ------------------------------------------------------------------- pandas
def test_dataframes():
    pd = pytest.importorskip("pandas")
    data = make_toy(60, "limit_cycle", random_state=0)
    X = pd.DataFrame(data.X, columns=STATES)
    U = pd.DataFrame(data.U, columns=ACTIONS)
    model = ProjectionLearner(**SMALL).fit(X, U)
    assert model.feature_names_in_.tolist() == STATES
    assert model.action_names_.tolist() == ACTIONS
    expected = model.predict_projection(X)
    assert_array_equal(model.predict_projection(X[["y", "x"]]), expected)
    assert_array_equal(model.predict_null_space(X[["y", "x"]]), model.predict_null_space(X))
    with pytest.raises(ValueError, match=r"missing \['y'\]; unexpected \['t'\]"):
        model.predict_projection(X.rename(columns={"y": "t"}))
    with pytest.raises(ValueError, match=r"missing \['y'\]"):
        model.predict_projection(X[["x"]])
    # integer column labels are no names: by position, as an array
    unnamed = ProjectionLearner(**SMALL).fit(pd.DataFrame(data.X), data.U)
    assert not hasattr(unnamed, "feature_names_in_")


def test_the_library_does_not_import_pandas():
    # scikit-learn may import pandas itself when it is installed, so the check is on the
    # source: pandas is a test dependency only
    package = Path(cclearn.__file__).parent
    offenders = [
        str(path.relative_to(package))
        for path in package.rglob("*.py")
        if re.search(r"^\s*(import|from)\s+pandas\b", path.read_text(), re.MULTILINE)
    ]
    assert offenders == []
