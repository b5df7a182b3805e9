"""Figures for learnt null-space models (matplotlib only; not imported by ``cclearn``).

Every function takes plain arrays and an output path, draws on a
:class:`matplotlib.figure.Figure` (no pyplot, so no GUI backend or global state is
involved) and writes the file atomically: to a temporary file in the same folder, then
renamed over ``path``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ._atomic import atomic_output

__all__ = ["plot_errors", "plot_null_space", "save_figure"]


def save_figure(figure: Figure, path: str | os.PathLike, *, dpi: int = 120) -> None:
    """Save ``figure`` to ``path`` atomically; the format follows the suffix (e.g. ``.png``)."""
    file_format = Path(path).suffix.lstrip(".").lower() or "png"
    with atomic_output(path, "wb") as stream:
        figure.savefig(stream, format=file_format, dpi=dpi)


def plot_errors(
    errors: ArrayLike,
    groups: Sequence[str],
    methods: Sequence[str],
    metrics: Sequence[str],
    path: str | os.PathLike,
    *,
    title: str | None = None,
) -> None:
    """Bar chart of errors on a log scale: one panel per metric, bars grouped.

    Parameters
    ----------
    errors : array-like of shape (n_groups, n_methods, n_metrics)
        Positive errors; zero or non-finite values are left out (no bar).
    groups : sequence of n_groups str
        Labels along the x axis (e.g. constraints).
    methods : sequence of n_methods str
        One bar colour per method, named in the legend.
    metrics : sequence of n_metrics str
        Panel titles (e.g. ``"NNCE"``, ``"NPPE"``, ``"NPOE"``).
    path : str or path-like
        Output file.
    title : str, optional
    """
    errors = np.array(errors, dtype=np.float64)
    expected = (len(groups), len(methods), len(metrics))
    if errors.shape != expected:
        raise ValueError(
            f"errors must have shape (n_groups, n_methods, n_metrics) = {expected}; "
            f"got {errors.shape}."
        )
    errors[~(np.isfinite(errors) & (errors > 0))] = np.nan  # a log axis cannot show them
    figure = Figure(figsize=(3.2 * len(metrics) + 0.8, 3.6), layout="constrained")
    axes = figure.subplots(1, len(metrics), squeeze=False)[0]
    positions = np.arange(len(groups))
    width = 0.8 / len(methods)
    for m, (axis, metric) in enumerate(zip(axes, metrics, strict=True)):
        for k, method in enumerate(methods):
            offset = (k - (len(methods) - 1) / 2) * width
            axis.bar(positions + offset, errors[:, k, m], width, label=method)
        axis.set_yscale("log")
        axis.set_xticks(positions, list(groups))
        axis.set_title(metric)
        axis.grid(axis="y", which="both", alpha=0.3)
    axes[0].set_ylabel("normalised error")
    axes[-1].legend(loc="best", fontsize="small")
    if title:
        figure.suptitle(title)
    save_figure(figure, path)


def plot_null_space(
    time: ArrayLike,
    true: ArrayLike,
    learnt: Mapping[str, ArrayLike],
    path: str | os.PathLike,
    *,
    joint_names: Sequence[str] | None = None,
    title: str | None = None,
) -> None:
    """True against learnt null-space components over time, one panel per action dimension.

    Parameters
    ----------
    time : array-like of shape (n_steps,)
    true : array-like of shape (n_steps, n_action)
        True null-space component u_ns.
    learnt : mapping of str to array-like of shape (n_steps, n_action)
        Learnt estimates by label (e.g. ũ_ns from step 1, Ñu from a learnt projection).
    path : str or path-like
        Output file.
    joint_names : sequence of n_action str, optional
        Panel labels; ``"u_1"``, ``"u_2"``, … by default.
    title : str, optional
    """
    time = np.asarray(time, dtype=np.float64)
    true = np.asarray(true, dtype=np.float64)
    if time.ndim != 1 or true.ndim != 2 or true.shape[0] != time.shape[0]:
        raise ValueError(
            "time must have shape (n_steps,) and true shape (n_steps, n_action); "
            f"got {time.shape} and {true.shape}."
        )
    curves = {label: np.asarray(values, dtype=np.float64) for label, values in learnt.items()}
    for label, values in curves.items():
        if values.shape != true.shape:
            raise ValueError(
                f"learnt[{label!r}] must have the shape of true, {true.shape}; got {values.shape}."
            )
    n_action = true.shape[1]
    names = (
        list(joint_names) if joint_names is not None else [f"u_{i + 1}" for i in range(n_action)]
    )
    if len(names) != n_action:
        raise ValueError(f"joint_names must have {n_action} entries; got {len(names)}.")
    figure = Figure(figsize=(7.0, 1.9 * n_action + 0.6), layout="constrained")
    axes = figure.subplots(n_action, 1, sharex=True, squeeze=False)[:, 0]
    for i, axis in enumerate(axes):
        axis.plot(time, true[:, i], color="black", linewidth=2.0, label="true")
        for label, values in curves.items():
            axis.plot(time, values[:, i], linestyle="--", linewidth=1.3, label=label)
        axis.set_ylabel(names[i])
        axis.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(loc="best", fontsize="small")
    if title:
        figure.suptitle(title)
    save_figure(figure, path)
