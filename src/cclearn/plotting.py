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

__all__ = [
    "plot_adaptation",
    "plot_errors",
    "plot_null_space",
    "plot_paths",
    "plot_rank_traces",
    "plot_surface_recording",
    "plot_sweep",
    "save_figure",
]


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


def plot_rank_traces(
    traces: Mapping[str, Sequence[Sequence[float]]],
    path: str | os.PathLike,
    *,
    true_rank: int | None = None,
    title: str | None = None,
) -> None:
    """Rank objectives against the number of constraint vectors S, one panel per objective.

    Parameters
    ----------
    traces : mapping of str to sequence of sequences of float
        Per objective label, one trace per trial: the objective for S = 0, 1, … (traces
        may differ in length).
    path : str or path-like
        Output file.
    true_rank : int, optional
        Marked with a vertical dotted line.
    title : str, optional
    """
    if not traces:
        raise ValueError("traces must hold at least one objective; got none.")
    figure = Figure(figsize=(3.4 * len(traces) + 0.6, 3.4), layout="constrained")
    axes = figure.subplots(1, len(traces), squeeze=False)[0]
    for axis, (label, runs) in zip(axes, traces.items(), strict=True):
        for k, run in enumerate(runs):
            values = np.asarray(run, dtype=np.float64)
            axis.plot(
                np.arange(values.size),
                values,
                marker="o",
                color="tab:blue",
                alpha=max(0.1, 1.0 / np.sqrt(max(len(runs), 1))),
                label="trials" if k == 0 else None,
            )
        if true_rank is not None:
            axis.axvline(true_rank, color="black", linestyle=":", label=f"true S = {true_rank}")
        axis.set_title(label)
        axis.set_xlabel("S (constraint vectors)")
        axis.grid(alpha=0.3)
        axis.xaxis.get_major_locator().set_params(integer=True)
    axes[0].set_ylabel("objective / total energy")
    axes[0].legend(loc="best", fontsize="small")
    if title:
        figure.suptitle(title)
    save_figure(figure, path)


def plot_sweep(
    x: ArrayLike,
    curves: Mapping[str, tuple[ArrayLike, ArrayLike]],
    path: str | os.PathLike,
    *,
    xlabel: str,
    log_x: bool = False,
    title: str | None = None,
) -> None:
    """Errors (mean ± s.d.) against a swept parameter, on a log error axis.

    Parameters
    ----------
    x : array-like of shape (n_points,)
        Values of the swept parameter.
    curves : mapping of str to (array-like, array-like), each of shape (n_points,)
        Per label, the means and standard deviations; ``None`` or non-positive means
        are left out (a log axis cannot show them).
    path : str or path-like
        Output file.
    xlabel : str
    log_x : bool, default=False
        Log scale on the x axis too.
    title : str, optional
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"x must have shape (n_points,); got {x.shape}.")
    figure = Figure(figsize=(5.6, 4.0), layout="constrained")
    axis = figure.subplots()
    for label, (means, sds) in curves.items():
        means = np.array(means, dtype=np.float64)
        sds = np.array(sds, dtype=np.float64)
        if means.shape != x.shape or sds.shape != x.shape:
            raise ValueError(
                f"curves[{label!r}] must hold means and s.d. of shape {x.shape}; "
                f"got {means.shape} and {sds.shape}."
            )
        shown = np.isfinite(means) & (means > 0)
        line = axis.plot(x[shown], means[shown], marker="o", label=label)[0]
        sds = np.nan_to_num(sds[shown])
        # the lower edge is clipped so that a large s.d. does not vanish below the log axis
        lower = np.maximum(means[shown] - sds, means[shown] * 1e-3)
        axis.fill_between(x[shown], lower, means[shown] + sds, color=line.get_color(), alpha=0.2)
    axis.set_yscale("log")
    if log_x:
        axis.set_xscale("log")
    axis.set_xlabel(xlabel)
    axis.set_ylabel("normalised error")
    axis.grid(which="both", alpha=0.3)
    axis.legend(loc="best", fontsize="small")
    if title:
        axis.set_title(title, fontsize="medium")
    save_figure(figure, path)


def plot_paths(
    panels: Mapping[str, Mapping[str, ArrayLike]],
    path: str | os.PathLike,
    *,
    targets: Mapping[str, ArrayLike] | None = None,
    title: str | None = None,
) -> None:
    """End-effector paths in the (x, z) plane, one panel per scenario.

    The first path of each panel is drawn black and solid (the reference, e.g. the true
    projection), the second red and dashed, any further ones dotted.

    Parameters
    ----------
    panels : mapping of str to mapping of str to array-like of shape (n_points, 2)
        Per panel title, the paths by label.
    path : str or path-like
        Output file.
    targets : mapping of str to array-like of shape (2,), optional
        A target marked with a cross in the panel of that title.
    title : str, optional
    """
    if not panels:
        raise ValueError("panels must hold at least one panel; got none.")
    styles = [
        {"color": "black", "linestyle": "-", "linewidth": 2.0},
        {"color": "red", "linestyle": "--", "linewidth": 1.5},
    ]
    figure = Figure(figsize=(4.0 * len(panels) + 0.4, 4.0), layout="constrained")
    axes = figure.subplots(1, len(panels), squeeze=False)[0]
    for axis, (panel, curves) in zip(axes, panels.items(), strict=True):
        for k, (label, points) in enumerate(curves.items()):
            points = np.asarray(points, dtype=np.float64)
            if points.ndim != 2 or points.shape[1] != 2:
                raise ValueError(
                    f"panels[{panel!r}][{label!r}] must have shape (n_points, 2); "
                    f"got {points.shape}."
                )
            style = styles[k] if k < len(styles) else {"linestyle": ":", "linewidth": 1.3}
            axis.plot(points[:, 0], points[:, 1], label=label, **style)
            if k == 0:
                axis.plot(*points[0], marker="o", color="black", linestyle="none")
        if targets is not None and panel in targets:
            axis.plot(
                *np.asarray(targets[panel], dtype=np.float64),
                marker="x",
                color="blue",
                markersize=9,
                linestyle="none",
                label="target",
            )
        axis.set_title(panel, fontsize="medium")
        axis.set_xlabel("x [m]")
        axis.set_aspect("equal", adjustable="datalim")
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("z [m]")
    axes[0].legend(loc="best", fontsize="small")
    if title:
        figure.suptitle(title)
    save_figure(figure, path)


def plot_adaptation(
    fields: Mapping[str, Mapping[str, ArrayLike]],
    paths: Mapping[str, Mapping[str, Sequence[ArrayLike]]],
    path: str | os.PathLike,
    *,
    title: str | None = None,
) -> None:
    """Learnt against true policy fields (top row) and trajectories (bottom row).

    Parameters
    ----------
    fields : mapping of str to mapping
        Per panel title: ``"grid"``, ``"true"`` and ``"learnt"``, each array-like of shape
        (n_points, 2) (positions, true π and learnt π̃, drawn as black and red arrows), and
        optionally ``"normals"``, array-like of shape (n_normals, 2): constraint normals
        drawn as lines through the origin.
    paths : mapping of str to mapping of str to sequence of array-like
        Per panel title, per label, trajectories of shape (n_points, 2); the first label
        is drawn black and solid (the reference), the others dashed in colour.
    path : str or path-like
        Output file.
    title : str, optional
    """
    if not fields and not paths:
        raise ValueError("fields and paths are both empty; there is nothing to draw.")
    n_columns = max(len(fields), len(paths), 1)
    n_rows = int(bool(fields)) + int(bool(paths))
    figure = Figure(figsize=(3.6 * n_columns + 0.4, 3.6 * n_rows), layout="constrained")
    axes = figure.subplots(n_rows, n_columns, squeeze=False)
    row = 0
    if fields:
        for axis, (panel, field) in zip(axes[row], fields.items(), strict=False):
            grid = np.asarray(field["grid"], dtype=np.float64)
            for key in ("true", "learnt"):
                if np.shape(field[key]) != grid.shape or grid.ndim != 2 or grid.shape[1] != 2:
                    raise ValueError(
                        f"fields[{panel!r}]: grid and {key} must have the same shape "
                        f"(n_points, 2); got {grid.shape} and {np.shape(field[key])}."
                    )
            # one arrow scale for both fields, so that lengths compare: the longest is 0.2
            # of the grid's extent
            longest = max(
                float(np.max(np.linalg.norm(np.asarray(field[key], dtype=np.float64), axis=1)))
                for key in ("true", "learnt")
            )
            extent = float(np.ptp(grid)) if grid.size else 1.0
            scale = (longest / (0.2 * extent)) if longest > 0 and extent > 0 else 1.0
            for key, colour in (("true", "black"), ("learnt", "red")):
                values = np.asarray(field[key], dtype=np.float64)
                axis.quiver(
                    grid[:, 0],
                    grid[:, 1],
                    values[:, 0],
                    values[:, 1],
                    color=colour,
                    angles="xy",
                    scale_units="xy",
                    scale=scale,
                    alpha=0.8,
                    label="π" if key == "true" else "π̃",
                )
            reach = float(np.max(np.abs(grid))) if grid.size else 1.0
            for k, normal in enumerate(np.asarray(field.get("normals", []), dtype=np.float64)):
                axis.plot(
                    [-reach * normal[0], reach * normal[0]],
                    [-reach * normal[1], reach * normal[1]],
                    color="tab:blue",
                    linestyle=":",
                    label="constraint normal" if k == 0 else None,
                )
            axis.set_title(panel, fontsize="medium")
            axis.set_aspect("equal", adjustable="datalim")
            axis.grid(alpha=0.3)
        axes[row][0].legend(loc="best", fontsize="small")
        for axis in axes[row][len(fields) :]:
            axis.set_visible(False)
        row += 1
    if paths:
        colours = ["red", "tab:green", "tab:orange", "tab:purple"]
        for axis, (panel, curves) in zip(axes[row], paths.items(), strict=False):
            for k, (label, trajectories) in enumerate(curves.items()):
                for j, points in enumerate(trajectories):
                    points = np.asarray(points, dtype=np.float64)
                    if points.ndim != 2 or points.shape[1] != 2:
                        raise ValueError(
                            f"paths[{panel!r}][{label!r}] must hold arrays of shape "
                            f"(n_points, 2); got {points.shape}."
                        )
                    style = (
                        {"color": "black", "linestyle": "-", "linewidth": 2.0}
                        if k == 0
                        else {"color": colours[(k - 1) % len(colours)], "linestyle": "--"}
                    )
                    axis.plot(points[:, 0], points[:, 1], label=label if j == 0 else None, **style)
                    if k == 0:
                        axis.plot(*points[0], marker="o", color="black", linestyle="none")
            axis.set_title(panel, fontsize="medium")
            axis.set_aspect("equal", adjustable="datalim")
            axis.grid(alpha=0.3)
            axis.legend(loc="best", fontsize="small")
        for axis in axes[row][len(paths) :]:
            axis.set_visible(False)
    if title:
        figure.suptitle(title)
    save_figure(figure, path)


def plot_surface_recording(
    positions: ArrayLike,
    normal: ArrayLike,
    centre: ArrayLike,
    constraints: ArrayLike,
    path: str | os.PathLike,
    *,
    title: str | None = None,
) -> None:
    """A recording under a surface constraint in 3-D: the cleaned positions, the plane
    fitted to them and its normal, and the learnt constraint vector(s).

    Parameters
    ----------
    positions : array-like of shape (n, 3)
        Cleaned positions, drawn as a thin path.
    normal, centre : array-like of shape (3,)
        The fitted plane (e.g. from :func:`cclearn.recordings.plane_normal`).
    constraints : array-like of shape (S, 3)
        Learnt constraint vectors (rows of Ã), drawn as arrows from the centre; S may
        be 0.
    path : str or path-like
        Output file.
    title : str, optional
    """
    P = np.asarray(positions, dtype=np.float64)
    normal = np.asarray(normal, dtype=np.float64).ravel()
    centre = np.asarray(centre, dtype=np.float64).ravel()
    rows = np.asarray(constraints, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 2:
        raise ValueError(f"positions must have shape (n >= 2, 3); got {P.shape}.")
    if normal.shape != (3,) or centre.shape != (3,):
        raise ValueError(
            f"normal and centre must have shape (3,); got {normal.shape} and {centre.shape}."
        )
    if rows.ndim == 1:
        rows = rows.reshape(1, -1) if rows.size else rows.reshape(0, 3)
    if rows.ndim != 2 or rows.shape[1] != 3:
        raise ValueError(f"constraints must have shape (S, 3); got {rows.shape}.")
    normal = normal / np.linalg.norm(normal)
    # the plane: a patch over the extent of the points in the plane's own coordinates
    basis = np.linalg.svd(normal.reshape(1, 3))[2][1:]  # two in-plane unit vectors
    local = (P - centre) @ basis.T
    lo, hi = local.min(axis=0), local.max(axis=0)
    a, b = np.meshgrid(np.linspace(lo[0], hi[0], 2), np.linspace(lo[1], hi[1], 2))
    patch = centre + a[..., None] * basis[0] + b[..., None] * basis[1]
    length = 0.5 * float(np.max(hi - lo))

    figure = Figure(figsize=(6.4, 5.6), layout="constrained")
    axis = figure.add_subplot(projection="3d")
    axis.plot(*P.T, color="tab:blue", linewidth=0.6, alpha=0.8, label="cleaned positions")
    axis.plot_surface(
        patch[..., 0], patch[..., 1], patch[..., 2], color="grey", alpha=0.25, linewidth=0
    )
    axis.quiver(*centre, *(length * normal), color="black", linewidth=2.0, label="plane normal")
    for s, row in enumerate(rows):
        unit = row / np.linalg.norm(row)
        unit = unit * (np.sign(unit @ normal) or 1.0)  # a constraint has no sign
        axis.quiver(
            *centre, *(length * unit), color="red", linewidth=1.5, linestyle="--",
            label="learnt constraint" if s == 0 else None,
        )  # fmt: skip
    span = np.max(P.max(axis=0) - P.min(axis=0)) / 2
    middle = (P.max(axis=0) + P.min(axis=0)) / 2
    axis.set_xlim(middle[0] - span, middle[0] + span)
    axis.set_ylim(middle[1] - span, middle[1] + span)
    axis.set_zlim(middle[2] - span, middle[2] + span)
    axis.set_xlabel("x")
    axis.set_ylabel("y")
    axis.set_zlabel("z")
    axis.legend(loc="upper left", fontsize="small")
    if title:
        axis.set_title(title, fontsize="medium")
    save_figure(figure, path)
