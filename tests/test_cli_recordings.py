"""``cclearn fit-recording``, and the old recording form of ``cclearn fit`` (--positions ...
--velocity-from-positions), which still works with a deprecation note."""

from __future__ import annotations

import re

import numpy as np
import pytest
from test_cli import assert_one_line_error, run
from test_recordings import NORMAL, REAL, surface_recording, write_recording

import cclearn
from cclearn import recordings
from cclearn._constraints import ConstraintModel

BASE = ("--positions", "x,y,z", "--time", "rosbagTimestamp")
OLD_FORM = (*BASE, "--velocity-from-positions")
STATES = ("--states", "x,y", "--actions", "z,w")
NOTE = "note: `cclearn fit --positions` is deprecated; use `cclearn fit-recording`"


def _fragments(fragment: str | tuple[str, ...]) -> tuple[str, ...]:
    # click words "No such option" differently across versions; the name is checked apart
    return (fragment,) if isinstance(fragment, str) else fragment


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    folder = tmp_path_factory.mktemp("recording")
    t, P = surface_recording(n=1500, noise=5e-4)
    P[700:720] *= -1.0  # a hemisphere flip
    path = folder / "plane.csv"
    write_recording(path, t, P)
    return path


def test_fit_learns_the_surface_and_reports(recording, tmp_path):
    model_path = tmp_path / "surface.npz"
    figure = tmp_path / "surface.png"
    result = run("fit-recording", recording, *BASE, "--out", model_path, "--figure", figure)
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "20  sign flip" in out
    assert "constraints found: 1" in out and "rule: keep a constraint" in out
    angle = float(re.search(r"plane normal: ([0-9.]+) deg", out).group(1))
    assert angle < 1.0
    npoe = float(re.search(r"held-out NPOE .*\): ([0-9.e-]+) \(", out).group(1))
    assert npoe < 0.01
    model = cclearn.load(model_path)
    assert isinstance(model, ConstraintModel) and model.n_constraints_ == 1
    learnt = model.predict_constraint(np.zeros((1, 3)))[0]
    assert recordings.constraint_angle(learnt, NORMAL) < 1.0
    assert figure.read_bytes().startswith(b"\x89PNG")


def test_fixed_number_of_constraints_and_two_files(recording, tmp_path):
    model_path = tmp_path / "m.npz"
    result = run(
        "fit-recording", recording, recording, *BASE, "--out", model_path, "--n-constraints", 2
    )
    assert result.returncode == 0, result.stderr
    assert "constraints found: 2" in result.stdout and "S = 2 given" in result.stdout
    assert "in 2 trajectory(ies)" in result.stdout


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("--time", "rosbagTimestamp"), "Missing option '--positions'"),
        (("--positions", "x,y,z"), "Missing option '--time'"),
        ((*BASE, "--states", "x,y,z"), ("No such option", "--states")),
        ((*BASE, "--kind", "selection"), "Jacobian"),
        ((*BASE, "--positions", "x,x"), "more than once"),
        ((*BASE, "--time-unit", "minutes"), "--time-unit"),
    ],
)
def test_bad_fit_recording_options_are_one_line_errors(recording, tmp_path, args, fragment):
    result = run("fit-recording", recording, *args, "--out", tmp_path / "m.npz")
    assert_one_line_error(result, *_fragments(fragment))
    assert not (tmp_path / "m.npz").exists()


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        ((*STATES, "--figure", "f.png"), ("No such option", "--figure")),
        ((*STATES, "--time", "t"), ("No such option", "--time")),
        (("--actions", "z,w"), "Missing option '--states'"),
        (("--states", "x,y"), "Missing option '--actions'"),
    ],
)
def test_fit_has_no_recording_options(recording, tmp_path, args, fragment):
    result = run("fit", recording, *args, "--out", tmp_path / "m.npz")
    assert_one_line_error(result, *_fragments(fragment))
    assert not (tmp_path / "m.npz").exists()


def test_fit_takes_one_file(recording, tmp_path):
    result = run(
        "fit", recording, recording, "--states", "x", "--actions", "y,z", "--out", tmp_path / "m"
    )
    assert_one_line_error(result, "unexpected extra argument")


def _without_times(text: str) -> str:
    return re.sub(r"[0-9.]+ s\b", "", text)


def test_old_fit_form_runs_fit_recording_with_a_note(recording, tmp_path):
    new = run("fit-recording", recording, *BASE, "--out", tmp_path / "new.npz")
    old = run("fit", recording, *OLD_FORM, "--out", tmp_path / "old.npz")
    assert new.returncode == 0 and old.returncode == 0, old.stderr
    assert old.stderr.strip().splitlines() == [NOTE]
    assert NOTE not in new.stderr
    assert _without_times(old.stdout) == _without_times(new.stdout.replace("new.npz", "old.npz"))
    assert "constraints found: 1" in old.stdout
    projection = cclearn.load(tmp_path / "old.npz").predict_projection(np.zeros((1, 3)))
    expected = cclearn.load(tmp_path / "new.npz").predict_projection(np.zeros((1, 3)))
    np.testing.assert_array_equal(projection, expected)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (
            ("--velocity-from-positions", "--time", "rosbagTimestamp"),
            "Missing option '--positions'",
        ),
        (("--positions", "x,y,z", "--velocity-from-positions"), "Missing option '--time'"),
        ((*OLD_FORM, "--states", "x,y,z"), ("No such option", "--states")),
    ],
)
def test_old_fit_form_errors_are_one_line_after_the_note(recording, tmp_path, args, fragment):
    result = run("fit", recording, *args, "--out", tmp_path / "m.npz")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    note, error = result.stderr.strip().splitlines()
    assert note == NOTE
    assert error.startswith("cclearn: error: ")
    assert all(part in error for part in _fragments(fragment))
    assert not (tmp_path / "m.npz").exists()


def test_malformed_recording_names_the_line(tmp_path):
    t, P = surface_recording(n=40)
    path = tmp_path / "bad.csv"
    write_recording(path, t, P)
    lines = path.read_text().splitlines()
    lines[12] = "1,2"
    path.write_text("\n".join(lines) + "\n")
    result = run("fit-recording", path, *BASE, "--out", tmp_path / "m.npz")
    assert_one_line_error(result, f"{path}:13: 2 field(s)")


def test_unknown_position_column(recording, tmp_path):
    result = run(
        "fit-recording", recording, "--positions", "x,y,q", "--time", "rosbagTimestamp",
        "--out", tmp_path / "m.npz",
    )  # fmt: skip
    assert_one_line_error(result, "'q'", "x.1 or by position as #k")


@pytest.mark.skipif(not REAL.is_file(), reason=f"the real recording is absent: {REAL}")
def test_real_recording(tmp_path):
    result = run("fit-recording", REAL, *BASE, "--out", tmp_path / "real.npz")
    assert result.returncode == 0, result.stderr
    assert "constraints found: 1" in result.stdout
    angle = float(re.search(r"plane normal: ([0-9.]+) deg", result.stdout).group(1))
    assert angle < 10.0
