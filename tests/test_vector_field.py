"""Constraint rows as a vector field, kind="vector_field" (cclearn._kinds.VectorField).

Eq. (11)'s angles θ(x) = W β(x) cannot follow a normal that turns all the way round: on a
sphere the normal map is not the image of any continuous θ(x) (see
:func:`cclearn._kinds.field_direction`). A field v(x) = W f(x), normalised, can; with
linear features it holds the sphere's normal x / ‖x‖ exactly.
"""

import subprocess
import sys

import numpy as np
import pytest
from conftest import outputs_by_thread_count
from numpy.testing import assert_array_equal

import cclearn
from cclearn import (
    ClosedFormConstraint,
    ConstraintModel,
    IdentifiabilityWarning,
    ProjectionLearner,
    metrics,
)
from cclearn._basis import RadialBasis
from cclearn._refine import rbf_smooth_functions
from cclearn._tabular import write_columns
from cclearn.systems import make_point_on_surface


def _sphere(seed, n_trajectories=20):
    train = make_point_on_surface(n_trajectories, 3, "sphere", random_state=seed)
    test = make_point_on_surface(n_trajectories, 3, "sphere", random_state=seed + 1000)
    return train, test


def _fit_command(tmp_path, data) -> list[str]:
    """``cclearn fit`` on ``data`` written as tmp_path/sphere.csv (states x, y, z; actions
    vx, vy, vz), without the options of the test."""
    path = tmp_path / "sphere.csv"
    write_columns(path, ["x", "y", "z", "vx", "vy", "vz"], np.hstack([data.X, data.U]))
    command = [sys.executable, "-m", "cclearn.cli", "fit", str(path), "--states", "x,y,z"]
    return command + ["--actions", "vx,vy,vz"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_field_learns_the_normal_of_a_sphere_where_the_angles_cannot(seed):
    """On the true components (S fixed to 1): the field with linear features recovers
    the normal to rounding, the angles miss it even with them (measured NPPE 0.23–0.45
    here, 0.22–0.78 at 40 trajectories). The rows are fitted with eq. (7): eq. (9)'s task
    terms, on the task variation less its smooth part, pull a turning row a little off
    even on true components (the default "auto" takes them for S = 1 < Q − 1)."""
    train, test = _sphere(seed)
    errors = {}
    for kind in ("vector_field", "state_dependent"):
        model = ConstraintModel(kind, 16, linear_features=True, n_constraints=1,
                                objective="ns", random_state=seed)  # fmt: skip
        model.fit(train.X, train.U_ns, train.U_ts)
        errors[kind] = metrics.nppe(test.N, model.predict_projection(test.X), test.Pi, test.U)
    assert errors["vector_field"] < 1e-12
    assert errors["state_dependent"] > 0.1


def test_field_weights_have_one_row_per_action_dimension_and_start_along_the_start():
    train, _ = _sphere(0)
    model = ConstraintModel("vector_field", 8, n_constraints=2, random_state=0)
    model.fit(train.X, train.U_ns, train.U_ts)
    assert model.weights_.shape == (2, 3, 8)
    rows = model._rows(train.X)
    assert np.allclose(np.einsum("nsq,ntq->nst", rows, rows), np.eye(2), atol=1e-10)


def test_projection_learner_with_a_field_refines_saves_and_loads(tmp_path):
    train, test = _sphere(1)
    model = ProjectionLearner("vector_field", 12, n_constraints=1, random_state=0)
    model.fit(train.X, train.U)
    assert model.refinement_ is not None and model.n_constraints_ == 1
    path = tmp_path / "field.npz"
    model.save(path)
    again = cclearn.load(path)
    assert again.constraint_.kind == "vector_field"
    assert_array_equal(again.predict_projection(test.X), model.predict_projection(test.X))


def test_the_closed_form_has_no_field_kind():
    """The closed form's state-dependent rows are already a field (Φ = β ⊗ I)."""
    train, _ = _sphere(0)
    with pytest.raises(ValueError, match="kind"):
        ClosedFormConstraint("vector_field").fit(train.X, train.U_ns, train.U_ts)


def test_the_command_line_fits_a_field_and_refuses_it_in_closed_form(tmp_path):
    train, _ = _sphere(0, n_trajectories=10)
    base = _fit_command(tmp_path, train) + ["--kind", "vector_field", "--n-basis", "8"]
    run = subprocess.run(base + ["--out", str(tmp_path / "m.npz")], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert cclearn.load(tmp_path / "m.npz").kind == "vector_field"
    run = subprocess.run(
        base + ["--method", "closed_form", "--out", str(tmp_path / "c.npz")],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == [
        "cclearn: error: kind must be one of 'state_dependent', 'state_independent', "
        "'selection'; got 'vector_field'."
    ]
    assert not (tmp_path / "c.npz").exists()


@pytest.mark.parametrize("seed", [0, 2, 3])
def test_affine_field_rows_refined_against_a_rich_basis_find_the_sphere_from_u_alone(seed):
    """The recipe of benchmarks/sphere_kinds.py (measured on 30 trajectories, seeds 0–4:
    S = 1 in 5 of 5, NPPE 1.7e-4–5e-3; with step 1's basis, NPPE median 0.29)."""
    train, test = _sphere(seed, n_trajectories=30)
    model = ProjectionLearner(
        linear_features=True,
        refine="rank",
        refine_basis=200,
        task_weight="auto",
        constraint=ConstraintModel("vector_field", 1, linear_features=True),
        random_state=seed,
    ).fit(train.X, train.U)
    assert model.n_constraints_ == 1
    assert model.refinement_["smooth_basis"] == 200
    assert metrics.nppe(test.N, model.predict_projection(test.X), test.Pi, test.U) < 0.01


def test_refine_basis_leaves_step_1_as_it_was_and_is_validated(tmp_path):
    train, test = _sphere(1, n_trajectories=10)
    options = dict(n_basis=8, n_constraints=1, random_state=0)
    plain = ProjectionLearner(refine=False, **options).fit(train.X, train.U)
    model = ProjectionLearner(refine_basis=30, **options).fit(train.X, train.U)
    assert_array_equal(model.null_space_.weights_, plain.null_space_.weights_)
    assert model.refinement_["smooth_basis"] == 30
    model.save(tmp_path / "m.npz")
    again = cclearn.load(tmp_path / "m.npz")
    assert again.refine_basis == 30
    assert_array_equal(again.predict_projection(test.X), model.predict_projection(test.X))
    for bad in (0, -3, 2.5, "many", True):
        with pytest.raises(ValueError, match="refine_basis"):
            ProjectionLearner(refine_basis=bad, **options).fit(train.X, train.U)


def test_rbf_smooth_functions_are_orthonormal_and_keep_every_direction():
    train, _ = _sphere(0, n_trajectories=40)
    smooth = rbf_smooth_functions(train.X, 200, True, 0)
    assert np.allclose(smooth.T @ smooth, np.eye(smooth.shape[1]), atol=1e-10)
    # x itself (a linear feature) lies in the span
    assert np.allclose(smooth @ (smooth.T @ train.X), train.X, atol=1e-8)
    # at the usual width 200 RBFs span far fewer directions; the narrower kernels keep all
    wide = RadialBasis(200, linear_features=True)
    wide.fit(train.X, np.random.default_rng(0))
    values = np.linalg.svd(wide.transform(train.X), compute_uv=False)
    assert np.sum(values > 1e-10 * values[0]) < 180
    assert smooth.shape[1] == 203


_THREAD_SCRIPT = """
import sys
from cclearn import ConstraintModel, ProjectionLearner
from cclearn.systems import make_point_on_surface
data = make_point_on_surface(15, 3, "sphere", random_state=2)
model = ProjectionLearner(
    linear_features=True, task_weight="auto", refine="rank", refine_basis=60,
    constraint=ConstraintModel("vector_field", 1, linear_features=True), random_state=4,
).fit(data.X, data.U)
sys.stdout.write(str(model.n_constraints_) + model.predict_projection(data.X).tobytes().hex())
"""


def test_the_sphere_recipe_gives_the_same_model_whatever_the_thread_count():
    outputs = outputs_by_thread_count(_THREAD_SCRIPT)
    assert outputs[0] == outputs[1] and outputs[0][:1].isdigit()


def test_the_command_line_runs_the_sphere_recipe_as_the_python_one(tmp_path):
    train, test = _sphere(2, n_trajectories=15)
    command = _fit_command(tmp_path, train) + ["--kind", "vector_field", "--constraint-basis", "1"]
    command += ["--linear-features", "--refine", "rank", "--task-weight", "auto"]
    command += ["--refine-basis", "60", "--seed", "4", "--out", str(tmp_path / "m.npz")]
    run = subprocess.run(command, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    saved = cclearn.load(tmp_path / "m.npz")
    model = ProjectionLearner(
        linear_features=True,
        task_weight="auto",
        refine="rank",
        refine_basis=60,
        constraint=ConstraintModel("vector_field", 1, linear_features=True),
        random_state=4,
    ).fit(train.X, train.U)
    assert saved.refinement_["smooth_basis"] == 60 and saved.constraint_.linear_features
    assert saved.n_constraints_ == model.n_constraints_
    assert_array_equal(saved.predict_projection(test.X), model.predict_projection(test.X))


def test_a_refinement_basis_without_a_refinement_is_refused(tmp_path):
    train, _ = _sphere(0, n_trajectories=5)
    with pytest.raises(ValueError, match="refine_basis=30 is the refinement's basis"):
        ProjectionLearner(n_basis=4, refine=False, refine_basis=30).fit(train.X, train.U)
    with pytest.raises(ValueError, match="does not refine"):  # the closed form is not refined
        ProjectionLearner(n_basis=4, method="closed_form", refine_basis=30).fit(train.X, train.U)
    base = _fit_command(tmp_path, train)
    base += ["--refine-basis", "30", "--out", str(tmp_path / "m.npz")]
    for extra in (["--refine", "off"], ["--no-task-part"]):
        run = subprocess.run(base + extra, capture_output=True, text=True)
        assert run.returncode == 2, run.stderr
        assert len(run.stderr.strip().splitlines()) == 1 and "refine" in run.stderr
        assert not (tmp_path / "m.npz").exists()


def test_refine_removal_is_recorded_saved_and_validated(tmp_path):
    train, test = _sphere(0, n_trajectories=10)
    options = dict(
        n_basis=8,
        linear_features=True,
        refine="rank",
        refine_basis=30,
        constraint=ConstraintModel("vector_field", 1, linear_features=True),
        random_state=0,
    )
    model = ProjectionLearner(refine_removal=0.01, **options).fit(train.X, train.U)
    assert model.refinement_["removal"] == 0.01
    # the plain rule drops the row here (a row tilted into null-space motion, which μ
    # mends), and says that its rule was undecided
    with pytest.warns(IdentifiabilityWarning, match="rank rule undecided"):
        plain = ProjectionLearner(**options).fit(train.X, train.U)
    assert "removal" not in plain.refinement_ and plain.n_constraints_ == 0
    assert model.n_constraints_ == 1
    model.save(tmp_path / "m.npz")
    again = cclearn.load(tmp_path / "m.npz")
    assert again.refine_removal == 0.01
    assert_array_equal(again.predict_projection(test.X), model.predict_projection(test.X))
    for bad in (-0.1, float("nan"), "some"):
        with pytest.raises(ValueError, match="refine_removal"):
            ProjectionLearner(refine_removal=bad, **options).fit(train.X, train.U)
    # only the refinement's choice of S uses it: refused where S is not chosen so
    for other in (dict(refine=True), dict(refine="auto"), dict(n_constraints=1)):
        fixed = {**options, **other}
        if "n_constraints" in other:
            fixed["constraint"] = ConstraintModel(
                "vector_field", 1, linear_features=True, n_constraints=1
            )
            del fixed["n_constraints"]
        with pytest.raises(ValueError, match="refine_removal=0.01 weighs the motion"):
            ProjectionLearner(refine_removal=0.01, **fixed).fit(train.X, train.U)


def test_the_command_line_passes_refine_removal_and_refuses_it_without_rank(tmp_path):
    train, _ = _sphere(0, n_trajectories=10)
    base = _fit_command(tmp_path, train) + ["--n-basis", "8", "--out", str(tmp_path / "m.npz")]
    recipe = ["--kind", "vector_field", "--linear-features", "--constraint-basis", "1"]
    recipe += ["--refine", "rank", "--refine-basis", "30", "--refine-removal", "0.01"]
    run = subprocess.run(base + recipe, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert cclearn.load(tmp_path / "m.npz").refinement_["removal"] == 0.01
    for extra in (["--refine-removal", "0.01"], ["--no-task-part", "--refine-removal", "1"]):
        run = subprocess.run(base + extra, capture_output=True, text=True)
        assert run.returncode == 2, run.stderr
        assert len(run.stderr.strip().splitlines()) == 1 and "refine" in run.stderr
    run = subprocess.run(base + ["--refine-removal", "-1"], capture_output=True, text=True)
    assert run.returncode == 2 and "Traceback" not in run.stderr
