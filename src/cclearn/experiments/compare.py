"""Step 2 compared: the paper's iterative fit against the closed form of Armesto et al.

On the toy system (three null-space policies, constant constraint, as in :mod:`.toy`) and
on the three-link arm (three selection matrices, "learn α" = state-dependent rows and
"learn Λ" = selection matrix, as in :mod:`.arm`), every trial fits step 1
(:class:`~cclearn.NullSpaceComponent`) once and then fits step 2 four times on the same
training data:

=====================  =========================================================
``iterative``          :class:`~cclearn.ConstraintModel` (Algorithm 1, Levenberg–Marquardt)
``closed_form``        :class:`~cclearn._closed_form.ClosedFormConstraint`
=====================  =========================================================

each on the learnt (ũ_ts, ũ_ns) of step 1 and on the true (u_ts, u_ns), the latter
measuring step 2's accuracy alone. NPPE and NPOE are measured on an independent test set,
S against the truth, and the wall time of each step-2 fit (single-threaded BLAS inside
each worker process, as the runners use).

The arm is run smaller than in :mod:`.arm` by default (25 training and test trajectories,
40 basis functions instead of 50 and 100) so that 50 trials take about three minutes on
two cores: the iterative state-dependent fit dominates the cost (about 2 s per fit at the
paper's size against 0.4 s for the closed form). Each trial runs with single-threaded
BLAS and OpenMP, so that the times are those of one core and workers do not compete.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._closed_form import ClosedFormConstraint
from .._constraints import ConstraintModel
from .._null_space import NullSpaceComponent
from .._plotting import new_figure, save_figure
from .._threads import single_threaded
from ..systems import SELECTION_MATRICES, TOY_POLICIES, ThreeLinkArm, make_arm, make_toy
from ._common import (
    RunClock,
    format_value,
    markdown_table,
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
    "ARM_MODELS",
    "METHODS",
    "NAME",
    "SOURCES",
    "arm_compare_trial",
    "run",
    "toy_compare_trial",
]

NAME = "compare"
#: Step-2 estimators by key, with their labels.
METHODS = {"iterative": "iterative (LM)", "closed_form": "closed form"}
#: Where step 2's input comes from.
SOURCES = {"learnt": "learnt ũ_ns", "true": "true u_ns"}
#: Arm models by key: (label, ``kind``).
ARM_MODELS = {"alpha": ("learn α", "state_dependent"), "lambda": ("learn Λ", "selection")}
METRICS = ("nppe", "npoe")


def _step2(method: str, kind: str, n_basis: int, seed: int, jacobian=None):
    cls = ConstraintModel if method == "iterative" else ClosedFormConstraint
    return cls(kind, n_basis, jacobian=jacobian, random_state=seed)


def _fit_all(
    train, test, U_ts, U_ns, models: dict[str, tuple[str, int, Any]], seed: int, true_s: int
) -> dict[str, Any]:
    """Every model × source × method on the shared step-1 output; errors on ``test``."""
    inputs = {"learnt": (U_ns, U_ts), "true": (train.U_ns, train.U_ts)}
    result: dict[str, Any] = {}
    for model_key, (kind, n_basis, jacobian) in models.items():
        for source, (ns, ts) in inputs.items():
            for method in METHODS:
                estimator = _step2(method, kind, n_basis, seed, jacobian)
                started = time.perf_counter()
                estimator.fit(train.X, ns, ts)
                seconds = time.perf_counter() - started
                result.setdefault(model_key, {}).setdefault(source, {})[method] = {
                    **projection_errors(estimator.predict_projection(test.X), test),
                    "seconds": seconds,
                    "n_constraints": int(estimator.n_constraints_),
                    "s_correct": float(estimator.n_constraints_ == true_s),
                }
    return result


def toy_compare_trial(
    seed: int, policy: str, *, n_train: int = 150, n_test: int = 150, n_basis: int = 16
) -> dict[str, Any]:
    """One toy trial: step 1 once, then both step-2 methods on learnt and true components.

    Parameters
    ----------
    seed : int
        Seeds training data, test data, step 1 and step 2 (independent streams).
    policy : {"linear", "limit_cycle", "sinusoidal"}
    n_train, n_test : int, default=150
    n_basis : int, default=16
        Radial basis functions of step 1.

    Returns
    -------
    dict
        ``{"constant": {source: {method: {"nppe", "npoe", "seconds", "n_constraints",
        "s_correct"}}}}``.
    """
    with single_threaded():
        return _toy_trial(seed, policy, n_train, n_test, n_basis)


def _toy_trial(seed, policy, n_train, n_test, n_basis):
    train_seed, test_seed, step1_seed, step2_seed = split_seed(seed, 4)
    train = make_toy(n_train, policy, random_state=train_seed)
    test = make_toy(n_test, policy, theta=train.info["theta"], random_state=test_seed)
    null_space = NullSpaceComponent(
        n_basis, linear_features=policy == "linear", random_state=step1_seed
    ).fit(train.X, train.U)
    U_ts, U_ns = null_space.decompose(train.X, train.U)
    models = {"constant": ("state_independent", n_basis, None)}
    return _fit_all(train, test, U_ts, U_ns, models, step2_seed, true_s=1)


def arm_compare_trial(
    seed: int, constraint: str, *, n_trajectories: int = 25, n_basis: int = 40
) -> dict[str, Any]:
    """One arm trial: step 1 once, then learn α and learn Λ by both methods and sources.

    Parameters
    ----------
    seed : int
        Seeds training data, test data, step 1 and step 2 (independent streams).
    constraint : {"xz", "xtheta", "ztheta"}
    n_trajectories : int, default=25
        Trajectories of 50 steps, for training and (independently) for testing.
    n_basis : int, default=40
        Radial basis functions of step 1 and of the state-dependent rows.

    Returns
    -------
    dict
        ``{"alpha": {source: {method: {…}}}, "lambda": {…}}`` as for
        :func:`toy_compare_trial`.
    """
    with single_threaded():
        return _arm_trial(seed, constraint, n_trajectories, n_basis)


def _arm_trial(seed, constraint, n_trajectories, n_basis):
    train_seed, test_seed, step1_seed, step2_seed = split_seed(seed, 4)
    train = make_arm(constraint, n_trajectories, random_state=train_seed)
    test = make_arm(constraint, n_trajectories, random_state=test_seed)
    null_space = NullSpaceComponent(n_basis, random_state=step1_seed).fit(train.X, train.U)
    U_ts, U_ns = null_space.decompose(train.X, train.U)
    jacobian = ThreeLinkArm().jacobian
    models = {
        key: (kind, n_basis, jacobian if kind == "selection" else None)
        for key, (_, kind) in ARM_MODELS.items()
    }
    return _fit_all(train, test, U_ts, U_ns, models, step2_seed, true_s=train.n_constraints)


def _summary(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Per model, source and method: mean ± s.d. of errors and time, S-correct rate."""
    out: dict[str, Any] = {}
    for model, by_source in results[0].items():
        for source, by_method in by_source.items():
            for method in by_method:
                runs = [r[model][source][method] for r in results]
                out.setdefault(model, {}).setdefault(source, {})[method] = {
                    **{m: summarise(run[m] for run in runs) for m in (*METRICS, "seconds")},
                    "s_correct": float(np.mean([run["s_correct"] for run in runs])),
                    "n_constraints": [run["n_constraints"] for run in runs],
                    "per_trial": {m: [run[m] for run in runs] for m in (*METRICS, "seconds")},
                }
    return out


def run(
    out_dir: str | os.PathLike,
    *,
    trials: int = 50,
    seed: int = 0,
    jobs: int = 2,
    policies: Sequence[str] = TOY_POLICIES,
    constraints: Sequence[str] = tuple(SELECTION_MATRICES),
    n_samples: int = 150,
    n_trajectories: int = 25,
    arm_basis: int = 40,
    progress: bool = True,
) -> dict[str, Any]:
    """Compare both step-2 methods; write ``compare.json``, ``.md`` and ``.png``.

    Parameters
    ----------
    out_dir : str or path-like
    trials : int, default=50
    seed : int, default=0
    jobs : int, default=2
    policies : sequence of str, default=all toy policies
    constraints : sequence of str, default=all arm constraints
    n_samples : int, default=150
        Toy training and test points.
    n_trajectories : int, default=25
        Arm training and test trajectories (the paper and :mod:`.arm` use 50).
    arm_basis : int, default=40
        Arm basis functions (the paper and :mod:`.arm` use 100).
    progress : bool, default=True

    Returns
    -------
    dict
        The content of ``compare.json``: ``{"toy": {policy: {"constant": {source:
        {method: {"nppe": {"mean", "sd"}, "npoe": …, "seconds": …, "s_correct": rate,
        "n_constraints": [per trial], "per_trial": {…}}}}}}, "arm": {constraint:
        {"alpha": …, "lambda": …}}}`` plus ``seconds`` (and ``trials_run``, ``trials_read_back``),
        ``trials``, ``seed`` and settings.
    """
    out_dir = prepare_output(out_dir)
    seeds = trial_seeds(seed, trials)
    clock = RunClock()
    content: dict[str, Any] = {"toy": {}, "arm": {}}
    for policy in policies:
        results = run_trials(
            toy_compare_trial,
            seeds,
            n_jobs=jobs,
            desc=f"compare toy {policy}",
            progress=progress,
            policy=policy,
            n_train=n_samples,
            n_test=n_samples,
        )
        content["toy"][policy] = _summary(results)
    for constraint in constraints:
        results = run_trials(
            arm_compare_trial,
            seeds,
            n_jobs=jobs,
            desc=f"compare arm {constraint}",
            progress=progress,
            constraint=constraint,
            n_trajectories=n_trajectories,
            n_basis=arm_basis,
        )
        content["arm"][constraint] = _summary(results)
    content.update(
        {
            **clock.summary(),
            "trials": trials,
            "seed": seed,
            "n_samples": n_samples,
            "n_trajectories": n_trajectories,
            "arm_basis": arm_basis,
            "true_n_constraints": {"toy": 1, "arm": 2},
        }
    )
    write_json(out_dir / f"{NAME}.json", content)
    write_text(out_dir / f"{NAME}.md", format_markdown(content))
    _plot(content, out_dir / f"{NAME}.png")
    return content


def _rows(content: dict[str, Any]):
    """(problem, model label, source, method, entry) for every table row, in order."""
    for policy, entry in content["toy"].items():
        for source in SOURCES:
            for method in METHODS:
                yield (
                    f"toy {policy}",
                    "constant",
                    source,
                    method,
                    entry["constant"][source][method],
                )
    for constraint, entry in content["arm"].items():
        for model, (label, _) in ARM_MODELS.items():
            for source in SOURCES:
                for method in METHODS:
                    yield f"arm {constraint}", label, source, method, entry[model][source][method]


def format_markdown(content: dict[str, Any]) -> str:
    """The comparison as one Markdown table (raw errors, mean ± s.d. over trials)."""
    header = ["problem", "model", "step-2 input", "method", "S correct", "NPPE", "NPOE"]
    header.append("step-2 fit time (s)")
    rows, previous = [], None
    for problem, label, source, method, entry in _rows(content):
        key = (problem, label)
        rows.append(
            [
                problem if key != previous else "",
                label if key != previous else "",
                SOURCES[source],
                METHODS[method],
                f"{100 * entry['s_correct']:.0f} %",
                format_value(entry["nppe"]),
                format_value(entry["npoe"]),
                format_value(entry["seconds"]),
            ]
        )
        previous = key
    return (
        f"# Step 2: iterative (paper, Levenberg–Marquardt) vs closed form (Armesto et al.)\n\n"
        f"{content['trials']} trials, seed {content['seed']}; toy: {content['n_samples']} "
        f"training and test points; arm: {content['n_trajectories']} training and test "
        f"trajectories of 50 steps, {content['arm_basis']} basis functions. Both methods "
        "use the same step-1 fit per trial (learnt ũ_ns) or the true components.\n\n"
        + markdown_table(header, rows)
        + "\nErrors are raw (not ×10⁻²) on the test set; S correct is the share of trials "
        "with the true number of constraints (1 toy, 2 arm); times are wall-clock seconds "
        f"of the step-2 fit alone, one core per trial. {run_time_text(content)}.\n"
    )


def _plot(content: dict[str, Any], path) -> None:
    """Log-scale bars of NPPE and step-2 fit time (mean, with s.d. whiskers clipped)."""
    entries = list(_rows(content))
    groups = list(dict.fromkeys(f"{problem}\n{label}" for problem, label, *_ in entries))
    series = [(source, method) for source in SOURCES for method in METHODS]
    figure = new_figure((max(8.0, 1.1 * len(groups)), 7.0))
    axes = figure.subplots(2, 1, sharex=True)
    width = 0.8 / len(series)
    x = np.arange(len(groups))
    colours = {"iterative": "tab:blue", "closed_form": "tab:orange"}
    for (metric, title), ax in zip(
        (("nppe", "NPPE (test)"), ("seconds", "step-2 fit time (s)")), axes, strict=True
    ):
        for k, (source, method) in enumerate(series):
            values = np.full(len(groups), np.nan)
            for problem, label, src, meth, entry in entries:
                if (src, meth) == (source, method) and entry[metric]["mean"] is not None:
                    values[groups.index(f"{problem}\n{label}")] = entry[metric]["mean"]
            ax.bar(
                x + (k - (len(series) - 1) / 2) * width,
                np.maximum(values, 1e-35),
                width,
                color=colours[method],
                alpha=1.0 if source == "learnt" else 0.45,
                hatch="" if source == "learnt" else "//",
                label=f"{METHODS[method]}, {SOURCES[source]}",
            )
        ax.set_yscale("log")
        ax.set_ylabel(title)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8, ncol=4, loc="lower center", bbox_to_anchor=(0.5, 1.0))
    axes[1].set_xticks(x, groups, fontsize=8)
    figure.suptitle(f"Step 2: iterative vs closed form ({content['trials']} trials, mean)")
    save_figure(figure, path, dpi=110)
