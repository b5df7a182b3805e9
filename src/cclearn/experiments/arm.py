"""Paper Table 2: the three-link arm under three task constraints (§4.3).

Per trial, 50 training and 50 independent test trajectories of 50 steps. "Learn α" is a
:class:`~cclearn.ProjectionLearner` with a state-dependent constraint; "learn Λ" shares its
step 1 (the null-space component) and fits only step 2 again, as a ``"selection"``
:class:`~cclearn.ConstraintModel` Ã(q) = Λ J(q) with the arm's Jacobian, seeded with the
step-2 seed the α learner drew (as ``cclearn demo`` does).
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import metrics
from ..constraints import ConstraintModel
from ..projection import ProjectionLearner
from ..systems import SELECTION_MATRICES, ThreeLinkArm, make_arm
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

__all__ = ["CONSTRAINTS", "METHODS", "NAME", "PAPER", "arm_trial", "fit_arm", "run"]

NAME = "arm"
CONSTRAINTS = tuple(SELECTION_MATRICES)
#: Method keys and their labels in the tables.
METHODS = {"alpha": "learn α", "lambda": "learn Λ"}
#: Table 2 of the paper, raw values (the table's ×10⁻² applied).
PAPER: dict[str, dict[str, Any]] = {
    "xz": {
        "nnce": paper_entry(0.32, 1.07),
        "alpha": {"nppe": paper_entry(3.54, 2.29), "npoe": paper_entry(0.06, 0.04)},
        "lambda": {"nppe": paper_entry(0.30, 0.44), "npoe": paper_entry(0.04, 0.04)},
    },
    "xtheta": {
        "nnce": paper_entry(3.89, 1.10),
        "alpha": {"nppe": paper_entry(7.79, 12.0), "npoe": paper_entry(2.14, 6.48)},
        "lambda": {"nppe": paper_entry(0.32, 1.42), "npoe": paper_entry(2.53, 1.11)},
    },
    "ztheta": {
        "nnce": paper_entry(0.61, 0.60),
        "alpha": {"nppe": paper_entry(2.80, 2.59), "npoe": paper_entry(0.43, 0.24)},
        "lambda": {"nppe": paper_entry(0.24, 0.51), "npoe": paper_entry(0.14, 0.25)},
    },
}


def fit_arm(
    X: np.ndarray,
    U: np.ndarray,
    *,
    n_basis: int = 100,
    random_state: int = 0,
    timings: dict[str, float] | None = None,
) -> tuple[ProjectionLearner, ConstraintModel]:
    """Fit "learn α" and, on its (ũ_ts, ũ_ns), "learn Λ"; return both models.

    ``timings``, if given, receives the seconds of each fit under ``"alpha"`` and
    ``"lambda"`` (the latter is step 2 only).
    """
    arm = ThreeLinkArm()
    started = time.perf_counter()
    alpha = ProjectionLearner(
        kind="state_dependent", n_basis=n_basis, random_state=random_state
    ).fit(X, U)
    middle = time.perf_counter()
    U_ts, U_ns = alpha.decompose(X, U)
    selection = ConstraintModel(
        kind="selection", jacobian=arm.jacobian, random_state=alpha.constraint_.random_state
    ).fit(X, U_ns, U_ts)
    if timings is not None:
        timings["alpha"] = middle - started
        timings["lambda"] = time.perf_counter() - middle
    return alpha, selection


def arm_trial(
    seed: int, constraint: str, *, n_trajectories: int = 50, n_basis: int = 100
) -> dict[str, Any]:
    """One trial of Table 2 for one constraint.

    Parameters
    ----------
    seed : int
        Seeds the training data, the test data and the learners (independent streams).
    constraint : {"xz", "xtheta", "ztheta"}
    n_trajectories : int, default=50
        Trajectories of 50 steps, for training and (independently) for testing.
    n_basis : int, default=100

    Returns
    -------
    dict
        ``nnce``; ``alpha`` and ``lambda``, each ``{"nppe", "npoe", "n_constraints"}``.
    """
    train_seed, test_seed, model_seed = split_seed(seed, 3)
    train = make_arm(constraint, n_trajectories, random_state=train_seed)
    test = make_arm(constraint, n_trajectories, random_state=test_seed)
    alpha, selection = fit_arm(train.X, train.U, n_basis=n_basis, random_state=model_seed)
    result: dict[str, Any] = {
        "nnce": metrics.nnce(test.U_ns, alpha.predict_null_space(test.X), test.U)
    }
    for method, model in (("alpha", alpha), ("lambda", selection)):
        projection = model.predict_projection(test.X)
        result[method] = {
            **projection_errors(projection, test),
            "n_constraints": int(model.n_constraints_),
        }
    return result


def run(
    out_dir: str | os.PathLike,
    *,
    trials: int = 50,
    seed: int = 0,
    jobs: int = 2,
    constraints: Sequence[str] = CONSTRAINTS,
    n_trajectories: int = 50,
    n_basis: int = 100,
    progress: bool = True,
) -> dict[str, Any]:
    """Reproduce Table 2; write ``arm.json``, ``arm.md`` and ``arm.png`` to ``out_dir``.

    Returns
    -------
    dict
        The content of ``arm.json``: per constraint ``{"nnce": {"mean", "sd"},
        "alpha": {"nppe": …, "npoe": …}, "lambda": {…}, "n_constraints": {"alpha": [per
        trial], "lambda": […]}, "per_trial": {"nnce": […], "alpha": {"nppe": […], …}, …}}``,
        plus ``seconds``, ``trials``, ``seed``.
    """
    out_dir = prepare_output(out_dir)
    seeds = trial_seeds(seed, trials)
    started = time.perf_counter()
    summary: dict[str, Any] = {}
    for constraint in constraints:
        results = run_trials(
            arm_trial,
            seeds,
            n_jobs=jobs,
            desc=f"arm {constraint}",
            progress=progress,
            constraint=constraint,
            n_trajectories=n_trajectories,
            n_basis=n_basis,
        )
        entry: dict[str, Any] = {"nnce": summarise(r["nnce"] for r in results)}
        for method in METHODS:
            entry[method] = {
                metric: summarise(r[method][metric] for r in results)
                for metric in ("nppe", "npoe")
            }
        entry["n_constraints"] = {
            method: [r[method]["n_constraints"] for r in results] for method in METHODS
        }
        entry["true_n_constraints"] = 2
        # per-trial errors show the outliers that a mean and s.d. blur
        entry["per_trial"] = {
            "nnce": [r["nnce"] for r in results],
            **{
                method: {
                    metric: [r[method][metric] for r in results] for metric in ("nppe", "npoe")
                }
                for method in METHODS
            },
        }
        summary[constraint] = entry
    summary.update(
        {
            "seconds": time.perf_counter() - started,
            "trials": trials,
            "seed": seed,
            "n_trajectories": n_trajectories,
            "n_basis": n_basis,
            "paper": {constraint: PAPER[constraint] for constraint in constraints},
        }
    )
    write_json(out_dir / f"{NAME}.json", summary)
    write_text(out_dir / f"{NAME}.md", format_markdown(summary, constraints))
    _plot(summary, constraints, out_dir)
    return summary


def format_markdown(summary: dict[str, Any], constraints: Sequence[str]) -> str:
    """Table 2 as Markdown: ours beside the paper's, both raw (mean ± s.d.)."""
    header = [
        "constraint",
        "NNCE ours",
        "NNCE paper",
        "method",
        "S found (true 2)",
        "NPPE ours",
        "NPPE paper",
        "NPOE ours",
        "NPOE paper",
    ]
    rows = []
    for constraint in constraints:
        ours, paper = summary[constraint], PAPER[constraint]
        for k, (method, label) in enumerate(METHODS.items()):
            found = ours["n_constraints"][method]
            rows.append(
                [
                    constraint if k == 0 else "",
                    format_value(ours["nnce"]) if k == 0 else "",
                    format_value(paper["nnce"]) if k == 0 else "",
                    label,
                    ", ".join(f"{s}: {found.count(s)}×" for s in sorted(set(found))),
                    format_value(ours[method]["nppe"]),
                    format_value(paper[method]["nppe"]),
                    format_value(ours[method]["npoe"]),
                    format_value(paper[method]["npoe"]),
                ]
            )
    return (
        f"# Table 2: three-link arm ({summary['trials']} trials, seed {summary['seed']}, "
        f"{summary['n_trajectories']} training and test trajectories, "
        f"{summary['n_basis']} basis functions)\n\n"
        + markdown_table(header, rows)
        + "\nErrors are raw (not ×10⁻²), mean ± s.d. over trials on the test set; the paper's "
        "Table 2 values are divided by 100 to match. "
        f"Run time {summary['seconds']:.1f} s.\n"
    )


def _plot(summary: dict[str, Any], constraints: Sequence[str], out_dir) -> None:
    from .. import plotting

    def mean(entry: dict[str, Any]) -> float:
        return np.nan if entry["mean"] is None else entry["mean"]

    errors = np.array(
        [
            [
                [mean(source["nnce"]), mean(source[method]["nppe"]), mean(source[method]["npoe"])]
                for method in METHODS
                for source in (summary[constraint], PAPER[constraint])
            ]
            for constraint in constraints
        ]
    )
    plotting.plot_errors(
        errors,
        list(constraints),
        [f"{label}, {who}" for label in METHODS.values() for who in ("cclearn", "paper")],
        ["NNCE", "NPPE", "NPOE"],
        out_dir / f"{NAME}.png",
        title=f"Three-link arm, test data ({summary['trials']} trials)",
    )
