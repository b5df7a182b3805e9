"""Curved-surface recordings (issue 10, must-have 1): the simulator, the quadric check, and
the held-out rule that chooses S = 1 for a finger on a flat or curved surface."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from test_cli import run

import cclearn
from cclearn import recordings
from cclearn._step2 import IdentifiabilityWarning
from cclearn.recordings._surface import _median_angle
from cclearn.systems import RECORDING_STROKES, RECORDING_SURFACES, make_surface_recording
from cclearn.systems.recording import _chart_to_surface, _local_normals


def _load(data, tmp_path, name="rec.csv"):
    path = data.write_csv(tmp_path / name)
    return recordings.load_recording(path, time="time_ns", trajectory="trajectory")


# --- the simulator -------------------------------------------------------------------------


@pytest.mark.parametrize("surface", RECORDING_SURFACES)
def test_normals_are_orthogonal_to_finite_difference_tangents(surface):
    rng = np.random.default_rng(3)
    chart = rng.uniform(-0.12, 0.12, size=(50, 2))
    h = 1e-6
    normals = _local_normals(surface, _chart_to_surface(surface, chart, 0.25), 0.25)
    assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)
    for step in (np.array([h, 0.0]), np.array([0.0, h])):
        tangent = (
            _chart_to_surface(surface, chart + step, 0.25)
            - _chart_to_surface(surface, chart - step, 0.25)
        ) / (2 * h)
        tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
        assert np.max(np.abs(np.sum(normals * tangent, axis=1))) < 1e-7


def test_simulated_recording_is_on_the_surface_with_its_glitches():
    data = make_surface_recording("saddle", "free", random_state=4, flips_per_minute=20.0)
    again = make_surface_recording("saddle", "free", random_state=4, flips_per_minute=20.0)
    assert_allclose(data.positions, again.positions)  # seeded
    assert data.positions.shape == data.true_positions.shape == (data.time.size, 3)
    # the true motion is tangent: n(p)ᵀ ṗ = 0 up to the finite difference's error
    same = np.diff(data.trajectory) == 0
    velocity = np.diff(data.true_positions, axis=0)[same]
    middle = 0.5 * (data.true_positions[1:] + data.true_positions[:-1])[same]
    along = np.sum(data.normals(middle) * velocity, axis=1) / np.linalg.norm(velocity, axis=1)
    assert np.max(np.abs(along)) < 1e-3
    assert data.flipped.any() and np.isnan(data.positions).any()
    assert data.time.size < 6 * 600  # dropped rows
    flipped = data.flipped & ~np.isnan(data.positions).any(axis=1)
    assert_allclose(data.positions[flipped], -data.true_positions[flipped], atol=0.02)
    with pytest.raises(ValueError, match="surface"):
        make_surface_recording("torus")
    with pytest.raises(ValueError, match="extent"):
        make_surface_recording("sphere", extent=0.3, radius=0.2)
    with pytest.raises(ValueError, match="dropout"):
        make_surface_recording(dropout=0.7)


def test_simulated_recording_loads_with_its_glitches_repaired(tmp_path):
    data = make_surface_recording("sphere", "circles", random_state=1, flips_per_minute=10.0)
    recording = _load(data, tmp_path)
    reasons = recording.report.lines()
    assert any("sign flip" in line for line in reasons)
    assert any("missing or NaN" in line for line in reasons)
    assert len(np.unique(recording.trajectory)) == 6
    assert recording.X.shape[0] > 0.95 * data.time.size


# --- the quadric -----------------------------------------------------------------------------


def test_quadric_recovers_a_paraboloid_and_its_normals():
    # a grid symmetric about the vertex: the total-least-squares plane is the tangent plane
    # there, so the principal frame is the paraboloid's own and the fit is exact
    a, b = (g.ravel() for g in np.meshgrid(np.linspace(-0.2, 0.2, 21), np.linspace(-0.2, 0.2, 21)))
    P = np.column_stack([a, b, 0.8 * a**2 - 0.3 * a * b + 0.5 * b**2])
    quadric = recordings.fit_quadric(P)
    assert quadric.rms < 1e-12
    gradient = np.column_stack([-(1.6 * a - 0.3 * b), -(-0.3 * a + 1.0 * b), np.ones(a.size)])
    truth = gradient / np.linalg.norm(gradient, axis=1, keepdims=True)
    cosines = np.abs(np.sum(quadric.normals(P) * truth, axis=1))
    assert np.min(cosines) > 1 - 1e-10
    grid = quadric.surface(np.zeros((2, 2)), np.zeros((2, 2)))
    assert grid.shape == (2, 2, 3)
    with pytest.raises(ValueError, match="line"):
        recordings.fit_quadric(np.column_stack([a, 2 * a, 3 * a]))
    with pytest.raises(ValueError, match="3 columns"):
        recordings.fit_quadric(P[:, :2])


def test_quadric_follows_a_sphere_where_the_plane_cannot(tmp_path):
    data = make_surface_recording("sphere", "circles", random_state=2)
    truth = data.normals(data.true_positions)
    quadric = recordings.fit_quadric(data.true_positions)
    normal = recordings.plane_normal(data.true_positions)[0]
    quadric_off = np.degrees(
        np.arccos(np.abs(np.sum(quadric.normals(data.true_positions) * truth, axis=1)))
    )
    plane_off = np.degrees(np.arccos(np.abs(truth @ normal)))
    assert np.median(quadric_off) < 1.0 < 10.0 < np.median(plane_off)


# --- the rule for S --------------------------------------------------------------------------


@pytest.mark.parametrize("surface", RECORDING_SURFACES)
@pytest.mark.parametrize("strokes", RECORDING_STROKES)
def test_heldout_rule_finds_one_constraint_and_the_true_normals(surface, strokes, tmp_path):
    data = make_surface_recording(surface, strokes, random_state=0)
    recording = _load(data, tmp_path)
    fit = recordings.fit_surface(
        recording.X, recording.U, kind="state_dependent", groups=recording.trajectory
    )
    assert fit.n_constraints == 1, fit.rule
    assert fit.heldout_shares[0] < 0.3 and fit.heldout_shares[1] > 1.0
    true_angle = _median_angle(fit.model, recording.X, data.normals(recording.X))
    assert true_angle < 2.0


def test_noise_rule_takes_slow_free_motion_for_constraints_and_heldout_does_not(tmp_path):
    # the regression this rule fixes: raw-difference noise overstates the noise left in the
    # smoothed velocities, so slow strokes fall under 10 N σ² along every direction
    data = make_surface_recording("plane", "free", random_state=1)
    recording = _load(data, tmp_path)
    sigma = recording.report.difference_noise
    old = recordings.fit_surface(recording.X, recording.U, sigma, rule="noise")
    new = recordings.fit_surface(recording.X, recording.U, groups=recording.trajectory)
    assert old.n_constraints == 3
    assert new.n_constraints == 1


def test_heldout_rule_finds_no_constraint_in_free_3d_motion():
    rng = np.random.default_rng(5)
    t = np.arange(0, 30, 0.02)
    frequencies = rng.uniform(0.1, 0.4, size=(3, 3))
    phases = rng.uniform(0, 2 * np.pi, size=(3, 3))
    X = np.stack(
        [
            np.sin(2 * np.pi * f * t[:, None] + p).sum(axis=1)
            for f, p in zip(frequencies, phases, strict=True)
        ],
        axis=1,
    )
    U = np.gradient(X, t, axis=0) + rng.normal(0, 0.01, size=X.shape)
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)  # a clear case: no warning
        fit = recordings.fit_surface(X, U)
    assert fit.n_constraints == 0
    assert np.all(fit.heldout_shares > 0.5)


def test_thin_margin_is_a_warning_and_options_are_checked(tmp_path):
    data = make_surface_recording("sphere", "free", random_state=3)
    recording = _load(data, tmp_path)
    X, U = recording.X, recording.U
    first = recordings.fit_surface(X, U, groups=recording.trajectory)
    assert not first.uncertain
    with pytest.warns(IdentifiabilityWarning, match="thin margin"):
        thin = recordings.fit_surface(
            X, U, groups=recording.trajectory, share=1.2 * first.heldout_shares[0]
        )
    assert thin.uncertain
    for bad, match in (
        ({"share": 0.0}, "share"),
        ({"share": 1.5}, "share"),
        ({"n_folds": 1}, "n_folds"),
        ({"groups": np.zeros(3)}, "groups"),
    ):
        with pytest.raises(ValueError, match=match):
            recordings.fit_surface(X, U, **bad)


def test_folds_fall_back_to_blocks_with_few_trajectories(tmp_path):
    data = make_surface_recording("cylinder", "circles", n_trajectories=2, random_state=0)
    recording = _load(data, tmp_path)
    fit = recordings.fit_surface(recording.X, recording.U, groups=recording.trajectory)
    assert fit.n_constraints == 1 and "consecutive blocks" in fit.rule
    many = make_surface_recording("cylinder", "circles", n_trajectories=3, random_state=0)
    recording = _load(many, tmp_path, "many.csv")
    fit = recordings.fit_surface(recording.X, recording.U, groups=recording.trajectory)
    assert "whole trajectories" in fit.rule


def test_validate_surface_reports_the_quadric_angle(tmp_path):
    data = make_surface_recording("saddle", "circles", random_state=1)
    recording = _load(data, tmp_path)
    check = recordings.validate_surface(recording, kind="state_dependent")
    assert check.fit.n_constraints == 1
    assert check.quadric_angle < 3.0 < 10.0 < check.angle
    constant = recordings.validate_surface(recording)
    assert constant.fit.n_constraints == 1 and constant.quadric_angle > 10.0


def test_fit_recording_prints_quadric_angle_and_draws_it(tmp_path):
    data = make_surface_recording("sphere", "circles", random_state=1)
    path = data.write_csv(tmp_path / "sphere.csv")
    model_path, figure = tmp_path / "sphere.npz", tmp_path / "sphere.png"
    result = run(
        "fit-recording", path, "--positions", "x,y,z", "--time", "time_ns", "--trajectory",
        "trajectory", "--kind", "state_dependent", "--out", model_path, "--figure", figure,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "constraints found: 1" in result.stdout and "held-out share" in result.stdout
    quadric = float(re.search(r"its normals ([0-9.]+) deg", result.stdout).group(1))
    plane = float(re.search(r"plane normal: ([0-9.]+) deg", result.stdout).group(1))
    assert quadric < 3.0 < 10.0 < plane
    assert figure.read_bytes().startswith(b"\x89PNG")
    model = cclearn.load(model_path)
    assert model.n_constraints_ == 1
    noise = run(
        "fit-recording", path, "--positions", "x,y,z", "--time", "time_ns", "--trajectory",
        "trajectory", "--rule", "noise", "--out", tmp_path / "noise.npz",
    )  # fmt: skip
    assert noise.returncode == 0, noise.stderr
    assert "N sigma^2" in noise.stdout


def test_heldout_rule_leaves_the_callers_arrays_alone(tmp_path):
    data = make_surface_recording("plane", "circles", random_state=2)
    recording = _load(data, tmp_path)
    X, U = recording.X.copy(), recording.U.copy()
    groups = recording.trajectory.copy()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        recordings.fit_surface(X, U, groups=groups)
    assert_allclose(X, recording.X)
    assert_allclose(U, recording.U)
    assert (groups == recording.trajectory).all()


def test_surfaces_experiment_end_to_end(tmp_path):
    import json

    from cclearn.experiments import EXPERIMENTS, surfaces

    assert EXPERIMENTS["surfaces"] is surfaces.run
    # trials 0 and 1: the plane, circles, at the default and the noisy tracker level
    surfaces.run(tmp_path, trials=2, jobs=1, progress=False)
    content = json.loads((tmp_path / "surfaces.json").read_text())
    assert [(t["surface"], t["noise"]) for t in content["trials"]] == [
        ("plane", "default"),
        ("plane", "noisy"),
    ]
    summary = content["summary"]
    for label in ("state-dependent, held-out rule", "constant, held-out rule"):
        assert summary[label]["all"]["s_right"] == 2
    assert summary["constant, held-out rule"]["all"]["true_angle"]["max"] < 1.0
    assert summary["state-dependent, held-out rule"]["all"]["true_angle"]["max"] < 5.0
    # the noise-tied rule takes the noisy recording's slow motion for constraints
    assert content["trials"][1]["constant, noise rule"]["n_constraints"] == 3
    assert "| constant, held-out rule | all | 2/2 |" in (tmp_path / "surfaces.md").read_text()
    assert (tmp_path / "surfaces.png").read_bytes().startswith(b"\x89PNG")


def test_median_angle_is_constraint_angle_per_sample(tmp_path):
    # the vectorised median agrees with constraint_angle sample by sample, for one and two
    # state-dependent rows and for a constant model
    data = make_surface_recording("saddle", "free", random_state=2)
    recording = _load(data, tmp_path)
    X, truth = recording.X[:300], data.normals(recording.X[:300])
    for kind, S in (("state_dependent", 1), ("state_dependent", 2), ("state_independent", 1)):
        fit = recordings.fit_surface(X, recording.U[:300], kind=kind, n_constraints=S)
        rows = fit.model.predict_constraint(X if kind == "state_dependent" else X[:1])
        rows = np.broadcast_to(rows, (len(X),) + rows.shape[1:])
        expected = np.median(
            [recordings.constraint_angle(r, n) for r, n in zip(rows, truth, strict=True)]
        )
        assert_allclose(_median_angle(fit.model, X, truth), expected, rtol=1e-9, atol=1e-9)
