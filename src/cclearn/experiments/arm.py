"""Paper Table 2: the three-link arm under three task constraints (§4.3).

Per trial, 50 training and 50 independent test trajectories of 50 steps. "Learn α" is a
:class:`~cclearn.ProjectionLearner` with a state-dependent constraint; "learn Λ" shares its
step 1 (the null-space component) and fits only step 2 again, as a ``"selection"``
:class:`~cclearn.ConstraintModel` Ã(q) = Λ J(q) with the arm's Jacobian, seeded with the
step-2 seed the α learner drew (as ``cclearn demo`` does).
"""

from __future__ import annotations

import copy
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import metrics
from .._constraints import ConstraintModel
from .._projection import ProjectionLearner
from .._refine import refine_with_null_space
from ..systems import SELECTION_MATRICES, ThreeLinkArm, make_arm
from ..systems.arm import DEFAULT_DT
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

__all__ = [
    "COARSE_NAME",
    "CONSTRAINTS",
    "METHODS",
    "NAME",
    "PAPER",
    "VARIANTS",
    "arm_trial",
    "fit_arm",
    "run",
    "run_coarse",
]

NAME = "arm"
#: Table 2 again with the coarser time step that earlier versions used (protocol check).
COARSE_NAME = "arm-dt0.1"
COARSE_DT = 0.1
CONSTRAINTS = tuple(SELECTION_MATRICES)
#: Method keys and their labels in the tables.
METHODS = {"alpha": "learn α", "lambda": "learn Λ"}
#: The two fits of each trial: the paper's method, and with :mod:`cclearn._refine`.
VARIANTS = {"paper": "paper", "refined": "refined"}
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
    refine: bool = True,
    n_jobs: int | None = None,
) -> tuple[ProjectionLearner, ConstraintModel]:
    """Fit "learn α" and, on its (ũ_ts, ũ_ns), "learn Λ"; return both models.

    ``refine`` applies :mod:`cclearn._refine` to both (``False``: the paper's method
    alone). ``timings``, if given, receives the seconds of each fit under ``"alpha"`` and
    ``"lambda"`` (the latter step 2 and its refinement only). ``n_jobs``: threads of each
    fit (the same models for every value).
    """
    started = time.perf_counter()
    alpha = ProjectionLearner(
        kind="state_dependent",
        n_basis=n_basis,
        random_state=random_state,
        refine=False,
        n_jobs=n_jobs,
    ).fit(X, U)
    alpha_seconds = time.perf_counter() - started
    started = time.perf_counter()
    # learn Λ on the paper's decomposition, before α's refinement, as arm_trial does
    selection = _fit_lambda(alpha, X, U, n_jobs)
    lambda_seconds = time.perf_counter() - started
    if refine:
        started = time.perf_counter()
        alpha.refine_fit(X, U)
        alpha_seconds += time.perf_counter() - started
        started = time.perf_counter()
        _refine_lambda(selection, alpha, X, U)
        lambda_seconds += time.perf_counter() - started
    if timings is not None:
        timings["alpha"], timings["lambda"] = alpha_seconds, lambda_seconds
    return alpha, selection


def _fit_lambda(alpha: ProjectionLearner, X, U, n_jobs: int | None = None) -> ConstraintModel:
    """Learn Λ on the decomposition of the α learner, with its step-2 seed."""
    U_ts, U_ns = alpha.decompose(X, U)
    return ConstraintModel(
        kind="selection",
        jacobian=ThreeLinkArm().jacobian,
        random_state=alpha.constraint_.random_state,
        n_jobs=n_jobs,
    ).fit(X, U_ns, U_ts)


def _refine_lambda(selection: ConstraintModel, alpha: ProjectionLearner, X, U) -> None:
    """Refine learn Λ in place (:mod:`cclearn._refine`) with α's step-1 basis, leaving α's
    ũ_ns as it is (learn Λ shares it)."""
    refine_with_null_space(
        selection,
        alpha.null_space_,
        X,
        U,
        random_state=alpha.random_state,
        update_null_space=False,
    )


def _refined(alpha, selection, X, U):
    """Copies of both models refined by :mod:`cclearn._refine`."""
    alpha = copy.deepcopy(alpha).refine_fit(X, U)
    selection = copy.deepcopy(selection)
    _refine_lambda(selection, alpha, X, U)
    return alpha, selection


def arm_trial(
    seed: int,
    constraint: str,
    *,
    n_trajectories: int = 50,
    n_basis: int = 100,
    dt: float = DEFAULT_DT,
    task_weight: float | str = 0.0,
) -> dict[str, Any]:
    """One trial of Table 2 for one constraint, by the paper's method and refined.

    Parameters
    ----------
    seed : int
        Seeds the training data, the test data and the learners (independent streams).
    constraint : {"xz", "xtheta", "ztheta"}
    n_trajectories : int, default=50
        Trajectories of 50 steps, for training and (independently) for testing.
    n_basis : int, default=100
    dt : float, default=DEFAULT_DT
        Time step of the simulated trajectories.
    task_weight : float or "auto", default=0.0
        Step 1's ``task_weight`` (:class:`~cclearn.ProjectionLearner`); 0 is the
        paper's objective (``benchmarks/arm_task_weight.py`` compares the others).

    Returns
    -------
    dict
        For each variant in :data:`VARIANTS`: ``nnce``, ``seconds``, and for ``alpha``
        and ``lambda`` ``{"nppe", "npoe", "n_constraints"}``.
    """
    train_seed, test_seed, model_seed = split_seed(seed, 3)
    train = make_arm(constraint, n_trajectories, dt=dt, random_state=train_seed)
    test = make_arm(constraint, n_trajectories, dt=dt, random_state=test_seed)
    started = time.perf_counter()
    alpha = ProjectionLearner(
        kind="state_dependent",
        n_basis=n_basis,
        task_weight=task_weight,
        random_state=model_seed,
        refine=False,
    ).fit(train.X, train.U)
    selection = _fit_lambda(alpha, train.X, train.U)
    middle = time.perf_counter()
    refined = _refined(alpha, selection, train.X, train.U)
    ended = time.perf_counter()
    result: dict[str, Any] = {}
    for variant, (learner, lam, seconds) in (
        ("paper", (alpha, selection, middle - started)),
        ("refined", (*refined, ended - started)),
    ):
        entry: dict[str, Any] = {
            "nnce": metrics.nnce(test.U_ns, learner.predict_null_space(test.X), test.U),
            "seconds": seconds,
        }
        for method, model in (("alpha", learner), ("lambda", lam)):
            entry[method] = {
                **projection_errors(model.predict_projection(test.X), test),
                "n_constraints": int(model.n_constraints_),
            }
        result[variant] = entry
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
    dt: float = DEFAULT_DT,
    name: str = NAME,
    progress: bool = True,
) -> dict[str, Any]:
    """Reproduce Table 2; write ``<name>.json``, ``<name>.md`` and ``<name>.png``.

    Returns
    -------
    dict
        The content of the JSON file: per constraint and variant (``"paper"``: the
        paper's method; ``"refined"``: with :mod:`cclearn._refine`) ``{"nnce": summary,
        "alpha": {"nppe": …, "npoe": …}, "lambda": {…}, "n_constraints": {"alpha": [per
        trial], "lambda": […]}, "seconds": summary, "per_trial": {…}}`` (a summary is
        ``{"mean", "sd", "median", "failed"}``), plus ``seconds`` (and ``trials_run``,
        ``trials_read_back``), ``trials``, ``seed``, ``dt``.
    """
    out_dir = prepare_output(out_dir)
    seeds = trial_seeds(seed, trials)
    clock = RunClock()
    summary: dict[str, Any] = {}
    for constraint in constraints:
        results = run_trials(
            arm_trial,
            seeds,
            n_jobs=jobs,
            desc=f"arm {constraint} (dt {dt:g} s)",
            progress=progress,
            constraint=constraint,
            n_trajectories=n_trajectories,
            n_basis=n_basis,
            dt=dt,
        )
        summary[constraint] = {
            variant: _summarise_variant([r[variant] for r in results]) for variant in VARIANTS
        }
        summary[constraint]["true_n_constraints"] = 2
    summary.update(
        {
            **clock.summary(),
            "trials": trials,
            "seed": seed,
            "dt": dt,
            "n_trajectories": n_trajectories,
            "n_basis": n_basis,
            "paper": {constraint: PAPER[constraint] for constraint in constraints},
        }
    )
    write_json(out_dir / f"{name}.json", summary)
    write_text(out_dir / f"{name}.md", format_markdown(summary, constraints))
    _plot(summary, constraints, out_dir, name)
    return summary


def run_coarse(out_dir: str | os.PathLike, **options: Any) -> dict[str, Any]:
    """:func:`run` with the arm simulated at dt = 0.1 s, written as ``arm-dt0.1.*``.

    The paper gives no time step; this is the sensitivity check beside the default
    (see :mod:`cclearn.systems.arm`).
    """
    return run(out_dir, **{**options, "dt": COARSE_DT, "name": COARSE_NAME})


def _summarise_variant(results: list[dict[str, Any]]) -> dict[str, Any]:
    entry: dict[str, Any] = {
        "nnce": summarise(r["nnce"] for r in results),
        "seconds": summarise(r["seconds"] for r in results),
    }
    for method in METHODS:
        entry[method] = {
            metric: summarise(r[method][metric] for r in results) for metric in ("nppe", "npoe")
        }
    entry["n_constraints"] = {
        method: [r[method]["n_constraints"] for r in results] for method in METHODS
    }
    # per-trial errors show the outliers that a mean and s.d. blur
    entry["per_trial"] = {
        "nnce": [r["nnce"] for r in results],
        **{
            method: {metric: [r[method][metric] for r in results] for metric in ("nppe", "npoe")}
            for method in METHODS
        },
    }
    return entry


def format_markdown(summary: dict[str, Any], constraints: Sequence[str]) -> str:
    """Table 2 as Markdown: ours (both variants) beside the paper's, raw units."""
    header = [
        "constraint",
        "method",
        "variant",
        "S found (true 2)",
        "NNCE ours",
        "NNCE paper",
        "NPPE ours",
        "NPPE median",
        "NPPE paper",
        "NPOE ours",
        "NPOE paper",
        "fit s",
    ]
    rows = []
    for constraint in constraints:
        paper = PAPER[constraint]
        first = True
        for method, label in METHODS.items():
            for variant, variant_label in VARIANTS.items():
                ours = summary[constraint][variant]
                found = ours["n_constraints"][method]
                rows.append(
                    [
                        constraint if first else "",
                        label,
                        variant_label,
                        ", ".join(f"{s}: {found.count(s)}×" for s in sorted(set(found))),
                        f"{format_value(ours['nnce'])} (median {format_median(ours['nnce'])})"
                        if method == "alpha"
                        else "",
                        format_value(paper["nnce"]) if first else "",
                        format_value(ours[method]["nppe"]),
                        format_median(ours[method]["nppe"]),
                        format_value(paper[method]["nppe"]),
                        format_value(ours[method]["npoe"]),
                        format_value(paper[method]["npoe"]),
                        f"{ours['seconds']['median']:.1f}" if method == "alpha" else "",
                    ]
                )
                first = False
    return (
        f"# Table 2: three-link arm ({summary['trials']} trials, seed {summary['seed']}, "
        f"dt {summary['dt']:g} s, {summary['n_trajectories']} training and test "
        f"trajectories, {summary['n_basis']} basis functions)\n\n"
        + markdown_table(header, rows)
        + "\nErrors are raw (not ×10⁻²), mean ± s.d. over trials on the test set, with the "
        f"median and the share of failed trials (error above {FAILURE_FACTOR:g}× the median); "
        "the paper's Table 2 values are divided by 100 to match. *paper* is the paper's "
        "method; *refined* adds `cclearn.refine_constraint` (learn α and learn Λ each "
        "refined with the observations; ũ_ns re-estimated from the refined α). NNCE is step 1's "
        "(re-estimated for *refined*); learn Λ shares it. fit s: median seconds of one "
        "trial's fits (both methods; *refined* includes the paper's fits it starts from). "
        f"{run_time_text(summary)}.\n"
    )


def _plot(summary: dict[str, Any], constraints: Sequence[str], out_dir, name: str) -> None:
    def mean(entry: dict[str, Any]) -> float:
        return np.nan if entry["mean"] is None else entry["mean"]

    sources = [
        (f"{label}, {who}", method, source)
        for method, label in METHODS.items()
        for who, source in (
            ("cclearn refined", "refined"),
            ("cclearn paper method", "paper"),
            ("paper", None),
        )
    ]
    errors = np.array(
        [
            [
                [mean(entry["nnce"]), mean(entry[method]["nppe"]), mean(entry[method]["npoe"])]
                for _, method, source in sources
                for entry in [PAPER[constraint] if source is None else summary[constraint][source]]
            ]
            for constraint in constraints
        ]
    )
    plot_errors(
        errors,
        list(constraints),
        [label for label, _, _ in sources],
        ["NNCE", "NPPE", "NPOE"],
        out_dir / f"{name}.png",
        title=f"Three-link arm, test data ({summary['trials']} trials, dt {summary['dt']:g} s)",
    )
