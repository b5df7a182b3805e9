"""The ``cclearn`` command line, run as a subprocess as a user would run it."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

import cclearn
from cclearn._tabular import read_columns, write_columns
from cclearn.systems import make_toy

N_SAMPLES = 60


def run(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "cclearn.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
    )


def assert_one_line_error(result: subprocess.CompletedProcess, *fragments: str) -> None:
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("cclearn: error: ")
    for fragment in fragments:
        assert fragment in lines[0]


def write_csv(path, header, rows) -> None:
    with open(path, "w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        writer.writerows(rows)


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """A toy data set as CSV and a model fitted on it by ``cclearn fit``."""
    folder = tmp_path_factory.mktemp("toy")
    data = make_toy(N_SAMPLES, random_state=0)
    csv_path = folder / "toy.csv"
    write_csv(csv_path, ["x0", "x1", "u0", "u1"], np.hstack([data.X, data.U]).tolist())
    model_path = folder / "model.npz"
    fitted = run(
        "fit", csv_path, "--states", "x0,x1", "--actions", "u0,u1", "--out", model_path,
        "--n-basis", 8,
    )  # fmt: skip
    return {"data": data, "csv": csv_path, "model": model_path, "fit": fitted}


def test_console_script_is_installed():
    executable = shutil.which("cclearn")
    assert executable is not None
    result = subprocess.run([executable, "--help"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    for command in ("demo", "fit", "predict"):
        assert command in result.stdout


def test_version():
    result = run("--version")
    assert result.returncode == 0
    assert cclearn.__version__ in result.stdout


def test_importing_the_library_or_cli_does_not_import_matplotlib():
    code = "import sys, cclearn, cclearn.cli; print('matplotlib' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.stdout.strip() == "False", result.stderr


def test_fit_reports_constraints_and_saves_a_loadable_model(toy):
    assert toy["fit"].returncode == 0, toy["fit"].stderr
    assert "constraints found: 1" in toy["fit"].stdout
    assert "<- chosen" in toy["fit"].stdout
    model = cclearn.load(toy["model"])
    assert isinstance(model, cclearn.ProjectionLearner)
    assert model.n_basis == 8
    assert model.n_features_in_ == 2 and model.n_constraints_ == 1


def test_fit_with_a_task_weight(toy, tmp_path):
    model_path = tmp_path / "weighted.npz"
    result = run(
        "fit", toy["csv"], "--states", "x0,x1", "--actions", "u0,u1", "--out", model_path,
        "--n-basis", 8, "--task-weight", "auto",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    model = cclearn.load(model_path)
    assert model.task_weight == "auto"
    assert model.null_space_.task_weight_ in (0.0, 1e-5)
    assert model.null_space_.n_basis_ == 8 and model.n_constraints_ == 1


def test_fit_with_a_row_objective(toy, tmp_path):
    """--objective reaches step 2 (default "auto", on the toy (Q = 2) eq. (7), one run)."""
    for objective in ("auto", "combined"):
        model_path = tmp_path / f"{objective}.npz"
        result = run(
            "fit", toy["csv"], "--states", "x0,x1", "--actions", "u0,u1", "--out", model_path,
            "--n-basis", 8, *(("--objective", objective) if objective != "auto" else ()),
        )  # fmt: skip
        assert result.returncode == 0, result.stderr
        model = cclearn.load(model_path)
        assert model.objective == model.constraint_.objective == objective
        assert model.constraint_.row_objective_ == ("ns" if objective == "auto" else objective)
    refused = run("fit", toy["csv"], "--states", "x0,x1", "--actions", "u0,u1",
                  "--out", tmp_path / "x.npz", "--objective", "both")  # fmt: skip
    assert refused.returncode == 2 and "Traceback" not in refused.stderr
    closed = run("fit", toy["csv"], "--states", "x0,x1", "--actions", "u0,u1",
                 "--out", tmp_path / "x.npz", "--objective", "ns",
                 "--method", "closed_form")  # fmt: skip
    assert_one_line_error(closed, "--objective ns", "--method closed_form")
    assert not (tmp_path / "x.npz").exists()


def test_fit_in_one_thread_saves_the_same_model_as_on_every_cpu(toy, tmp_path):
    model_path = tmp_path / "one_thread.npz"
    result = run(
        "fit", toy["csv"], "--states", "x0,x1", "--actions", "u0,u1", "--out", model_path,
        "--n-basis", 8, "--jobs", 1,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    single, threaded = cclearn.load(model_path), cclearn.load(toy["model"])
    # the default is every CPU; --jobs 1 the fit without threads
    assert threaded.n_jobs == -1 and threaded.null_space_.n_jobs == -1
    assert single.n_jobs == 1 and single.null_space_.n_jobs == 1
    X = toy["data"].X
    assert np.array_equal(threaded.predict_projection(X), single.predict_projection(X))
    assert np.array_equal(threaded.null_space_.weights_, single.null_space_.weights_)


def test_fit_refuses_no_threads(toy, tmp_path):
    result = run(
        "fit", toy["csv"], "--states", "x0,x1", "--actions", "u0,u1", "--out",
        tmp_path / "m.npz", "--jobs", 0,
    )  # fmt: skip
    assert_one_line_error(result, "--jobs")
    assert not (tmp_path / "m.npz").exists()


@pytest.mark.parametrize("value", ["-1", "large", "nan"])
def test_fit_refuses_a_bad_task_weight(toy, tmp_path, value):
    result = run(
        "fit", toy["csv"], "--states", "x0,x1", "--actions", "u0,u1", "--out",
        tmp_path / "m.npz", "--task-weight", value,
    )  # fmt: skip
    assert_one_line_error(result, "--task-weight", "expected a number >= 0 or 'auto'")
    assert not (tmp_path / "m.npz").exists()


def test_fit_with_the_closed_form_estimator(toy, tmp_path):
    model_path = tmp_path / "closed.npz"
    result = run(
        "fit", toy["csv"], "--states", "x0,x1", "--actions", "u0,u1", "--out", model_path,
        "--n-basis", 8, "--method", "closed_form",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "constraints found: 1" in result.stdout
    model = cclearn.load(model_path)
    assert model.method == "closed_form"
    assert isinstance(model.constraint_, cclearn.ClosedFormConstraint)
    assert model.predict_projection(toy["data"].X[:3]).shape == (3, 2, 2)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_predict_writes_null_space_and_projection(toy, tmp_path, suffix):
    # the model saved by ``cclearn fit`` knows its columns: the outputs are named after
    # the actions u0, u1 (this test read u_ns_0, N_0_0, ... before models had names), and
    # u_ts is written because the CSV holds the actions (tests/test_cli_predict.py has more)
    out = tmp_path / f"prediction{suffix}"
    result = run("predict", toy["model"], toy["csv"], "--states", "x0,x1", "--out", out)
    assert result.returncode == 0, result.stderr
    model = cclearn.load(toy["model"])
    X = toy["data"].X
    if suffix == ".csv":
        names = ["u_ns_u0", "u_ns_u1", "N_u0_u0", "N_u0_u1", "N_u1_u0", "N_u1_u1"]
        (values,) = read_columns(out, names)
        header = out.read_text().splitlines()[0].split(",")
        assert header == names[:2] + ["u_ts_u0", "u_ts_u1"] + names[2:]
        null_space, projection = values[:, :2], values[:, 2:].reshape(N_SAMPLES, 2, 2)
    else:
        with np.load(out, allow_pickle=False) as archive:
            null_space, projection = archive["u_ns"], archive["N"]
    assert_allclose(null_space, model.predict_null_space(X), rtol=1e-12, atol=1e-12)
    assert_allclose(projection, model.predict_projection(X), rtol=1e-12, atol=1e-12)


def test_fit_reads_npz_with_one_matrix_or_several_columns(toy, tmp_path):
    data = toy["data"]
    path = tmp_path / "toy.npz"
    np.savez(path, X=data.X, u0=data.U[:, 0], u1=data.U[:, 1])
    model_path = tmp_path / "model.npz"
    result = run(
        "fit", path, "--states", "X", "--actions", "u0,u1", "--out", model_path, "--n-basis", 8
    )
    assert result.returncode == 0, result.stderr
    # same data, same seed: the same model as fitted from CSV
    assert_allclose(
        cclearn.load(model_path).predict_projection(data.X),
        cclearn.load(toy["model"]).predict_projection(data.X),
        rtol=1e-10,
        atol=1e-10,
    )


def test_missing_data_file(tmp_path):
    result = run("fit", tmp_path / "nope.csv", "--states", "a", "--actions", "b", "--out", "m")
    assert_one_line_error(result, "no such data file", "nope.csv")


def test_missing_model_file(toy, tmp_path):
    result = run(
        "predict", tmp_path / "nope.npz", toy["csv"], "--states", "x0,x1", "--out", "p.csv"
    )
    assert_one_line_error(result, "no model file")


def test_unknown_column(toy, tmp_path):
    result = run(
        "fit", toy["csv"], "--states", "x0,speed", "--actions", "u0,u1", "--out", tmp_path / "m"
    )
    assert_one_line_error(result, "'speed'", "x0, x1, u0, u1")


def test_non_numeric_cell_names_its_line(tmp_path):
    path = tmp_path / "bad.csv"
    write_csv(path, ["x0", "x1", "u0", "u1"], [[0.1, 0.2, 0.3, 0.4]] * 5 + [[0.1, "oops", 0, 0]])
    result = run("fit", path, "--states", "x0,x1", "--actions", "u0,u1", "--out", tmp_path / "m")
    assert_one_line_error(result, f"{path}:7:2: column 'x1'", "'oops' is not a number")


def test_row_with_missing_fields_names_its_line(tmp_path):
    path = tmp_path / "short.csv"
    path.write_text("x0,x1,u0,u1\n0,0,0,0\n0,0,0\n")
    result = run("fit", path, "--states", "x0,x1", "--actions", "u0,u1", "--out", tmp_path / "m")
    assert_one_line_error(result, f"{path}:3: 3 field(s)")


def test_too_few_rows(tmp_path):
    path = tmp_path / "one.csv"
    path.write_text("x0,x1,u0,u1\n0.1,0.2,0.3,0.4\n")
    result = run("fit", path, "--states", "x0,x1", "--actions", "u0,u1", "--out", tmp_path / "m")
    assert_one_line_error(result, "1 data row(s)")


def test_library_value_error_is_one_line(toy, tmp_path):
    # more basis functions than samples: refused by the library
    result = run(
        "fit", toy["csv"], "--states", "x0,x1", "--actions", "u0,u1", "--out", tmp_path / "m",
        "--n-basis", 500,
    )  # fmt: skip
    assert_one_line_error(result)
    assert not (tmp_path / "m").exists()


def test_output_folder_must_exist(toy, tmp_path):
    out = tmp_path / "missing" / "m.npz"
    result = run("fit", toy["csv"], "--states", "x0,x1", "--actions", "u0,u1", "--out", out)
    assert_one_line_error(result, "there is no folder")


def test_kind_selection_is_refused_with_a_reason(toy, tmp_path):
    result = run(
        "fit", toy["csv"], "--states", "x0,x1", "--actions", "u0,u1", "--out", tmp_path / "m",
        "--kind", "selection",
    )  # fmt: skip
    assert_one_line_error(result, "Jacobian")


def test_predict_with_wrong_number_of_states(toy, tmp_path):
    result = run("predict", toy["model"], toy["csv"], "--states", "x0", "--out", tmp_path / "p")
    assert_one_line_error(result, "2 state column(s)")


def test_demo_writes_numbers_and_figures(tmp_path):
    out = tmp_path / "demo"
    result = run("demo", "--trajectories", 5, "--out", out, "--seed", 1)
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "demo.json").read_text())
    assert len(summary["results"]) == 6
    for record in summary["results"]:
        for key in ("nnce", "nppe", "npoe", "fit_seconds"):
            assert isinstance(record[key], float) and math.isfinite(record[key])
        assert record["true_n_constraints"] == 2
    for name in ("errors", "null_space_xz", "null_space_xtheta", "null_space_ztheta"):
        assert (out / f"{name}.png").stat().st_size > 0
    table = result.stdout.splitlines()
    assert table[0].split()[:3] == ["constraint", "method", "S"]
    rows = [line.split() for line in table if line.split()[:1] in (["xz"], ["xtheta"], ["ztheta"])]
    assert [row[1:3] for row in rows] == [["learn", "α"], ["learn", "Λ"]] * 3


# ------------------------------------------------------------------ data files
def test_npz_arrays_of_different_lengths_are_refused(tmp_path):
    path = tmp_path / "ragged.npz"
    np.savez(path, a=np.zeros(3), b=np.zeros(4))
    with pytest.raises(ValueError, match="1-D of equal length"):
        read_columns(path, ["a", "b"])


def test_csv_blank_lines_are_skipped_and_values_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    values = rng.standard_normal((4, 2))
    path = tmp_path / "values.csv"
    write_columns(path, ["a", "b"], values)
    path.write_text(path.read_text() + "\n\n")
    (read,) = read_columns(path, ["b", "a"])
    assert_allclose(read, values[:, ::-1], rtol=0, atol=0)


@pytest.mark.parametrize(
    "args, fragment",
    [
        (("fit",), "Missing argument"),
        (("predict",), "Missing argument"),
        (("fit", "data.csv", "--bogus", "x"), "No such option"),
        (("bogus",), "No such command"),
        (("reproduce", "nope"), "Invalid value"),
    ],
)
def test_usage_errors_are_one_line(args, fragment, tmp_path):
    assert_one_line_error(run(*args, cwd=tmp_path), fragment)
