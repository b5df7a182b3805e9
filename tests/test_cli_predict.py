"""``cclearn predict`` with models that know their columns, run through click's CliRunner.

A model saved by ``cclearn fit`` knows its state and action names: ``--states`` may be
left out, the output columns are named after the actions, u_ts is written when DATA
holds the actions, ``--keep`` passes input columns through, and NPZ output holds arrays
of shape (n, Q) and (n, Q, Q). Models saved without names (tests/data/models/) behave as
before.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from numpy.testing import assert_allclose, assert_array_equal

import cclearn
from cclearn._base import NamedColumns
from cclearn._tabular import read_columns
from cclearn.cli import cli
from cclearn.systems import make_toy

OLD_MODELS = Path(__file__).resolve().parent / "data" / "models"
N = 60
HEADER = ["id", "t", "x", "y", "vx", "vy"]


def _runner() -> CliRunner:
    """A runner with stderr apart from stdout (click 8.1 needs ``mix_stderr=False``;
    8.2 removed the argument and always keeps them apart)."""
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:
        return CliRunner()


def invoke(*args):
    return _runner().invoke(cli, [str(arg) for arg in args])


def assert_one_line_error(result, *fragments):
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("cclearn: error: ")
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def write_csv(path, header, columns) -> None:
    with open(path, "w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        writer.writerows(np.column_stack(columns).tolist())


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """A CSV with an id, a time, states x, y and actions vx, vy; a model fitted on it."""
    folder = tmp_path_factory.mktemp("named")
    data = make_toy(N, random_state=0)
    ids, times = np.arange(N) + 100.0, np.arange(N) * 0.05
    path = folder / "data.csv"
    write_csv(path, HEADER, [ids, times, data.X, data.U])
    model_path = folder / "model.npz"
    result = invoke(
        "fit", path, "--states", "x,y", "--actions", "vx,vy", "--n-basis", 16, "--out", model_path
    )
    assert result.exit_code == 0, result.output
    model = cclearn.load(model_path)
    return {"data": data, "csv": path, "model": model_path, "fitted": model, "ids": ids,
            "times": times, "folder": folder}  # fmt: skip


def test_fit_saves_the_column_names(toy):
    model = toy["fitted"]
    assert model.feature_names_in_.tolist() == ["x", "y"]
    assert model.action_names_.tolist() == ["vx", "vy"]
    # the same fit as on plain arrays
    X, U = toy["data"].X, toy["data"].U
    plain = cclearn.ProjectionLearner(n_basis=16, random_state=0).fit(X, U)
    assert_array_equal(model.predict_projection(X), plain.predict_projection(X))


def test_predict_without_states_names_outputs_after_the_actions(toy, tmp_path):
    out = tmp_path / "p.csv"
    result = invoke("predict", toy["model"], toy["csv"], "--out", out)
    assert result.exit_code == 0, result.output
    header = out.read_text().splitlines()[0].split(",")
    assert header == [
        "u_ns_vx", "u_ns_vy", "u_ts_vx", "u_ts_vy", "N_vx_vx", "N_vx_vy", "N_vy_vx", "N_vy_vy",
    ]  # fmt: skip
    (values,) = read_columns(out, header)
    model, data = toy["fitted"], toy["data"]
    U_ts, U_ns = model.decompose(data.X, data.U)
    assert_allclose(values[:, :2], U_ns, rtol=0, atol=1e-15)
    assert_allclose(values[:, 2:4], U_ts, rtol=0, atol=1e-15)
    assert_allclose(values[:, 4:], model.predict_projection(data.X).reshape(N, 4), atol=1e-15)


def test_states_are_read_by_name_in_any_column_order(toy, tmp_path):
    data = toy["data"]
    shuffled = tmp_path / "shuffled.csv"
    write_csv(shuffled, ["y", "t", "x"], [data.X[:, 1], toy["times"], data.X[:, 0]])
    out = tmp_path / "p.csv"
    result = invoke("predict", toy["model"], shuffled, "--out", out)
    assert result.exit_code == 0, result.output
    header = out.read_text().splitlines()[0].split(",")
    assert header[:2] == ["u_ns_vx", "u_ns_vy"] and "u_ts_vx" not in header  # no actions
    (values,) = read_columns(out, header)
    assert_allclose(values[:, :2], toy["fitted"].predict_null_space(data.X), atol=1e-15)


def test_given_states_are_checked_against_the_model(toy, tmp_path):
    # --states y,x reads the same columns in another order: put back into the fitted order
    out = tmp_path / "p.csv"
    result = invoke("predict", toy["model"], toy["csv"], "--states", "y,x", "--out", out)
    assert result.exit_code == 0, result.output
    reference = tmp_path / "r.csv"
    assert invoke("predict", toy["model"], toy["csv"], "--out", reference).exit_code == 0
    assert out.read_text() == reference.read_text()
    # columns the model was not fitted on are refused, naming them
    result = invoke("predict", toy["model"], toy["csv"], "--states", "x,t", "--out", out)
    assert_one_line_error(result, "missing ['y']", "unexpected ['t']")


def test_keep_passes_columns_through_first(toy, tmp_path):
    out = tmp_path / "p.csv"
    result = invoke("predict", toy["model"], toy["csv"], "--keep", "id,t", "--out", out)
    assert result.exit_code == 0, result.output
    header = out.read_text().splitlines()[0].split(",")
    assert header[:3] == ["id", "t", "u_ns_vx"]
    (values,) = read_columns(out, ["id", "t"])
    assert_array_equal(values, np.column_stack([toy["ids"], toy["times"]]))


def test_npz_output_holds_arrays(toy, tmp_path):
    out = tmp_path / "p.npz"
    result = invoke("predict", toy["model"], toy["csv"], "--keep", "id", "--out", out)
    assert result.exit_code == 0, result.output
    model, data = toy["fitted"], toy["data"]
    with np.load(out, allow_pickle=False) as archive:
        arrays = {key: archive[key] for key in archive.files}
    assert set(arrays) == {"id", "u_ns", "u_ts", "N", "action_names", "state_names"}
    assert arrays["u_ns"].shape == (N, 2) and arrays["u_ts"].shape == (N, 2)
    assert arrays["N"].shape == (N, 2, 2)
    assert arrays["action_names"].tolist() == ["vx", "vy"]
    assert arrays["state_names"].tolist() == ["x", "y"]
    assert_array_equal(arrays["id"], toy["ids"])
    assert_allclose(arrays["N"], model.predict_projection(data.X), rtol=0, atol=1e-15)
    assert_allclose(arrays["u_ns"] + arrays["u_ts"], data.U, rtol=0, atol=1e-12)


def test_npz_keep_may_not_shadow_an_output(toy, tmp_path):
    data = toy["data"]
    path = tmp_path / "with_N.csv"
    write_csv(path, ["x", "y", "N"], [data.X, np.zeros(N)])
    out = tmp_path / "p.npz"
    result = invoke("predict", toy["model"], path, "--keep", "N", "--out", out)
    assert_one_line_error(result, "clash")
    assert not out.exists()


# ------------------------------------------------------- models without names
@pytest.fixture()
def old_model():
    """A ProjectionLearner file of the previous format (no column names), fitted on toy 2-D."""
    return OLD_MODELS / "projection_state_independent_refine_False.npz"


def test_a_model_without_names_needs_states(old_model, toy, tmp_path):
    result = invoke("predict", old_model, toy["csv"], "--out", tmp_path / "p.csv")
    assert_one_line_error(result, "fitted without column names", "--states")


def test_a_model_without_names_keeps_todays_output(old_model, toy, tmp_path):
    out = tmp_path / "p.csv"
    result = invoke("predict", old_model, toy["csv"], "--states", "x,y", "--out", out)
    assert result.exit_code == 0, result.output
    header = out.read_text().splitlines()[0].split(",")
    assert header == ["u_ns_0", "u_ns_1", "N_0_0", "N_0_1", "N_1_0", "N_1_1"]
    (values,) = read_columns(out, header)
    model = cclearn.load(old_model)
    X = toy["data"].X
    assert_allclose(values[:, :2], model.predict_null_space(X), rtol=0, atol=1e-15)
    # --actions adds u_ts, named by position
    out = tmp_path / "q.npz"
    result = invoke(
        "predict", old_model, toy["csv"], "--states", "x,y", "--actions", "vx,vy", "--out", out
    )
    assert result.exit_code == 0, result.output
    with np.load(out, allow_pickle=False) as archive:
        assert archive["action_names"].tolist() == ["0", "1"]
        assert_allclose(archive["u_ts"] + archive["u_ns"], toy["data"].U, atol=1e-12)


def test_a_constraint_model_alone_predicts_the_projection(toy, tmp_path):
    model_path = OLD_MODELS / "constraint_state_independent.npz"
    out = tmp_path / "p.csv"
    result = invoke("predict", model_path, toy["csv"], "--states", "x,y", "--out", out)
    assert result.exit_code == 0, result.output
    assert out.read_text().splitlines()[0] == "N_0_0,N_0_1,N_1_0,N_1_1"
    result = invoke(
        "predict", model_path, toy["csv"], "--states", "x,y", "--actions", "vx,vy", "--out", out
    )
    assert_one_line_error(result, "--actions needs a model with a null-space component")


def test_a_named_constraint_model_names_its_projection(toy, tmp_path):
    data = toy["data"]
    model = cclearn.ConstraintModel("state_independent", random_state=0).fit(
        NamedColumns(data.X, ["x", "y"]),
        NamedColumns(data.U_ns, ["vx", "vy"]),
        NamedColumns(data.U_ts, ["vx", "vy"]),
    )
    model.save(tmp_path / "c.npz")
    out = tmp_path / "p.csv"
    result = invoke("predict", tmp_path / "c.npz", toy["csv"], "--out", out)
    assert result.exit_code == 0, result.output
    assert out.read_text().splitlines()[0] == "N_vx_vx,N_vx_vy,N_vy_vx,N_vy_vy"


def test_names_a_csv_header_cannot_hold_are_refused(toy, tmp_path):
    data = toy["data"]
    model = cclearn.ProjectionLearner(n_basis=5, n_restarts=1, random_state=0).fit(
        NamedColumns(data.X, ["x", "y"]), NamedColumns(data.U, ["v,x", "vy"])
    )
    model.save(tmp_path / "m.npz")
    out = tmp_path / "p.csv"
    result = invoke("predict", tmp_path / "m.npz", toy["csv"], "--out", out)
    assert_one_line_error(result, "cannot be written to a CSV header", "--out FILE.npz")
    assert not out.exists()
    result = invoke("predict", tmp_path / "m.npz", toy["csv"], "--out", tmp_path / "p.npz")
    assert result.exit_code == 0, result.output
