"""Paper Fig. 4: why the rank of Ñ needs eq. (9) ``learn-n-with-tasks``.

In 3-D action space the true constraint spans x and z (S = 2): task-space components lie
in the xz plane, null-space components point along y. A learnt ũ_ns is never exact, so 5 %
noise (of its scale) is added to it in every direction. Algorithm 1 is then run with each
objective also as the rank objective and ``tol = 0`` (keep a vector while the objective
does not grow): eq. (7) ``learn-n-uns`` alone stops too early (S < 2, Ñ of too high a rank),
eq. (8) ``learn-n-uts`` alone never stops (S = 3, Ñ = 0), their sum finds S = 2.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._constraints import ConstraintModel
from .._objectives import OBJECTIVES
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

__all__ = ["NAME", "TRUE_N_CONSTRAINTS", "plot_rank_traces", "rank_data", "rank_trial", "run"]

NAME = "rank"
TRUE_N_CONSTRAINTS = 2
_LABELS = {
    "ns": "eq. (7) learn-n-uns (ns)",
    "ts": "eq. (8) learn-n-uts (ts)",
    "combined": "combined",
}


def rank_data(
    seed: int, n_samples: int = 300, noise: float = 0.05
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """States X (n, 2), null-space parts U_ns (n, 3) along y, task parts U_ts (n, 3) in xz.

    ``noise`` is the standard deviation, relative to the unit scale of u_ns, of isotropic
    noise on U_ns (standing in for the error of a learnt ũ_ns).
    """
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, (n_samples, 2))
    # A = rows e_x, e_z: b is a 2-D attractor toward random targets, seen as A⁺b in xz
    targets = rng.uniform(-1.0, 1.0, (n_samples, 2))
    U_ts = np.zeros((n_samples, 3))
    U_ts[:, [0, 2]] = targets - 0.5 * X
    U_ns = np.zeros((n_samples, 3))
    U_ns[:, 1] = np.sin(np.pi * X[:, 0]) + X[:, 1]
    U_ns += noise * np.std(U_ns[:, 1]) * rng.standard_normal((n_samples, 3))
    return X, U_ns, U_ts


def rank_trial(seed: int, *, n_samples: int = 300, noise: float = 0.05) -> dict[str, Any]:
    """Fit Algorithm 1 with each objective; return S found and the rank traces."""
    X, U_ns, U_ts = rank_data(seed, n_samples, noise)
    result: dict[str, Any] = {}
    for objective in OBJECTIVES:
        model = ConstraintModel(
            "state_independent",
            objective=objective,
            rank_objective=objective,
            tol=0.0,
            random_state=seed,
        ).fit(X, U_ns, U_ts)
        result[objective] = {
            "n_constraints": int(model.n_constraints_),
            # normalised so traces of different trials share one scale
            "trace": (model.rank_trace_[objective] / model.rank_scale_).tolist(),
        }
    return result


def run(
    out_dir: str | os.PathLike,
    *,
    trials: int = 50,
    seed: int = 0,
    jobs: int = 2,
    n_samples: int = 300,
    noise: float = 0.05,
    progress: bool = True,
) -> dict[str, Any]:
    """Reproduce Fig. 4; write ``rank.json``, ``rank.md`` and ``rank.png`` to ``out_dir``.

    Returns
    -------
    dict
        The content of ``rank.json``: per objective ``{"n_constraints": [per trial],
        "traces": [per trial, objective / (Σ‖ũ_ns‖² + Σ‖ũ_ts‖²) for S = 0, 1, …]}``, plus
        ``true_n_constraints``, ``seconds`` (and ``trials_run``, ``trials_read_back``), ``trials``,
        ``seed``.
    """
    out_dir = prepare_output(out_dir)
    clock = RunClock()
    results = run_trials(
        rank_trial,
        trial_seeds(seed, trials),
        n_jobs=jobs,
        desc="rank",
        progress=progress,
        n_samples=n_samples,
        noise=noise,
    )
    summary: dict[str, Any] = {
        objective: {
            "n_constraints": [r[objective]["n_constraints"] for r in results],
            "traces": [r[objective]["trace"] for r in results],
        }
        for objective in OBJECTIVES
    }
    summary.update(
        {
            "true_n_constraints": TRUE_N_CONSTRAINTS,
            **clock.summary(),
            "trials": trials,
            "seed": seed,
            "n_samples": n_samples,
            "noise": noise,
            "tol": 0.0,
        }
    )
    write_json(out_dir / f"{NAME}.json", summary)
    write_text(out_dir / f"{NAME}.md", format_markdown(summary))
    plot_rank_traces(
        {_LABELS[o]: summary[o]["traces"] for o in OBJECTIVES},
        out_dir / f"{NAME}.png",
        true_rank=TRUE_N_CONSTRAINTS,
        title=f"Rank objectives against S ({trials} trials; true S = {TRUE_N_CONSTRAINTS})",
    )
    return summary


def format_markdown(summary: dict[str, Any]) -> str:
    """Counts of S found per objective, with the paper's expected outcome."""
    expected = {
        "ns": "S < 2 (rank of Ñ over-estimated)",
        "ts": "S > 2 (rank of Ñ under-estimated)",
        "combined": "S = 2",
    }
    rows = []
    for objective in OBJECTIVES:
        found = summary[objective]["n_constraints"]
        share = np.mean(np.array(found) == TRUE_N_CONSTRAINTS)
        rows.append(
            [
                _LABELS[objective],
                ", ".join(f"{s}: {found.count(s)}×" for s in sorted(set(found))),
                f"{summarise(found)['mean']:.2f}",
                f"{share:.0%}",
                expected[objective],
            ]
        )
    return (
        f"# Fig. 4: number of constraints found ({summary['trials']} trials, seed "
        f"{summary['seed']}, true S = {TRUE_N_CONSTRAINTS})\n\n"
        + markdown_table(
            ["objective (also rank objective)", "S found", "mean S", "S = 2", "paper §3.3"], rows
        )
        + f"\n{summary['n_samples']} points per trial, {summary['noise']:.0%} noise on ũ_ns, "
        f"tol = 0. {run_time_text(summary)}.\n"
    )


# ------------------------------------------------------------------- figure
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
    figure = new_figure((3.4 * len(traces) + 0.6, 3.4))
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
