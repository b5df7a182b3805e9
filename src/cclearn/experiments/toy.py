"""Paper Table 1: the 2-D toy system with three null-space policies (§4.2).

Per trial, a training set and an independent test set of 150 points share the constraint
angle θ; a :class:`~cclearn.ProjectionLearner` with a constant constraint is fitted on the
training set and NNCE, NPPE and NPOE are measured on the test set.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import metrics
from ..projection import ProjectionLearner
from ..systems import TOY_POLICIES, make_toy
from ._common import (
    format_value,
    markdown_table,
    paper_entry,
    prepare_output,
    projection_errors,
    run_trials,
    split_seed,
    summarise,
    trial_seeds,
    write_json,
    write_text,
)

__all__ = ["NAME", "PAPER", "run", "toy_trial"]

NAME = "toy"
METRICS = ("nnce", "nppe", "npoe")
#: Table 1 of the paper, raw values (the table's ×10⁻² applied); linear gives orders only.
PAPER: dict[str, dict[str, dict[str, float | None]]] = {
    "linear": {
        "nnce": paper_entry(1e-7, None),
        "nppe": paper_entry(1e-9, None),
        "npoe": paper_entry(1e-9, None),
    },
    "limit_cycle": {
        "nnce": paper_entry(0.08, 0.02),
        "nppe": paper_entry(0.001, 0.002),
        "npoe": paper_entry(0.001, 0.002),
    },
    "sinusoidal": {
        "nnce": paper_entry(5.26, 4.46),
        "nppe": paper_entry(0.011, 0.017),
        "npoe": paper_entry(0.014, 0.021),
    },
}


def toy_trial(
    seed: int,
    policy: str,
    *,
    n_train: int = 150,
    n_test: int = 150,
    n_basis: int = 16,
    noise: float = 0.0,
) -> dict[str, Any]:
    """One trial: fit on a training set, measure the three errors on a noise-free test set.

    Parameters
    ----------
    seed : int
        Seeds the training data, the test data and the learner (independent streams).
    policy : {"linear", "limit_cycle", "sinusoidal"}
    n_train, n_test : int, default=150
    n_basis : int, default=16
        Radial basis functions of step 1.
    noise : float, default=0.0
        Noise level of the training set only (see :func:`~cclearn.systems.make_toy`).

    Returns
    -------
    dict
        ``nnce``, ``nppe``, ``npoe`` (floats) and ``n_constraints`` (int).
    """
    train_seed, test_seed, model_seed = split_seed(seed, 3)
    train = make_toy(n_train, policy, noise=noise, random_state=train_seed)
    test = make_toy(n_test, policy, theta=train.info["theta"], random_state=test_seed)
    model = ProjectionLearner(
        kind="state_independent",
        n_basis=n_basis,
        linear_features=policy == "linear",
        random_state=model_seed,
    ).fit(train.X, train.U)
    projection = model.predict_projection(test.X)
    return {
        "nnce": metrics.nnce(test.U_ns, model.predict_null_space(test.X), test.U),
        **projection_errors(projection, test),
        "n_constraints": int(model.n_constraints_),
    }


def run(
    out_dir: str | os.PathLike,
    *,
    trials: int = 50,
    seed: int = 0,
    jobs: int = 2,
    policies: Sequence[str] = TOY_POLICIES,
    n_samples: int = 150,
    progress: bool = True,
) -> dict[str, Any]:
    """Reproduce Table 1; write ``toy.json``, ``toy.md`` and ``toy.png`` to ``out_dir``.

    Returns
    -------
    dict
        The content of ``toy.json``: per policy ``{"nnce": {"mean", "sd"}, "nppe": …,
        "npoe": …, "n_constraints": [per trial]}``, plus ``seconds``, ``trials``, ``seed``.
    """
    out_dir = prepare_output(out_dir)
    seeds = trial_seeds(seed, trials)
    started = time.perf_counter()
    summary: dict[str, Any] = {}
    for policy in policies:
        results = run_trials(
            toy_trial,
            seeds,
            n_jobs=jobs,
            desc=f"toy {policy}",
            progress=progress,
            policy=policy,
            n_train=n_samples,
            n_test=n_samples,
        )
        summary[policy] = {
            **{metric: summarise(r[metric] for r in results) for metric in METRICS},
            "n_constraints": [r["n_constraints"] for r in results],
        }
    summary.update(
        {
            "seconds": time.perf_counter() - started,
            "trials": trials,
            "seed": seed,
            "n_samples": n_samples,
            "true_n_constraints": 1,
            "paper": {policy: PAPER[policy] for policy in policies},
        }
    )
    write_json(out_dir / f"{NAME}.json", summary)
    write_text(out_dir / f"{NAME}.md", format_markdown(summary, policies))
    _plot(summary, policies, out_dir)
    return summary


def format_markdown(summary: dict[str, Any], policies: Sequence[str]) -> str:
    """Table 1 as Markdown: ours beside the paper's, both as raw numbers (mean ± s.d.)."""
    header = ["policy", "S found (true 1)"]
    for metric in METRICS:
        header += [f"{metric.upper()} ours", f"{metric.upper()} paper"]
    rows = []
    for policy in policies:
        found = summary[policy]["n_constraints"]
        row = [policy, ", ".join(f"{s}: {found.count(s)}×" for s in sorted(set(found)))]
        for metric in METRICS:
            row += [
                format_value(summary[policy][metric]),
                format_value(PAPER[policy][metric], approximate=policy == "linear"),
            ]
        rows.append(row)
    return (
        f"# Table 1: toy system ({summary['trials']} trials, seed {summary['seed']}, "
        f"{summary['n_samples']} training and test points)\n\n"
        + markdown_table(header, rows)
        + "\nErrors are raw (not ×10⁻²), mean ± s.d. over trials on the test set; the paper's "
        "Table 1 values are divided by 100 to match. "
        f"Run time {summary['seconds']:.1f} s.\n"
    )


def _plot(summary: dict[str, Any], policies: Sequence[str], out_dir) -> None:
    from .. import plotting

    errors = np.array(
        [
            [
                [np.nan if s[m]["mean"] is None else s[m]["mean"] for m in METRICS]
                for s in (summary[policy], PAPER[policy])
            ]
            for policy in policies
        ]
    )
    plotting.plot_errors(
        errors,
        list(policies),
        ["cclearn (mean)", "paper Table 1"],
        [metric.upper() for metric in METRICS],
        out_dir / f"{NAME}.png",
        title=f"Toy system, test data ({summary['trials']} trials)",
    )
