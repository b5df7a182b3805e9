"""Table 2 on a 7-joint arm: selection constraints of 1 to 5 operational-space rows.

The protocol of :mod:`cclearn.experiments.arm` on :func:`cclearn.systems.make_seven_dof`
(the KUKA LBR iiwa 14 by default): per trial 50 training and 50 independent test
trajectories of 50 steps, 100 basis functions. "Learn α" is a
:class:`~cclearn.ProjectionLearner` with a state-dependent constraint on the 7-D actions
(up to 6 hyperspherical angles per vector); "learn Λ" shares its step 1 and fits step 2
again as a ``"selection"`` :class:`~cclearn.ConstraintModel` Ã(q) = Λ J(q) with the arm's
6-row Jacobian, seeded with α's step-2 seed. A third, diagnostic fit, "learn Λ (true
u_ns)", runs the same step 2 on the simulator's u_ns and u_ts: it tells the errors of
step 1 from those of step 2. These three are the paper's method, without cclearn's
refinement.

"Learn Λ, refined" is what ``ProjectionLearner("selection", refine="rank")`` does, on the
same step 1: step 2 with all six rows, then S and Λ chosen by the refinement
(:func:`cclearn._refine.refine_rank`), which asks Ñ u, not step 1's ũ_ns, to be smooth.

"Learn α" fits its rows with eq. (7), as the paper's Algorithm 1 does
(``objective="ns"``, :data:`ALPHA_OBJECTIVE`). The library's default ``objective="auto"``
also fits them with eq. (9) here, where S < Q − 1 leaves rows that eq. (7) cannot pin,
and ``benchmarks/lwr_alpha_objective.py`` measured both: on trials 0 and 1 ``"auto"``
found the one normal row (NPPE 0.0115 against 0.134) but returned eq. (9)'s three rows
on one trial of position and yaw with NPPE 1.24 (eq. (7)'s: 0.169), and eq. (7)'s rows
elsewhere. So the published table keeps eq. (7)'s rows (the arms guide).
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
from .._refine import refine_rank
from ..kinematics import iiwa14, panda
from ..systems.seven_dof import SEVEN_DOF_CONSTRAINTS, make_seven_dof
from ._common import (
    FAILURE_FACTOR,
    RunClock,
    format_median,
    format_value,
    markdown_table,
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
    "ALPHA_OBJECTIVE",
    "ARMS",
    "CONSTRAINTS",
    "GOAL",
    "LAMBDA_TOL",
    "METHODS",
    "NAME",
    "alpha_learner",
    "lwr_trial",
    "run",
]

NAME = "lwr"
CONSTRAINTS = tuple(SEVEN_DOF_CONSTRAINTS)
#: The 7-joint arms by name.
ARMS = {"iiwa14": iiwa14, "panda": panda}
#: Method keys and their labels in the tables.
METHODS = {
    "lambda_refined": "learn Λ, refined (cclearn)",
    "alpha": "learn α",
    "lambda": "learn Λ",
    "lambda_tol": "learn Λ (tol 1e-2)",
    "lambda_true": "learn Λ (true u_ns)",
}
#: ``tol`` of learn Λ's rank rule: a row is kept while eq. (9) rises by at most tol × the
#: energy Σ‖ũ_ns‖² + Σ‖ũ_ts‖²; the library's 1e-2 is the null-space energy itself of
#: these data (see the guide ``docs/guides/arms.md``).
LAMBDA_TOL = 3e-3
#: Step 1's ``task_weight``: with two to six free directions, eq. (5) alone cannot tell
#: u_ns from its projections onto part of the null space, and ``"auto"`` keeps the smallest
#: of τ = 0, 1e-5 and 1e-3 whose fit has not shrunk
#: (:func:`cclearn._null_space.choose_task_weight`; measured with
#: ``benchmarks/auto_task_weight.py``).
TASK_WEIGHT = "auto"
#: Learn α's row objective: eq. (7), the paper's (see the module notes for why not "auto").
ALPHA_OBJECTIVE = "ns"
#: The goal of the issue: S right in this share of trials, learn-Λ NPPE below this value
#: (checked on cclearn's learn Λ, ``"lambda_refined"``, and on the paper's, ``"lambda"``).
GOAL = {"s_right": 0.98, "nppe": 1e-3}


def alpha_learner(
    model_seed: int,
    *,
    n_basis: int = 100,
    task_weight: float | str = TASK_WEIGHT,
    constraint_basis: int | None = None,
) -> ProjectionLearner:
    """Learn α of :func:`lwr_trial`, unfitted: the paper's method on the 7-D actions (a
    state-dependent constraint with rows of :data:`ALPHA_OBJECTIVE`, no refinement)."""
    return ProjectionLearner(
        kind="state_dependent",
        n_basis=n_basis,
        objective=ALPHA_OBJECTIVE,
        task_weight=task_weight,
        constraint_basis=constraint_basis,
        random_state=model_seed,
        refine=False,
    )


def lwr_trial(
    seed: int,
    constraint: str,
    *,
    arm: str = "iiwa14",
    n_trajectories: int = 50,
    n_steps: int = 50,
    n_basis: int = 100,
    constraint_basis: int | None = None,
    task_weight: float | str = TASK_WEIGHT,
    refine_removal: float = 0.0,
) -> dict[str, Any]:
    """One trial for one constraint.

    Parameters
    ----------
    seed : int
        Seeds the training data, the test data and the learners (independent streams).
    constraint : str
        A key of :data:`cclearn.systems.seven_dof.SEVEN_DOF_CONSTRAINTS`.
    arm : {"iiwa14", "panda"}, default="iiwa14"
    n_trajectories : int, default=50
        Trajectories for training and (independently) for testing.
    n_steps : int, default=50
    n_basis : int, default=100
    constraint_basis : int or None, default=None
        Basis functions of learn α's constraint; None uses step 1's (the paper's
        protocol). A small one makes learn α fast (for the tests).
    task_weight : float or "auto", default=TASK_WEIGHT
        Step 1's ``task_weight`` (:class:`~cclearn.ProjectionLearner`).
    refine_removal : float, default=0.0
        The ``removal`` of cclearn's learn Λ (:func:`cclearn._refine.refine_rank`, as
        ``ProjectionLearner(refine_removal=…)``); 0 is what ``cclearn reproduce lwr``
        runs.

    Returns
    -------
    dict
        ``nnce``, ``seconds`` (``{"alpha", "lambda"}``), ``task_weight`` (step 1's
        choice) and for each method of :data:`METHODS` ``{"nppe", "npoe",
        "n_constraints"}``.
    """
    chain = ARMS[arm]()
    train_seed, test_seed, model_seed = split_seed(seed, 3)
    options = {"arm": chain, "n_steps": n_steps}
    train = make_seven_dof(constraint, n_trajectories, random_state=train_seed, **options)
    test = make_seven_dof(constraint, n_trajectories, random_state=test_seed, **options)
    jacobian = chain.jacobian_function()
    started = time.perf_counter()
    alpha = alpha_learner(
        model_seed, n_basis=n_basis, task_weight=task_weight, constraint_basis=constraint_basis
    ).fit(train.X, train.U)
    middle = time.perf_counter()
    U_ts, U_ns = alpha.decompose(train.X, train.U)
    selection = {"kind": "selection", "jacobian": jacobian}
    selection["random_state"] = alpha.constraint_.random_state
    models = {
        "alpha": alpha,
        "lambda": ConstraintModel(**selection, tol=LAMBDA_TOL).fit(train.X, U_ns, U_ts),
    }
    ended = time.perf_counter()
    # cclearn's learn Λ: all six rows, then S and Λ by the refinement, on step 1's basis
    full = ConstraintModel(**selection, n_constraints=6, tol=LAMBDA_TOL)
    full.fit(train.X, U_ns, U_ts)
    step1 = copy.deepcopy(alpha.null_space_)
    models["lambda_refined"], _ = refine_rank(
        full, step1, train.X, train.U, random_state=model_seed, removal=refine_removal
    )
    refined = time.perf_counter()
    models["lambda_tol"] = ConstraintModel(**selection).fit(train.X, U_ns, U_ts)
    models["lambda_true"] = ConstraintModel(**selection, tol=LAMBDA_TOL).fit(
        train.X, train.U_ns, train.U_ts
    )
    predicted = alpha.predict_null_space(test.X)
    result: dict[str, Any] = {
        "nnce": metrics.nnce(test.U_ns, predicted, test.U),
        # ũ_ns after the refinement: the smooth fit of Ñ u
        "nnce_refined": metrics.nnce(test.U_ns, step1.predict(test.X), test.U),
        # the error relative to u_ns itself: NNCE divides by the variance of u, of which
        # u_ns is a small share on these data
        "ns_error": float(np.sum((predicted - test.U_ns) ** 2) / np.sum(test.U_ns**2)),
        # what predicting nothing scores: ũ_ns = 0 (NNCE) and Ñ = 0 (NPPE)
        "baseline": {
            "nnce": metrics.nnce(test.U_ns, np.zeros_like(test.U_ns), test.U),
            "nppe": metrics.nppe(test.N, np.zeros_like(test.N), test.Pi, test.U),
        },
        "seconds": {
            "alpha": middle - started,
            "lambda": ended - middle,
            "lambda_refined": (ended - middle) + (refined - ended),
        },
        "task_weight": float(alpha.null_space_.task_weight_),
    }
    for method, model in models.items():
        result[method] = {
            **projection_errors(model.predict_projection(test.X), test),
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
    arm: str = "iiwa14",
    n_trajectories: int = 50,
    n_steps: int = 50,
    n_basis: int = 100,
    constraint_basis: int | None = None,
    task_weight: float | str = TASK_WEIGHT,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the 7-DOF Table 2; write ``lwr.json``, ``lwr.md`` and ``lwr.png``.

    Returns
    -------
    dict
        The content of the JSON file: per constraint ``{"rows", "true_n_constraints",
        "nnce": summary, "<method>": {"nppe", "npoe", "s_right"}, "n_constraints":
        {method: [per trial]}, "seconds": {"alpha", "lambda"}, "per_trial": {…}}`` (a
        summary is ``{"mean", "sd", "median", "failed"}``), plus ``seconds`` (and ``trials_run``,
        ``trials_read_back``), ``trials``, ``seed``, ``arm``, the sizes and ``goal``.
    """
    if arm not in ARMS:
        raise ValueError(f"arm must be one of {tuple(ARMS)}, got {arm!r}.")
    out_dir = prepare_output(out_dir)
    seeds = trial_seeds(seed, trials)
    clock = RunClock()
    summary: dict[str, Any] = {}
    for constraint in constraints:
        results = run_trials(
            lwr_trial,
            seeds,
            n_jobs=jobs,
            desc=f"lwr {constraint}",
            progress=progress,
            constraint=constraint,
            arm=arm,
            n_trajectories=n_trajectories,
            n_steps=n_steps,
            n_basis=n_basis,
            constraint_basis=constraint_basis,
            task_weight=task_weight,
        )
        rows = SEVEN_DOF_CONSTRAINTS[constraint]
        summary[constraint] = _summarise_constraint(results, len(rows))
        summary[constraint]["rows"] = list(rows)
    summary.update(
        {
            **clock.summary(),
            "trials": trials,
            "seed": seed,
            "arm": arm,
            "n_trajectories": n_trajectories,
            "n_steps": n_steps,
            "n_basis": n_basis,
            "constraint_basis": constraint_basis,
            "task_weight": task_weight,
            "goal": GOAL,
        }
    )
    write_json(out_dir / f"{NAME}.json", summary)
    write_text(out_dir / f"{NAME}.md", format_markdown(summary, constraints))
    _plot(summary, constraints, out_dir)
    return summary


def _summarise_constraint(results: list[dict[str, Any]], true_s: int) -> dict[str, Any]:
    entry: dict[str, Any] = {
        "true_n_constraints": true_s,
        "nnce": summarise(r["nnce"] for r in results),
        "nnce_refined": summarise(r["nnce_refined"] for r in results),
        "ns_error": summarise(r["ns_error"] for r in results),
        "baseline": {m: summarise(r["baseline"][m] for r in results) for m in ("nnce", "nppe")},
        "seconds": {
            part: summarise(r["seconds"][part] for r in results)
            for part in ("alpha", "lambda", "lambda_refined")
        },
        "n_constraints": {
            method: [r[method]["n_constraints"] for r in results] for method in METHODS
        },
        "task_weights": [r["task_weight"] for r in results],
        "per_trial": {
            "nnce": [r["nnce"] for r in results],
            "nnce_refined": [r["nnce_refined"] for r in results],
            "ns_error": [r["ns_error"] for r in results],
            "baseline": {m: [r["baseline"][m] for r in results] for m in ("nnce", "nppe")},
            **{
                method: {m: [r[method][m] for r in results] for m in ("nppe", "npoe")}
                for method in METHODS
            },
        },
    }
    for method in METHODS:
        found = entry["n_constraints"][method]
        entry[method] = {
            **{m: summarise(r[method][m] for r in results) for m in ("nppe", "npoe")},
            "s_right": float(np.mean([s == true_s for s in found])),
        }
    return entry


def _distance_to_goal(entry: dict[str, Any], method: str = "lambda") -> str:
    """How far ``method`` (a learn-Λ key of :data:`METHODS`) is from :data:`GOAL`."""
    lam = entry[method]
    parts = []
    if lam["s_right"] < GOAL["s_right"]:
        parts.append(f"S right {lam['s_right']:.0%} < {GOAL['s_right']:.0%}")
    mean, median = lam["nppe"]["mean"], lam["nppe"]["median"]
    if mean is not None and mean >= GOAL["nppe"]:
        parts.append(
            f"NPPE mean {mean / GOAL['nppe']:.3g}×, median {median / GOAL['nppe']:.3g}× the goal"
        )
    return "met" if not parts else "; ".join(parts)


def format_markdown(summary: dict[str, Any], constraints: Sequence[str]) -> str:
    """The 7-DOF Table 2 as Markdown, raw units."""
    header = [
        "constraint (rows)",
        "method",
        "S right",
        "S found",
        "NNCE",
        "ũ_ns error",
        "NPPE",
        "NPPE median",
        "NPPE of Ñ = 0",
        "NPOE",
        "NPOE median",
        "fit s",
        "goal",
    ]
    names = ("v_x", "v_y", "v_z", "ω_x", "ω_y", "ω_z")
    table_rows = []
    for constraint in constraints:
        entry = summary[constraint]
        for k, (method, label) in enumerate(METHODS.items()):
            found = entry["n_constraints"][method]
            seconds = method if method in entry["seconds"] else None
            # step 1's NNCE on learn α's row; the refined ũ_ns (the smooth fit of Ñ u) on
            # cclearn's
            nnce = {"alpha": "nnce", "lambda_refined": "nnce_refined"}.get(method)
            goal = (
                _distance_to_goal(entry, method) if method in ("lambda", "lambda_refined") else ""
            )
            table_rows.append(
                [
                    f"{constraint} ({', '.join(names[r] for r in entry['rows'])}; "
                    f"S = {entry['true_n_constraints']})"
                    if k == 0
                    else "",
                    label,
                    f"{entry[method]['s_right']:.0%}",
                    ", ".join(f"{s}: {found.count(s)}×" for s in sorted(set(found))),
                    f"{format_value(entry[nnce])} (median {format_median(entry[nnce])})"
                    if nnce and nnce in entry
                    else "",
                    format_median(entry["ns_error"]) if k == 0 else "",
                    format_value(entry[method]["nppe"]),
                    format_median(entry[method]["nppe"]),
                    format_median(entry["baseline"]["nppe"]) if k == 0 else "",
                    format_value(entry[method]["npoe"]),
                    format_median(entry[method]["npoe"]),
                    f"{entry['seconds'][seconds]['median']:.1f}" if seconds else "",
                    goal,
                ]
            )
    return (
        f"# Table 2 on a 7-joint arm ({summary['arm']}; {summary['trials']} trials, seed "
        f"{summary['seed']}, {summary['n_trajectories']} training and test trajectories of "
        f"{summary['n_steps']} steps, {summary['n_basis']} basis functions)\n\n"
        + markdown_table(header, table_rows)
        + "\nErrors are raw, mean ± s.d. over trials on the test set, with the median and the "
        f"share of failed trials (error above {FAILURE_FACTOR:g}× the median). *learn Λ, "
        "refined (cclearn)*: ProjectionLearner('selection', refine='rank') on the same step "
        "1, S and Λ chosen by the refinement (Ñ u smooth); its NNCE is of the refined ũ_ns "
        "(the smooth fit of Ñ u). The other rows are the paper's method; the NNCE on learn "
        "α's row is step 1's, which all of them share. ũ_ns error: median of "
        "Σ‖ũ_ns − u_ns‖² / Σ‖u_ns‖², step 1's error relative to the null-space motion "
        "itself. NPPE of Ñ = 0: the median NPPE of "
        "predicting no null space at all (as NNCE of ũ_ns = 0, the share of u_ns in the "
        "variance of u), the level below which a fit has learnt something. learn Λ uses tol "
        f"{LAMBDA_TOL:g}; *learn Λ (tol 1e-2)* is the same fit with the library's default "
        "tol. *learn Λ (true u_ns)* is learn Λ's step 2 on the "
        "simulator's u_ns and u_ts, a diagnostic of step 2 alone. fit s: median seconds of "
        "the fit (learn α: both steps; learn Λ: its step 2; refined: step 2, step 2 with "
        "six rows and the refinement). Goal: S right in at least "
        f"{GOAL['s_right']:.0%} of trials and learn-Λ NPPE below {GOAL['nppe']:g} (for "
        "cclearn's and the paper's learn Λ). "
        f"Step 1 with task_weight={summary.get('task_weight', 0.0)!r}: "
        + _task_weights_kept(summary, constraints)
        + f". {run_time_text(summary)}.\n"
    )


def _task_weights_kept(summary: dict[str, Any], constraints: Sequence[str]) -> str:
    """How often each constraint's step 1 kept a positive task weight, in words."""
    parts = []
    for constraint in constraints:
        kept = summary[constraint].get("task_weights", [])
        parts.append(f"{constraint} {sum(w > 0 for w in kept)}/{len(kept)}")
    return "τ > 0 kept in " + ", ".join(parts)


def _plot(summary: dict[str, Any], constraints: Sequence[str], out_dir) -> None:
    def mean(entry: dict[str, Any]) -> float:
        return np.nan if entry["mean"] is None else entry["mean"]

    def nnce(c: str, method: str) -> float:
        # the refined fit has its own ũ_ns; the true components have no NNCE to show
        if method == "lambda_true":
            return np.nan
        return mean(summary[c]["nnce_refined" if method == "lambda_refined" else "nnce"])

    errors = np.array(
        [
            [
                [
                    nnce(c, method),
                    mean(summary[c][method]["nppe"]),
                    mean(summary[c][method]["npoe"]),
                ]
                for method in METHODS
            ]
            for c in constraints
        ]
    )
    plot_errors(
        errors,
        list(constraints),
        list(METHODS.values()),
        ["NNCE", "NPPE", "NPOE"],
        out_dir / f"{NAME}.png",
        title=f"7-joint arm ({summary['arm']}), test data ({summary['trials']} trials)",
    )
