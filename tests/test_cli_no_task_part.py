"""``cclearn fit`` on actions without a task part (b = 0): the identifiability warning as
one line, and the ``--no-task-part`` mode that fits the constraint to the actions."""

import subprocess
import sys

import numpy as np
import pytest

import cclearn
from cclearn._tabular import write_columns
from cclearn.metrics import subspace_distance
from cclearn.systems import make_point_on_surface

COLUMNS = ["x", "y", "z", "vx", "vy", "vz"]


@pytest.fixture(scope="module")
def b0(tmp_path_factory):
    data = make_point_on_surface(30, 3, "plane", n_constraints=1, task="none", random_state=0)
    path = tmp_path_factory.mktemp("b0") / "b0.csv"
    write_columns(path, COLUMNS, np.hstack([data.X, data.U]))
    return path, data


def _fit(path, out, *extra):
    return subprocess.run(
        [sys.executable, "-m", "cclearn.cli", "fit", str(path), "--states", "x,y,z"]
        + ["--actions", "vx,vy,vz", "--kind", "state_independent", "--out", str(out)]
        + list(extra),
        capture_output=True,
        text=True,
    )


def test_b0_data_without_the_mode_warn_in_one_line_that_names_the_mode(b0, tmp_path):
    run = _fit(b0[0], tmp_path / "m.npz")
    assert run.returncode == 0
    assert "constraints found: 0" in run.stdout
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cclearn: warning: S is not identifiable")
    assert "--no-task-part" in lines[0]


@pytest.mark.parametrize(
    ("method", "model_class"),
    [("iterative", "ConstraintModel"), ("closed_form", "ClosedFormConstraint")],
)
def test_no_task_part_fits_the_constraint_to_the_actions(b0, tmp_path, method, model_class):
    path, data = b0
    run = _fit(path, tmp_path / "m.npz", "--no-task-part", "--method", method)
    assert run.returncode == 0, run.stderr
    assert "constraints found: 1" in run.stdout and "b = 0" in run.stdout
    assert run.stderr == ""
    model = cclearn.load(tmp_path / "m.npz")
    assert type(model).__name__ == model_class
    assert list(model.feature_names_in_) == ["x", "y", "z"]
    # the rule printed is the one that chose S, and it is saved with the model
    assert "rises by at most" in model.rank_rule_
    assert model.rank_rule_ in run.stdout
    rows = model.predict_constraint(data.X[:5])
    assert np.max(subspace_distance(data.A[:5], rows)) < 1e-6


def test_tol_must_be_positive(b0, tmp_path):
    run = _fit(b0[0], tmp_path / "m.npz", "--no-task-part", "--tol", "0")
    assert run.returncode == 2
    assert len(run.stderr.strip().splitlines()) == 1 and "--tol" in run.stderr
