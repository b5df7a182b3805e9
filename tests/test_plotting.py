"""The shared figure helpers of :mod:`cclearn._plotting`: headless (MPLBACKEND=Agg, see
conftest.py), atomic, and matplotlib imported only when a figure is drawn.

The figures themselves are tested beside their experiments (test_experiments.py) and the
recording figure in test_recordings.py; :func:`assert_png` is shared with them.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from cclearn._plotting import new_figure, save_figure

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def assert_png(path) -> None:
    content = path.read_bytes()
    assert len(content) > 1000
    assert content.startswith(PNG_MAGIC)
    assert not list(path.parent.glob(".*.tmp")), "temporary file left behind"


def test_save_figure_writes_a_png(tmp_path):
    figure = new_figure((3.0, 2.0))
    figure.subplots().plot(np.arange(5.0), np.arange(5.0) ** 2)
    path = tmp_path / "figure.png"
    save_figure(figure, path)
    assert_png(path)


def test_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "figure.nosuchformat"
    path.write_bytes(b"old")
    figure = new_figure((3.0, 2.0))
    figure.subplots().plot([0.0, 1.0])
    with pytest.raises(ValueError):
        save_figure(figure, path)
    assert path.read_bytes() == b"old"
    assert not list(tmp_path.glob(".*.tmp"))


def test_modules_that_draw_figures_import_matplotlib_only_when_drawing():
    code = (
        "import sys, cclearn.experiments, cclearn.recordings, cclearn._plotting; "
        "print('matplotlib' in sys.modules)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.stdout.strip() == "False", result.stderr
