"""Every failure of the command line is one clear line (issue 10, must-have 3).

Each test pins one of the reported failures: a file that is not a model, a reader that
closes stdout early, a bad cell without its file position, a file with another delimiter
or comment lines, and a long fit without a word of progress.
"""

from __future__ import annotations

import csv
import os
import pty
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from test_cli import assert_one_line_error, run, write_csv
from test_recordings import surface_recording, write_recording

import cclearn
from cclearn.systems import make_toy

HEADER = ["x0", "x1", "u0", "u1"]
FIT = ("--states", "x0,x1", "--actions", "u0,u1", "--n-basis", "16")


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """The toy data as CSV and the model ``cclearn fit`` learns from it."""
    folder = tmp_path_factory.mktemp("toy")
    data = make_toy(60, random_state=0)
    path = folder / "toy.csv"
    write_csv(path, HEADER, np.hstack([data.X, data.U]).tolist())
    model = folder / "model.npz"
    fitted = run("fit", path, *FIT, "--out", model)
    assert fitted.returncode == 0, fitted.stderr
    return {"data": data, "csv": path, "model": model, "rows": path.read_text().splitlines()}


# ------------------------------------------------------------- not a model
def _not_models(folder, toy) -> dict:
    """Files a user may pass as MODEL by mistake, and what the message must say of each."""
    np.save(folder / "states.npy", toy["data"].X)
    np.savez(folder / "data.npz", X=toy["data"].X)
    (folder / "empty.npz").write_bytes(b"")
    (folder / "folder.npz").mkdir()
    return {
        "states.npy": "a NumPy .npy array",
        "toy.csv": "text",
        "data.npz": "an .npz archive of arrays X",
        "empty.npz": "an empty file",
        "folder.npz": "a directory",
    }


@pytest.fixture(scope="module")
def not_models(toy, tmp_path_factory):
    folder = tmp_path_factory.mktemp("not_models")
    (folder / "toy.csv").write_text(toy["csv"].read_text())
    return folder, _not_models(folder, toy)


@pytest.mark.parametrize("name", ["states.npy", "toy.csv", "data.npz", "empty.npz", "folder.npz"])
def test_load_says_a_file_is_not_a_model_and_what_it_is(not_models, name):
    folder, found = not_models
    with pytest.raises(ValueError) as info:
        cclearn.load(folder / name)
    message = str(info.value)
    assert message.startswith(f"{folder / name}: not a cclearn model (")
    assert found[name] in message
    assert "pickle" not in message.lower()


@pytest.mark.parametrize("name", ["states.npy", "toy.csv", "data.npz", "empty.npz", "folder.npz"])
def test_predict_on_a_file_that_is_not_a_model(not_models, toy, tmp_path, name):
    folder, found = not_models
    out = tmp_path / "p.csv"
    result = run("predict", folder / name, toy["csv"], "--states", "x0,x1", "--out", out)
    assert_one_line_error(result, "not a cclearn model", found[name], name)
    assert "pickle" not in result.stderr.lower()
    assert not out.exists()


def test_a_missing_model_is_still_reported_as_missing(tmp_path):
    with pytest.raises(ValueError, match="no model file at"):
        cclearn.load(tmp_path / "nope.npz")


# ------------------------------------------------------------- broken pipe
def _popen(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "cclearn.cli", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _assert_quiet_success(process: subprocess.Popen) -> None:
    stderr = process.stderr.read()
    process.stderr.close()
    assert process.wait(timeout=120) == 0, stderr
    assert stderr == ""


def test_fit_with_stdout_closed_before_the_first_line(toy, tmp_path):
    model = tmp_path / "m.npz"
    process = _popen("fit", toy["csv"], *FIT, "--out", model)
    process.stdout.close()  # every line the command prints meets a broken pipe
    _assert_quiet_success(process)
    assert cclearn.load(model).n_constraints_ == 1


def test_fit_recording_with_stdout_closed_after_one_line(tmp_path):
    """``cclearn fit-recording ... | head -1``: the first line is read, the model still saved."""
    t, P = surface_recording(n=600, noise=5e-4)
    path = tmp_path / "plane.csv"
    write_recording(path, t, P)
    model = tmp_path / "surface.npz"
    process = _popen(
        "fit-recording", path, "--positions", "x,y,z", "--time", "rosbagTimestamp",
        "--out", model,
    )  # fmt: skip
    assert process.stdout.readline() == "cleaning:\n"
    process.stdout.close()
    _assert_quiet_success(process)
    assert cclearn.load(model).n_constraints_ == 1


def test_predict_with_stdout_closed(toy, tmp_path):
    out = tmp_path / "p.csv"
    process = _popen("predict", toy["model"], toy["csv"], "--states", "x0,x1", "--out", out)
    process.stdout.close()
    _assert_quiet_success(process)
    assert len(out.read_text().splitlines()) == 61


# ------------------------------------------------------------- bad cells
@pytest.mark.parametrize(
    ("cell", "says"),
    [
        ("nan", "'nan' is not a finite number"),
        ("-inf", "'-inf' is not a finite number"),
        ("", "the cell is empty"),
        ("oops", "'oops' is not a number"),
    ],
)
@pytest.mark.parametrize("command", ["fit", "predict"])
def test_a_bad_cell_is_named_by_file_line_and_column(toy, tmp_path, cell, says, command):
    lines = list(toy["rows"])
    fields = lines[6].split(",")
    fields[1] = cell
    lines[6] = ",".join(fields)
    # two comment lines and a blank line, counted in the line number (7 + 3 = 10)
    lines[2:2] = ["# recorded on the bench", "", "   # a second comment"]
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n")
    if command == "fit":
        result = run("fit", path, *FIT, "--out", tmp_path / "m.npz")
    else:
        result = run("predict", toy["model"], path, "--states", "x0,x1", "--out", tmp_path / "p")
    assert_one_line_error(result, f"{path}:10:2: column 'x1' (column 2): {says}")
    assert "(first:" not in result.stderr  # the 0-based sample index of the old message


def test_a_bad_cell_in_a_quoted_multiline_header_counts_physical_lines(tmp_path):
    path = tmp_path / "quoted.csv"
    path.write_text('"x0","x\n1","u0","u1"\n1,2,3,4\n1,nan,3,4\n')
    result = run("fit", path, "--states", "x0,#2", "--actions", "u0,u1", "--out", tmp_path / "m")
    assert_one_line_error(result, f"{path}:4:2: column 'x\\n1' (column 2)", "'nan'")


def test_recordings_still_read_missing_cells_as_dropped_readings(tmp_path):
    t, P = surface_recording(n=600, noise=5e-4)
    path = tmp_path / "gaps.csv"
    write_recording(path, t, P)
    lines = path.read_text().splitlines()
    for k in (50, 51, 300):
        fields = lines[k].split(",")
        fields[2] = "nan" if k == 300 else ""
        lines[k] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    result = run(
        "fit-recording", path, "--positions", "x,y,z", "--time", "rosbagTimestamp",
        "--out", tmp_path / "m.npz",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "3  missing or NaN value" in result.stdout, result.stdout


# ------------------------------------------------------------- delimiters and comments
def _rewrite(toy, folder, name: str, delimiter: str, comments: bool = False):
    path = folder / name
    with open(path, "w", newline="") as stream:
        if comments:
            stream.write("# exported by the logger\n  # units: m, m/s\n")
        writer = csv.writer(stream, delimiter=delimiter)
        writer.writerow(HEADER)
        for k, line in enumerate(toy["rows"][1:]):
            if comments and k == 30:
                stream.write("# a comment between samples\n")
            writer.writerow(line.split(","))
    return path


@pytest.mark.parametrize(
    ("delimiter", "comments", "given"),
    [(";", False, None), ("\t", False, None), (";", True, None), (",", True, None),
     ("\t", True, "tab"), (";", False, ";")],
)  # fmt: skip
def test_fit_reads_semicolons_tabs_and_comment_lines(toy, tmp_path, delimiter, comments, given):
    path = _rewrite(toy, tmp_path, "data.txt", delimiter, comments)
    option = ("--delimiter", given) if given else ()
    model = tmp_path / "m.npz"
    result = run("fit", path, *FIT, *option, "--out", model)
    assert result.returncode == 0, result.stderr
    X = toy["data"].X
    assert_array_equal(
        cclearn.load(model).predict_projection(X),
        cclearn.load(toy["model"]).predict_projection(X),
    )


def test_predict_reads_a_semicolon_file(toy, tmp_path):
    path = _rewrite(toy, tmp_path, "data.csv", ";", comments=True)
    result = run("predict", toy["model"], path, "--states", "x0,x1", "--out", tmp_path / "p.csv")
    assert result.returncode == 0, result.stderr
    assert "wrote 60 rows" in result.stdout


def test_fit_recording_reads_a_semicolon_file_with_comments(tmp_path):
    t, P = surface_recording(n=600, noise=5e-4)
    comma = tmp_path / "comma.csv"
    write_recording(comma, t, P)
    semi = tmp_path / "semi.csv"
    semi.write_text("# a bench recording\n" + comma.read_text().replace(",", ";"))
    base = ("--positions", "x,y,z", "--time", "rosbagTimestamp")
    results = [
        run("fit-recording", comma, *base, "--out", tmp_path / "a.npz"),
        run("fit-recording", semi, *base, "--out", tmp_path / "b.npz", "--delimiter", ";"),
        run("fit-recording", semi, *base, "--out", tmp_path / "c.npz"),
    ]
    for result in results:
        assert result.returncode == 0, result.stderr
    expected = cclearn.load(tmp_path / "a.npz").predict_projection(np.zeros((1, 3)))
    for name in ("b.npz", "c.npz"):
        assert_array_equal(
            cclearn.load(tmp_path / name).predict_projection(np.zeros((1, 3))), expected
        )


def test_quoted_fields_keep_working(tmp_path):
    path = tmp_path / "quoted.csv"
    rows = [[f"{0.1 * k}", f"{0.2 * k}"] for k in range(5)]
    with open(path, "w", newline="") as stream:
        writer = csv.writer(stream, delimiter=";", quoting=csv.QUOTE_ALL)
        writer.writerow(["x;0", "u,0"])
        writer.writerows(rows)
    from cclearn._tabular import read_columns

    (table,) = read_columns(path, ["x;0", "u,0"])
    assert_array_equal(table, np.array(rows, dtype=float))


def test_a_header_with_several_delimiters_asks_for_the_option(tmp_path):
    path = tmp_path / "mixed.csv"
    path.write_text("x0;x1,u0;u1\n1;2,3;4\n")
    result = run("fit", path, *FIT, "--out", tmp_path / "m.npz")
    assert_one_line_error(result, f"{path}:1:", "--delimiter")


@pytest.mark.parametrize("given", ["::", "x", ""])
def test_a_bad_delimiter_option_is_one_line(toy, tmp_path, given):
    result = run("fit", toy["csv"], *FIT, "--delimiter", given, "--out", tmp_path / "m.npz")
    assert_one_line_error(result, "--delimiter must be ',', ';' or 'tab'")


# ------------------------------------------------------------- progress
STEPS = ("step 1", "step 2", "refinement")


@pytest.fixture(scope="module")
def long_csv(tmp_path_factory):
    """Data of 20,001 rows, one more than a fit reports its steps for."""
    data = make_toy(20_001, random_state=0)
    path = tmp_path_factory.mktemp("long") / "big.csv"
    write_csv(path, HEADER, np.hstack([data.X, data.U]).tolist())
    return path


def test_a_long_fit_reports_its_steps_and_quiet_silences_them(long_csv, tmp_path):
    path = long_csv
    loud = run("fit", path, *FIT, "--out", tmp_path / "a.npz")
    assert loud.returncode == 0, loud.stderr
    lines = loud.stderr.strip().splitlines()
    for step in STEPS:
        assert any(step in line for line in lines), loud.stderr
    assert all(line.startswith("[") and " s] " in line for line in lines), loud.stderr
    quiet = run("fit", path, *FIT, "--out", tmp_path / "b.npz", "--quiet")
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert quiet.stdout.splitlines()[1:] == loud.stdout.replace("a.npz", "b.npz").splitlines()[1:]


def test_a_long_fit_into_a_reader_of_one_line_of_stdout_and_stderr(long_csv, tmp_path):
    """``cclearn fit BIG ... 2>&1 | head -1``: the progress lines meet the broken pipe."""
    model = tmp_path / "m.npz"
    process = subprocess.Popen(
        [sys.executable, "-m", "cclearn.cli", "fit", long_csv, *FIT, "--out", model],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert "read 20001 rows" in process.stdout.readline()
    process.stdout.close()
    assert process.wait(timeout=120) == 0
    assert cclearn.load(model).n_constraints_ == 1


def test_a_short_fit_is_silent_on_stderr(toy, tmp_path):
    result = run("fit", toy["csv"], *FIT, "--out", tmp_path / "m.npz")
    assert result.returncode == 0 and result.stderr == ""


def _run_on_a_terminal(*args: str) -> tuple[int, str, str]:
    """Run the command line with stderr on a pseudo-terminal; return (status, out, err)."""
    leader, follower = pty.openpty()
    try:
        process = subprocess.Popen(
            [sys.executable, "-m", "cclearn.cli", *map(str, args)],
            stdout=subprocess.PIPE,
            stderr=follower,
            text=True,
        )
        os.close(follower)
        stdout = process.stdout.read()
        process.stdout.close()
        status = process.wait(timeout=120)
        chunks = []
        while True:
            try:
                chunk = os.read(leader, 4096)
            except OSError:  # EIO: the terminal's other side is closed
                break
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(leader)
    return status, stdout, b"".join(chunks).decode()


@pytest.mark.parametrize("quiet", [False, True])
def test_fit_recording_reports_progress_on_a_terminal(tmp_path, quiet):
    t, P = surface_recording(n=600, noise=5e-4)
    path = tmp_path / "plane.csv"
    write_recording(path, t, P)
    base = ("--positions", "x,y,z", "--time", "rosbagTimestamp", "--out", tmp_path / "m.npz")
    status, _, stderr = _run_on_a_terminal(
        "fit-recording", path, *base, *(["--quiet"] if quiet else [])
    )
    assert status == 0, stderr
    if quiet:
        assert stderr == ""
    else:
        assert "read and cleaned" in stderr and "fitting" in stderr, stderr


def test_quiet_silences_the_deprecation_note(tmp_path):
    t, P = surface_recording(n=600, noise=5e-4)
    path = tmp_path / "plane.csv"
    write_recording(path, t, P)
    result = run(
        "fit", path, "--positions", "x,y,z", "--time", "rosbagTimestamp",
        "--velocity-from-positions", "--out", tmp_path / "m.npz", "--quiet",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


def test_the_library_stays_silent(capfd):
    data = make_toy(300, random_state=0)
    cclearn.ProjectionLearner(n_basis=16, random_state=0).fit(data.X, data.U)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_a_header_written_as_a_comment_is_explained(tmp_path):
    path = tmp_path / "savetxt.csv"
    np.savetxt(path, np.ones((3, 4)), delimiter=",", header=",".join(HEADER))
    result = run("fit", path, *FIT, "--out", tmp_path / "m.npz")
    assert_one_line_error(result, f"{path}:2: the header line holds numbers", "without the #")
