"""Paper Table 1: the 2-D toy system with three null-space policies (§4.2).

Per trial, a training set and an independent test set of 150 points share the constraint
angle θ; a :class:`~cclearn.ProjectionLearner` with a constant constraint is fitted on the
training set and NNCE, NPPE and NPOE are measured on the test set.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import metrics
from .._projection import ProjectionLearner
from ..systems import TOY_POLICIES, make_toy
from ._common import (
    FAILURE_FACTOR,
    RunClock,
    format_median,
    format_value,
    markdown_table,
    paper_entry,
    plot_errors,
    prepare_output,
    projection_errors,
    run_time_text,
    run_trials,
    split_seed,
    summarise,
    trial_seeds,
    write_json,
    write_text,
)

__all__ = ["NAME", "PAPER", "SELECTED_BASIS", "VARIANTS", "run", "toy_trial"]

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


#: The fits of each trial: the paper's method (16 RBFs), the same refined with
#: :mod:`cclearn._refine`, and refined with the basis chosen by held-out cost.
VARIANTS = {
    "paper": "paper (16 RBFs)",
    "refined": "refined (16 RBFs)",
    "selected": "refined, basis selected",
}
#: Candidate bases of the ``"selected"`` variant (every combination is tried).
SELECTED_BASIS = {"n_basis": (16, 25, 36), "width_scale": (0.5, 0.7, 1.0)}


def toy_trial(
    seed: int,
    policy: str,
    *,
    n_train: int = 150,
    n_test: int = 150,
    n_basis: int = 16,
    noise: float = 0.0,
    variant: str = "refined",
) -> dict[str, Any]:
    """One trial: fit on a training set, measure the three errors on a noise-free test set.

    Parameters
    ----------
    seed : int
        Seeds the training data, the test data and the learner (independent streams).
    policy : {"linear", "limit_cycle", "sinusoidal"}
    n_train, n_test : int, default=150
    n_basis : int, default=16
        Radial basis functions of step 1 (variants ``"paper"`` and ``"refined"``).
    noise : float, default=0.0
        Noise level of the training set only (see :func:`~cclearn.systems.make_toy`).
    variant : {"paper", "refined", "selected"}, default="refined"
        See :data:`VARIANTS`.

    Returns
    -------
    dict
        ``nnce``, ``nppe``, ``npoe`` (floats) and ``n_constraints`` (int).
    """
    train_seed, test_seed, model_seed = split_seed(seed, 3)
    train = make_toy(n_train, policy, noise=noise, random_state=train_seed)
    test = make_toy(n_test, policy, theta=train.info["theta"], random_state=test_seed)
    basis = SELECTED_BASIS if variant == "selected" else {"n_basis": n_basis}
    model = ProjectionLearner(
        kind="state_independent",
        **basis,
        linear_features=policy == "linear",
        refine=False if variant == "paper" else "auto",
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
        The content of ``toy.json``: per policy and variant (:data:`VARIANTS`)
        ``{"nnce": summary, "nppe": …, "npoe": …, "n_constraints": [per trial]}`` (a summary
        is ``{"mean", "sd", "median", "failed"}``), plus ``seconds`` (and ``trials_run``,
        ``trials_read_back``), ``trials``, ``seed``.
    """
    out_dir = prepare_output(out_dir)
    seeds = trial_seeds(seed, trials)
    clock = RunClock()
    summary: dict[str, Any] = {}
    for policy in policies:
        summary[policy] = {}
        for variant in VARIANTS:
            results = run_trials(
                toy_trial,
                seeds,
                n_jobs=jobs,
                desc=f"toy {policy}, {variant}",
                progress=progress,
                policy=policy,
                n_train=n_samples,
                n_test=n_samples,
                variant=variant,
            )
            summary[policy][variant] = {
                **{metric: summarise(r[metric] for r in results) for metric in METRICS},
                "n_constraints": [r["n_constraints"] for r in results],
            }
    summary.update(
        {
            **clock.summary(),
            "trials": trials,
            "seed": seed,
            "n_samples": n_samples,
            "true_n_constraints": 1,
            "selected_basis": {key: list(value) for key, value in SELECTED_BASIS.items()},
            "paper": {policy: PAPER[policy] for policy in policies},
        }
    )
    write_json(out_dir / f"{NAME}.json", summary)
    write_text(out_dir / f"{NAME}.md", format_markdown(summary, policies))
    _plot(summary, policies, out_dir)
    return summary


def format_markdown(summary: dict[str, Any], policies: Sequence[str]) -> str:
    """Table 1 as Markdown: ours (each variant) beside the paper's, raw numbers."""
    header = ["policy", "variant", "S found (true 1)"]
    for metric in METRICS:
        header += [f"{metric.upper()} ours", f"{metric.upper()} median", f"{metric.upper()} paper"]
    rows = []
    for policy in policies:
        for k, (variant, label) in enumerate(VARIANTS.items()):
            ours = summary[policy][variant]
            found = ours["n_constraints"]
            row = [
                policy if k == 0 else "",
                label,
                ", ".join(f"{s}: {found.count(s)}×" for s in sorted(set(found))),
            ]
            for metric in METRICS:
                row += [
                    format_value(ours[metric]),
                    format_median(ours[metric]),
                    format_value(PAPER[policy][metric], approximate=policy == "linear")
                    if k == 0
                    else "",
                ]
            rows.append(row)
    basis = summary["selected_basis"]
    return (
        f"# Table 1: toy system ({summary['trials']} trials, seed {summary['seed']}, "
        f"{summary['n_samples']} training and test points)\n\n"
        + markdown_table(header, rows)
        + "\nErrors are raw (not ×10⁻²), mean ± s.d. over trials on the test set, with the "
        f"median and the share of failed trials (error above {FAILURE_FACTOR:g}× the median); "
        "the paper's Table 1 values are divided by 100 to match. *paper*: the paper's method "
        "with its 16 RBFs; *refined*: the same with `cclearn.refine_constraint`; "
        f"*basis selected*: refined, with n_basis in {basis['n_basis']} and width_scale in "
        f"{basis['width_scale']} chosen by step 1's held-out cost. "
        f"{run_time_text(summary)}.\n"
    )


def _plot(summary: dict[str, Any], policies: Sequence[str], out_dir) -> None:
    def mean(entry):
        return np.nan if entry["mean"] is None else entry["mean"]

    errors = np.array(
        [
            [[mean(summary[policy][variant][m]) for m in METRICS] for variant in VARIANTS]
            + [[mean(PAPER[policy][m]) for m in METRICS]]
            for policy in policies
        ]
    )
    plot_errors(
        errors,
        list(policies),
        [f"cclearn {label}" for label in VARIANTS.values()] + ["paper Table 1"],
        [metric.upper() for metric in METRICS],
        out_dir / f"{NAME}.png",
        title=f"Toy system, test data ({summary['trials']} trials, means)",
    )
