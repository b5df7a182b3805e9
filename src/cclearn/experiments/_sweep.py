"""Shared body of the two Fig. 6 sweeps: toy trials over one varied parameter."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._plotting import new_figure, save_figure
from ._common import (
    RunClock,
    markdown_table,
    prepare_output,
    run_time_text,
    run_trials,
    summarise,
    trial_seeds,
    write_json,
    write_text,
)
from .toy import METRICS, toy_trial

__all__ = ["plot_sweep", "run_sweep"]


def run_sweep(
    name: str,
    parameter: str,
    values: Sequence[float],
    trial_kwargs: Callable[[float], dict[str, Any]],
    out_dir: str | os.PathLike,
    *,
    trials: int,
    seed: int,
    jobs: int,
    progress: bool,
    xlabel: str,
    title: str,
    notes: str,
    log_x: bool = False,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run limit-cycle toy trials for each value; write ``name``.json/.md/.png.

    The same trial seeds are used at every value, so neighbouring points differ only in
    the varied parameter.
    """
    out_dir = prepare_output(out_dir)
    seeds = trial_seeds(seed, trials)
    clock = RunClock()
    points = []
    for value in values:
        results = run_trials(
            toy_trial,
            seeds,
            n_jobs=jobs,
            desc=f"{name} {parameter}={value}",
            progress=progress,
            policy="limit_cycle",
            **trial_kwargs(value),
        )
        points.append(
            {
                parameter: value,
                **{metric: summarise(r[metric] for r in results) for metric in METRICS},
                "n_constraints": [r["n_constraints"] for r in results],
            }
        )
    summary: dict[str, Any] = {
        "policy": "limit_cycle",
        "parameter": parameter,
        "points": points,
        **(extra or {}),
        **clock.summary(),
        "trials": trials,
        "seed": seed,
    }
    write_json(out_dir / f"{name}.json", summary)
    rows = [
        [
            f"{point[parameter]:g}",
            *(_cell(point[metric]) for metric in METRICS),
            f"{sum(s == 1 for s in point['n_constraints'])}/{trials}",
        ]
        for point in points
    ]
    write_text(
        out_dir / f"{name}.md",
        f"# {title} ({trials} trials, seed {seed})\n\n"
        + markdown_table([parameter, "NNCE", "NPPE", "NPOE", "S = 1"], rows)
        + f"\nRaw errors, mean ± s.d. over trials on a noise-free test set. {notes} "
        f"{run_time_text(summary)}.\n",
    )
    plot_sweep(
        [point[parameter] for point in points],
        {
            metric.upper(): (
                [point[metric]["mean"] for point in points],
                [point[metric]["sd"] for point in points],
            )
            for metric in METRICS
        },
        out_dir / f"{name}.png",
        xlabel=xlabel,
        log_x=log_x,
        title=f"{title} ({trials} trials)",
    )
    return summary


def _cell(entry: dict[str, float | None]) -> str:
    if entry["mean"] is None:
        return "n/a"
    return f"{entry['mean']:.3g} ± {entry['sd']:.2g}"


# ------------------------------------------------------------------- figure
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
    figure = new_figure((5.6, 4.0))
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
