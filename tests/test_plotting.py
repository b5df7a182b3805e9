"""Figures are written headless (MPLBACKEND=Agg, see conftest.py) and atomically."""

from __future__ import annotations

import numpy as np
import pytest

from cclearn import plotting

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def assert_png(path) -> None:
    content = path.read_bytes()
    assert len(content) > 1000
    assert content.startswith(PNG_MAGIC)
    assert not list(path.parent.glob(".*.tmp")), "temporary file left behind"


def test_plot_errors_writes_a_png(tmp_path):
    rng = np.random.default_rng(0)
    errors = rng.uniform(1e-3, 1.0, size=(3, 2, 3))
    errors[0, 0, 0] = 0.0  # cannot be drawn on a log axis: left out, not an error
    errors[1, 1, 2] = np.nan
    path = tmp_path / "errors.png"
    plotting.plot_errors(errors, ["a", "b", "c"], ["m1", "m2"], ["E1", "E2", "E3"], path)
    assert_png(path)


def test_plot_null_space_writes_a_png(tmp_path):
    time = np.linspace(0.0, 5.0, 50)
    true = np.column_stack([np.sin(time), np.cos(time), np.exp(-time)])
    learnt = {"estimate": true + 0.01}
    path = tmp_path / "null_space.png"
    plotting.plot_null_space(time, true, learnt, path, title="test")
    assert_png(path)


def test_plot_errors_checks_shape(tmp_path):
    with pytest.raises(ValueError, match=r"\(3, 2, 3\)"):
        plotting.plot_errors(np.ones((3, 3, 3)), "abc", ["m1", "m2"], "xyz", tmp_path / "e.png")


def test_plot_null_space_checks_shapes(tmp_path):
    time = np.arange(5.0)
    with pytest.raises(ValueError, match="learnt"):
        plotting.plot_null_space(time, np.ones((5, 2)), {"bad": np.ones((4, 2))}, tmp_path / "n")


def test_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "figure.nosuchformat"
    path.write_bytes(b"old")
    with pytest.raises(ValueError):
        plotting.plot_null_space(np.arange(3.0), np.ones((3, 1)), {}, path)
    assert path.read_bytes() == b"old"
    assert not list(tmp_path.glob(".*.tmp"))
