"""Shared body of the two Fig. 6 sweeps: toy trials over one varied parameter."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from typing import Any

from ._common import (
    markdown_table,
    prepare_output,
    run_trials,
    summarise,
    trial_seeds,
    write_json,
    write_text,
)
from .toy import METRICS, toy_trial

__all__ = ["run_sweep"]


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
    started = time.perf_counter()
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
        "seconds": time.perf_counter() - started,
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
        f"Run time {summary['seconds']:.1f} s.\n",
    )
    from .. import plotting

    plotting.plot_sweep(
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
