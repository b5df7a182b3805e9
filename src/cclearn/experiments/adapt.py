"""Adaptation (paper §2 and §4.3): reuse a learnt Ñ and a learnt π̃ in new situations.

From the training data alone — states and actions — a :class:`~cclearn.ProjectionLearner`
learns ũ_ns and Ñ, and a :class:`~cclearn._policy.PolicyLearner` learns π̃ from ũ_ns. Test
start states are then rolled out under the ground truth and under the learnt pieces:

====================  ===========================================  ==========================
scenario              ground truth                                 prediction
====================  ===========================================  ==========================
``reproduce``         N, π, the data's task                        Ñ, π̃, the data's task
``new_constraint``    N′ (a constraint not in the data), π         N′, π̃
``new_task``          N, π, a task b′ not in the data              Ñ, π̃, b′
``both``              N′, π, b′                                    N′, π̃, b′
====================  ===========================================  ==========================

A new constraint has to be given (it cannot be learnt without data under it); what is
tested there is the learnt policy. Under one constant constraint π is observed only inside
the null space (see :mod:`cclearn._policy`), so π̃ cannot transfer to N′; the ``pooled``
variant learns π̃ from data under three constraint angles, one ProjectionLearner per data
set, which makes π identifiable.

Toy system (§4.2), per trial: training angle θ₀ ~ U(0, π]; pooled angles θ₀ + kπ/3,
k = 0, 1, 2, 150 samples each (so the pooled variant has three times the data); new angle
θ′ = θ₀ + δ, δ ~ U[π/4, 3π/4]; the data's task is b = 0.1 (ρ* − α̂·x) with ρ* ~ U[−2, 2]
per trajectory; the new task b′ = 1.0 (0.5 − α̂·x) is ten times stiffer with a fixed target.
Tasks are given to :func:`cclearn.simulate.simulate` as the velocity v = α̂ b. Trajectories
start at 20 test states and run 100 steps of dt = 0.05.

Three-link arm (§4.3), per trial: a ``kind="selection"`` ProjectionLearner on 50 "xz"
trajectories, π̃ on its ũ_ns (``single``), or on the ũ_ns of those and of 50 "ztheta"
trajectories, each learnt by its own ProjectionLearner (``pooled``); new constraint "xtheta"
(in neither); new target r′ = (−1, 2) in (x, z)
(r′ = −1 in x for "xtheta", the trajectory's own orientation target kept); rolled out with
:func:`cclearn.systems.rollout` from 5 test start states for 50 steps. The ``oracle``
variant fits π̃ to the true u_ns, showing what the state-dependent constraint alone
identifies.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import metrics
from .._plotting import new_figure, save_figure
from .._policy import PolicyLearner
from .._projection import ProjectionLearner
from .._simulate import constraint_projection, simulate
from ..systems import (
    DEFAULT_GAIN,
    TASK_GAIN,
    ThreeLinkArm,
    limit_cycle_policy,
    linear_policy,
    make_arm,
    make_toy,
    rollout,
    selection_rows,
)
from ._common import (
    RunClock,
    markdown_table,
    prepare_output,
    run_time_text,
    run_trials,
    split_seed,
    summarise,
    trial_seeds,
    write_json,
    write_text,
)

__all__ = [
    "ARM_NEW_CONSTRAINT",
    "ARM_POOLED_CONSTRAINT",
    "ARM_NEW_TARGET",
    "MODELS",
    "NAME",
    "NEW_TASK_GAIN",
    "NEW_TASK_TARGET",
    "SCENARIOS",
    "TOY_POLICIES",
    "arm_trial",
    "plot_adaptation",
    "run",
    "toy_trial",
]

NAME = "adapt"
SCENARIOS = {
    "reproduce": "data's constraint and task",
    "new_constraint": "new constraint",
    "new_task": "new task",
    "both": "new constraint and task",
}
#: Policy models compared (see :class:`~cclearn._policy.PolicyLearner`).
MODELS = ("rbf", "local_linear")
TOY_POLICIES = {"limit_cycle": limit_cycle_policy, "linear": linear_policy}
TOY_VARIANTS = {"single": "one angle", "pooled": "3 angles pooled"}
ARM_VARIANTS = {
    "single": "xz, learnt ũ_ns",
    "pooled": "xz + ztheta pooled, learnt ũ_ns",
    "oracle": "xz, true u_ns",
}
#: New task of the toy system, b′ = NEW_TASK_GAIN (NEW_TASK_TARGET − α̂·x).
NEW_TASK_GAIN = 1.0
NEW_TASK_TARGET = 0.5
ARM_CONSTRAINT = "xz"
ARM_NEW_CONSTRAINT = "xtheta"
#: Second constraint of the arm's pooled variant (the new constraint stays unseen).
ARM_POOLED_CONSTRAINT = "ztheta"
#: r′ in (x, z), as in the paper's Fig. 7.
ARM_NEW_TARGET = (-1.0, 2.0)
_POOLED_ANGLES = 3
_TOY_STEPS, _TOY_DT, _TOY_STARTS = 100, 0.05, 20
_ARM_STARTS = 5


def _alpha(theta: float) -> NDArray[np.float64]:
    return np.array([np.cos(theta), np.sin(theta)])


def _attractor(alpha: NDArray[np.float64], gain: float, targets):
    """v(x) = α̂ · gain (ρ* − α̂·x), ρ* one per trajectory (or one for all)."""

    def task(X: NDArray[np.float64]) -> NDArray[np.float64]:
        return gain * (targets - X @ alpha)[:, None] * alpha

    return task


def _rms(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))))


def _policy_errors(policy: PolicyLearner, test, N_new: NDArray[np.float64]) -> dict[str, float]:
    """NUPE, NCPE under the test data's constraint and NCPE′ under the new one."""
    Pi_pred = policy.predict(test.X)
    return {
        "nupe": metrics.nupe(test.Pi, Pi_pred),
        "ncpe": metrics.ncpe(test.N, test.Pi, Pi_pred),
        "ncpe_new": metrics.ncpe(N_new, test.Pi, Pi_pred),
    }


def _figure_data(values: NDArray[np.float64]) -> list:
    """Paths kept for the figure, rounded to 1e-6 (they are drawn, not measured)."""
    return np.round(values, 6).tolist()


def toy_trial(
    seed: int,
    *,
    policy: str = "limit_cycle",
    n_train: int = 150,
    n_test: int = 150,
    n_basis: int = 16,
    policy_basis: int = 16,
    keep_paths: bool = False,
) -> dict[str, Any]:
    """One toy-system trial; see the module docstring.

    Returns
    -------
    dict
        ``errors[variant][model]``: ``nupe``, ``ncpe`` (training constraint), ``ncpe_new``
        (new constraint) and ``rms_<scenario>`` (RMS over steps and trajectories of the
        state error); ``recorded_error``: largest difference between the first action of
        the ground-truth ``reproduce`` rollouts and the recorded test actions (should be
        ~1e-16). With ``keep_paths``, ``paths`` and ``fields`` for the figure.
    """
    true_policy = TOY_POLICIES[policy]
    seeds = split_seed(seed, 3 + 2 * _POOLED_ANGLES)
    rng = np.random.default_rng(seeds[0])
    theta0 = np.pi * (1.0 - rng.random())
    theta_new = theta0 + rng.uniform(np.pi / 4, 3 * np.pi / 4)
    thetas = [theta0 + k * np.pi / _POOLED_ANGLES for k in range(_POOLED_ANGLES)]
    test = make_toy(n_test, policy, theta=theta0, random_state=seeds[1])
    policy_seed = seeds[2]

    learners, null_spaces, states = [], [], []
    for k, theta in enumerate(thetas):
        data = make_toy(n_train, policy, theta=theta, random_state=seeds[3 + k])
        learner = ProjectionLearner(
            kind="state_independent",
            n_basis=n_basis,
            linear_features=policy == "linear",
            random_state=seeds[3 + _POOLED_ANGLES + k],
        ).fit(data.X, data.U)
        learners.append(learner)
        states.append(data.X)
        null_spaces.append(learner.predict_null_space(data.X))
    training = {
        "single": (states[0], null_spaces[0]),
        "pooled": (np.vstack(states), np.vstack(null_spaces)),
    }
    policies = {
        (variant, model): PolicyLearner(model, policy_basis, random_state=policy_seed).fit(X, U)
        for variant, (X, U) in training.items()
        for model in MODELS
    }

    alpha0, alpha_new = _alpha(theta0), _alpha(theta_new)
    starts = test.X[:_TOY_STARTS]
    targets = test.info["per_sample"]["targets"][:_TOY_STARTS]
    true_N, new_N = constraint_projection(alpha0[None]), constraint_projection(alpha_new[None])
    learnt_N = learners[0].predict_projection
    old_task = {
        "old": _attractor(alpha0, TASK_GAIN, targets),
        "new": _attractor(alpha_new, TASK_GAIN, targets),
    }
    new_task = {
        "old": _attractor(alpha0, NEW_TASK_GAIN, NEW_TASK_TARGET),
        "new": _attractor(alpha_new, NEW_TASK_GAIN, NEW_TASK_TARGET),
    }
    # scenario → (true projection, projection used with π̃, task)
    settings = {
        "reproduce": (true_N, learnt_N, old_task["old"]),
        "new_constraint": (new_N, new_N, old_task["new"]),
        "new_task": (true_N, learnt_N, new_task["old"]),
        "both": (new_N, new_N, new_task["new"]),
    }

    def run(projection, task, pi):
        return simulate(
            starts, _TOY_STEPS, policy=pi, projection=projection, task=task, dt=_TOY_DT
        )

    truth = {s: run(N, task, true_policy) for s, (N, _, task) in settings.items()}
    N_new_test = new_N(test.X)
    errors: dict[str, dict[str, dict[str, float]]] = {}
    predicted_paths: dict[tuple[str, str, str], NDArray[np.float64]] = {}
    for (variant, model), learnt in policies.items():
        entry = _policy_errors(learnt, test, N_new_test)
        for scenario, (_, N, task) in settings.items():
            path, _ = run(N, task, learnt.predict)
            entry[f"rms_{scenario}"] = _rms(path, truth[scenario][0])
            predicted_paths[scenario, variant, model] = path
        errors.setdefault(variant, {})[model] = entry
    result: dict[str, Any] = {
        "errors": errors,
        "theta": theta0,
        "theta_new": float(theta_new),
        "recorded_error": float(
            np.max(np.abs(truth["reproduce"][1][:, 0] - test.U[:_TOY_STARTS]))
        ),
    }
    if keep_paths:
        shown = range(min(5, _TOY_STARTS))
        result["paths"] = {
            scenario: {
                "true": [_figure_data(truth[scenario][0][i]) for i in shown],
                **{
                    variant: [
                        _figure_data(predicted_paths[scenario, variant, "rbf"][i]) for i in shown
                    ]
                    for variant in TOY_VARIANTS
                },
            }
            for scenario in SCENARIOS
        }
        grid = np.stack(np.meshgrid(np.linspace(-1, 1, 11), np.linspace(-1, 1, 11)), -1)
        grid = grid.reshape(-1, 2)
        result["fields"] = {
            "grid": grid.tolist(),
            "true": true_policy(grid).tolist(),
            **{v: policies[v, "rbf"].predict(grid).tolist() for v in TOY_VARIANTS},
            "normals": [_alpha(t).tolist() for t in thetas],
            "normal_new": alpha_new.tolist(),
        }
    return result


def _arm_projection(arm: ThreeLinkArm, constraint: str):
    rows = selection_rows(constraint)
    return constraint_projection(lambda q: np.einsum("sj,njk->nsk", rows, arm.jacobian(q)))


def arm_trial(
    seed: int,
    *,
    n_trajectories: int = 50,
    n_basis: int = 100,
    policy_basis: int = 16,
    keep_paths: bool = False,
) -> dict[str, Any]:
    """One arm trial; see the module docstring.

    Returns
    -------
    dict
        ``errors[variant][model]``: ``nupe``, ``ncpe`` ("xz"), ``ncpe_new`` ("xtheta"),
        ``rms_q_<scenario>`` (joint angles, rad) and ``rms_r_<scenario>`` (end-effector
        (x, z), m); ``recorded_error``: largest joint-angle difference between the
        ground-truth ``reproduce`` rollout and the recorded test trajectories (~1e-15).
    """
    # seeds 0-3 as before the pooled variant was added (SeedSequence states are prefixes)
    train_seed, test_seed, model_seed, policy_seed, pool_seed, pool_model_seed = split_seed(
        seed, 6
    )
    arm = ThreeLinkArm()
    train = make_arm(ARM_CONSTRAINT, n_trajectories, random_state=train_seed, arm=arm)
    test = make_arm(ARM_CONSTRAINT, n_trajectories, random_state=test_seed, arm=arm)
    other = make_arm(ARM_POOLED_CONSTRAINT, n_trajectories, random_state=pool_seed, arm=arm)

    def learn(data, model_seed):
        return ProjectionLearner(
            kind="selection", n_basis=n_basis, jacobian=arm.jacobian, random_state=model_seed
        ).fit(data.X, data.U)

    learner = learn(train, model_seed)
    U_ns = learner.predict_null_space(train.X)
    U_ns_other = learn(other, pool_model_seed).predict_null_space(other.X)
    training = {
        "single": (train.X, U_ns),
        "pooled": (np.vstack([train.X, other.X]), np.vstack([U_ns, U_ns_other])),
        "oracle": (train.X, train.U_ns),
    }
    policies = {
        (variant, model): PolicyLearner(model, policy_basis, random_state=policy_seed).fit(X, U)
        for variant, (X, U) in training.items()
        for model in MODELS
    }
    q0 = test.info["start_states"][:_ARM_STARTS]
    targets = test.info["targets"][:_ARM_STARTS]
    new_targets = targets.copy()
    new_targets[:, :2] = ARM_NEW_TARGET
    true_N = _arm_projection(arm, ARM_CONSTRAINT)
    new_N = _arm_projection(arm, ARM_NEW_CONSTRAINT)
    settings = {
        "reproduce": (true_N, learner.predict_projection, targets),
        "new_constraint": (new_N, new_N, targets),
        "new_task": (true_N, learner.predict_projection, new_targets),
        "both": (new_N, new_N, new_targets),
    }
    n_steps, dt = test.info["n_steps"], test.info["dt"]

    def run(projection, goal, pi):
        states, _ = rollout(
            q0,
            n_steps,
            projection=projection,
            task_velocity=lambda q: DEFAULT_GAIN * (goal - arm.forward_kinematics(q)),
            policy=pi,
            dt=dt,
            arm=arm,
        )
        return states

    def end_effector(states: NDArray[np.float64]) -> NDArray[np.float64]:
        return arm.forward_kinematics(states.reshape(-1, 3))[:, :2].reshape(*states.shape[:2], 2)

    truth = {s: run(N, goal, lambda q: -q) for s, (N, _, goal) in settings.items()}
    truth_r = {s: end_effector(states) for s, states in truth.items()}
    N_new_test = new_N(test.X)
    errors: dict[str, dict[str, dict[str, float]]] = {}
    predicted_r: dict[tuple[str, str, str], NDArray[np.float64]] = {}
    for (variant, model), learnt in policies.items():
        entry = _policy_errors(learnt, test, N_new_test)
        for scenario, (_, N, goal) in settings.items():
            states = run(N, goal, learnt.predict)
            predicted_r[scenario, variant, model] = end_effector(states)
            entry[f"rms_q_{scenario}"] = _rms(states, truth[scenario])
            entry[f"rms_r_{scenario}"] = _rms(
                predicted_r[scenario, variant, model], truth_r[scenario]
            )
        errors.setdefault(variant, {})[model] = entry
    recorded = test.X.reshape(n_trajectories, n_steps, 3)[:_ARM_STARTS]
    result: dict[str, Any] = {
        "errors": errors,
        "recorded_error": float(np.max(np.abs(truth["reproduce"][:, :-1] - recorded))),
    }
    if keep_paths:
        result["paths"] = {
            scenario: {
                "true": _figure_data(truth_r[scenario][0]),
                **{v: _figure_data(predicted_r[scenario, v, "rbf"][0]) for v in ARM_VARIANTS},
                "target": new_targets[0, :2].tolist()
                if scenario in ("new_task", "both")
                else targets[0, :2].tolist(),
            }
            for scenario in SCENARIOS
        }
    return result


def _collect(results: list[dict[str, Any]], variants) -> dict[str, Any]:
    keys = results[0]["errors"][next(iter(variants))][MODELS[0]]
    return {
        variant: {
            model: {
                key: {
                    **summarise(r["errors"][variant][model][key] for r in results),
                    "per_trial": [r["errors"][variant][model][key] for r in results],
                }
                for key in keys
            }
            for model in MODELS
        }
        for variant in variants
    }


def run(
    out_dir: str | os.PathLike,
    *,
    trials: int = 50,
    seed: int = 0,
    jobs: int = 2,
    progress: bool = True,
    toy_policies: tuple[str, ...] = tuple(TOY_POLICIES),
    arm: bool = True,
    n_trajectories: int = 50,
    n_basis: int = 100,
) -> dict[str, Any]:
    """Run the adaptation experiment; write ``adapt.json``, ``.md`` and ``.png``.

    Parameters
    ----------
    out_dir : str or path-like
    trials, seed, jobs, progress
        As for the other runners (trial k seeded from ``SeedSequence(seed).spawn``).
    toy_policies : tuple of str, default=("limit_cycle", "linear")
    arm : bool, default=True
        Include the three-link arm.
    n_trajectories, n_basis : int, default=50, 100
        Arm training trajectories and basis functions of its ProjectionLearner.

    Returns
    -------
    dict
        The content of ``adapt.json``: ``toy[policy][variant][model][metric]`` and
        ``arm[variant][model][metric]`` as ``{"mean", "sd", "per_trial"}``;
        ``recorded_error`` (largest over trials) per part; the first trial's ``paths``
        and ``fields``; ``seconds`` (and ``trials_run``, ``trials_read_back``), ``trials``,
        ``seed``.
    """
    for policy in toy_policies:
        if policy not in TOY_POLICIES:
            raise ValueError(f"toy_policies must be among {tuple(TOY_POLICIES)}; got {policy!r}.")
    out_dir = prepare_output(out_dir)
    seeds = trial_seeds(seed, trials)
    clock = RunClock()
    summary: dict[str, Any] = {"toy": {}, "scenarios": SCENARIOS}
    first: dict[str, Any] = {}
    for policy in toy_policies:
        results = run_trials(
            toy_trial,
            seeds,
            n_jobs=jobs,
            desc=f"adapt toy {policy}",
            progress=progress,
            policy=policy,
        )
        summary["toy"][policy] = {
            **_collect(results, TOY_VARIANTS),
            "recorded_error": max(r["recorded_error"] for r in results),
        }
        if policy == toy_policies[0]:
            first["toy"] = toy_trial(seeds[0], policy=policy, keep_paths=True)
            first["toy"]["policy"] = policy
    if arm:
        results = run_trials(
            arm_trial,
            seeds,
            n_jobs=jobs,
            desc="adapt arm",
            progress=progress,
            n_trajectories=n_trajectories,
            n_basis=n_basis,
        )
        summary["arm"] = {
            **_collect(results, ARM_VARIANTS),
            "recorded_error": max(r["recorded_error"] for r in results),
        }
        first["arm"] = arm_trial(
            seeds[0], n_trajectories=n_trajectories, n_basis=n_basis, keep_paths=True
        )
    summary["first_trial"] = {
        part: {
            key: value for key, value in content.items() if key in ("paths", "fields", "policy")
        }
        for part, content in first.items()
    }
    summary.update(
        {
            **clock.summary(),
            "trials": trials,
            "seed": seed,
            "n_trajectories": n_trajectories,
            "n_basis": n_basis,
        }
    )
    write_json(out_dir / f"{NAME}.json", summary)
    write_text(out_dir / f"{NAME}.md", format_markdown(summary))
    _plot(summary, out_dir / f"{NAME}.png")
    return summary


def _cell(entry: dict[str, Any]) -> str:
    if entry["mean"] is None:
        return "n/a"
    return f"{entry['mean']:.3g} ± {entry['sd']:.2g}"


def format_markdown(summary: dict[str, Any]) -> str:
    """The adaptation results as Markdown tables (mean ± s.d. over trials)."""
    lines = [
        f"# Adaptation to new constraints and tasks ({summary['trials']} trials, seed "
        f"{summary['seed']})\n",
        "NUPE and NCPE are normalised by N σ²_π (see `cclearn.metrics`); NCPE is under the "
        "training constraint, NCPE′ under the new one. RMS columns are root mean square "
        "trajectory errors of the prediction (learnt π̃, and learnt Ñ where the constraint "
        "is the data's) against the ground truth.\n",
    ]
    header = ["variant", "π̃ model", "NUPE", "NCPE", "NCPE′"]
    for policy, content in summary["toy"].items():
        rows = [
            [
                TOY_VARIANTS[variant] if k == 0 else "",
                model,
                *(_cell(content[variant][model][key]) for key in ("nupe", "ncpe", "ncpe_new")),
                *(_cell(content[variant][model][f"rms_{s}"]) for s in SCENARIOS),
            ]
            for variant in TOY_VARIANTS
            for k, model in enumerate(MODELS)
        ]
        lines.append(f"\n## Toy system, {policy} policy (RMS state error)\n")
        lines.append(markdown_table(header + [f"RMS {v}" for v in SCENARIOS.values()], rows))
        lines.append(
            f"\nGround-truth rollouts reproduce the recorded actions to "
            f"{content['recorded_error']:.1e}.\n"
        )
    if "arm" in summary:
        content = summary["arm"]
        rows = [
            [
                ARM_VARIANTS[variant] if k == 0 else "",
                model,
                *(_cell(content[variant][model][key]) for key in ("nupe", "ncpe", "ncpe_new")),
                *(
                    f"{_cell(content[variant][model][f'rms_q_{s}'])} / "
                    f"{_cell(content[variant][model][f'rms_r_{s}'])}"
                    for s in SCENARIOS
                ),
            ]
            for variant in ARM_VARIANTS
            for k, model in enumerate(MODELS)
        ]
        lines.append(
            f"\n## Three-link arm, trained on {ARM_CONSTRAINT}, new constraint "
            f"{ARM_NEW_CONSTRAINT}, new target {ARM_NEW_TARGET} (RMS joint [rad] / "
            "end-effector [m] error)\n"
        )
        lines.append(markdown_table(header + [f"RMS {v}" for v in SCENARIOS.values()], rows))
        lines.append(
            f"\nGround-truth rollouts reproduce the recorded trajectories to "
            f"{content['recorded_error']:.1e} rad.\n"
        )
    lines.append(
        "\nUnder one constant constraint π is observed only inside the null space, so π̃ "
        "matches Nπ (small NCPE) but not π (large NUPE) and does not carry over to a new "
        "constraint; pooling data under several constraints identifies it. The arm's "
        "state-dependent constraint identifies π in principle (the oracle on the true u_ns), "
        "but so weakly that errors in the learnt ũ_ns swamp it; pooling the ũ_ns learnt under "
        "a second constraint helps the transfer to the unseen one without making π̃ "
        "accurate.\n"
        f"\n{run_time_text(summary)}.\n"
    )
    return "".join(lines)


def _plot(summary: dict[str, Any], path) -> None:
    fields: dict[str, dict[str, Any]] = {}
    paths: dict[str, dict[str, Any]] = {}
    first = summary["first_trial"]
    if "toy" in first:
        toy = first["toy"]
        field = toy["fields"]
        for variant, label in TOY_VARIANTS.items():
            fields[f"toy {toy['policy']}: π̃ from {label}"] = {
                "grid": field["grid"],
                "true": field["true"],
                "learnt": field[variant],
                "normals": field["normals"][:1] if variant == "single" else field["normals"],
            }
        for scenario in ("new_constraint", "new_task"):
            paths[f"toy: {SCENARIOS[scenario]}"] = {
                "true": toy["paths"][scenario]["true"],
                **{
                    f"π̃ {label}": toy["paths"][scenario][variant]
                    for variant, label in TOY_VARIANTS.items()
                },
            }
    if "arm" in first:
        for scenario in ("new_constraint", "new_task"):
            entry = first["arm"]["paths"][scenario]
            paths[f"arm: {SCENARIOS[scenario]}"] = {
                "true": [entry["true"]],
                **{f"π̃ {label}": [entry[v]] for v, label in ARM_VARIANTS.items()},
            }
    plot_adaptation(fields, paths, path, title=f"Adaptation, first of {summary['trials']} trials")


# ------------------------------------------------------------------- figure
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
    figure = new_figure((3.6 * n_columns + 0.4, 3.6 * n_rows))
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
