"""Paper Fig. 7: arm trajectories under the learnt against the true projection.

A model is trained on "xz" data (as in Table 2); a test trajectory's start state and target
are then re-simulated with :func:`cclearn.systems.rollout`, once with the true
N(q) = I − (ΛJ)⁺ΛJ and once with each learnt Ñ(q), in three scenarios:

* ``test``: the training policies (π = −q, the trajectory's own target r*);
* ``new_policy``: a null-space policy not in the data. The paper writes
  π′ = −0.05‖x‖², a scalar; we read it as the gradient descent on that potential,
  π′ = −∇(0.05‖q‖²) = −0.1 q;
* ``new_target``: a task target not in the data, r′ = (−1, 2) in (x, z).

The desired task velocity is ṙ_des = K (r* − r) in all three coordinates; under the true
projection only its x and z parts act (they equal the paper's b), under a learnt one a
little of the orientation part can leak in.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._linalg import null_space_projection
from .._plotting import new_figure, save_figure
from ..systems import DEFAULT_GAIN, ThreeLinkArm, make_arm, rollout, selection_rows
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
from .arm import METHODS, fit_arm

__all__ = [
    "NAME",
    "NEW_POLICY_GAIN",
    "NEW_TARGET",
    "SCENARIOS",
    "plot_paths",
    "run",
    "trajectory_trial",
]

NAME = "trajectories"
CONSTRAINT = "xz"
#: π′ = −NEW_POLICY_GAIN · q, i.e. −∇(0.05‖q‖²).
NEW_POLICY_GAIN = 0.1
#: r′ in (x, z); the orientation is free under the "xz" constraint.
NEW_TARGET = (-1.0, 2.0)
SCENARIOS = {
    "test": "test trajectory (π = −q, its own r*)",
    "new_policy": "new null-space policy π′ = −0.1 q",
    "new_target": "new task target r′ = (−1, 2)",
}


def _true_projection(arm: ThreeLinkArm, rows: NDArray[np.float64]):
    def projection(q: NDArray[np.float64]) -> NDArray[np.float64]:
        A = np.einsum("sj,njk->nsk", rows, arm.jacobian(q))
        return null_space_projection(A)

    return projection


def trajectory_trial(
    seed: int, *, n_trajectories: int = 50, n_basis: int = 100, keep_paths: bool = False
) -> dict[str, Any]:
    """Train on "xz" data, then roll out one test trajectory's start state three ways.

    Returns
    -------
    dict
        ``rms[scenario][method]``: root mean square over time of ‖q_learnt − q_true‖ (rad);
        with ``keep_paths``, also ``paths[scenario][label]``: end-effector (x, z) paths
        of shape (n_steps + 1, 2) as lists.
    """
    train_seed, test_seed, model_seed = split_seed(seed, 3)
    arm = ThreeLinkArm()
    train = make_arm(CONSTRAINT, n_trajectories, random_state=train_seed, arm=arm)
    test = make_arm(CONSTRAINT, 1, random_state=test_seed, arm=arm)
    alpha, selection = fit_arm(train.X, train.U, n_basis=n_basis, random_state=model_seed)
    projections = {
        "true": _true_projection(arm, selection_rows(CONSTRAINT)),
        "alpha": alpha.predict_projection,
        "lambda": selection.predict_projection,
    }
    q0 = test.info["start_states"]
    target = test.info["targets"][0]
    new_target = np.array([NEW_TARGET[0], NEW_TARGET[1], target[2]])
    settings = {
        "test": (target, 1.0),
        "new_policy": (target, NEW_POLICY_GAIN),
        "new_target": (new_target, 1.0),
    }
    n_steps = test.info["n_steps"]
    rms: dict[str, dict[str, float]] = {}
    paths: dict[str, dict[str, list]] = {}
    for scenario, (goal, policy_gain) in settings.items():
        states = {}
        for label, projection in projections.items():
            states[label], _ = rollout(
                q0,
                n_steps,
                projection=projection,
                task_velocity=lambda q, goal=goal: (
                    DEFAULT_GAIN * (goal - arm.forward_kinematics(q))
                ),
                policy=lambda q, gain=policy_gain: -gain * q,
                dt=test.info["dt"],
                arm=arm,
            )
        rms[scenario] = {
            method: float(
                np.sqrt(np.mean(np.sum((states[method] - states["true"]) ** 2, axis=-1)))
            )
            for method in METHODS
        }
        if keep_paths:
            paths[scenario] = {
                label: arm.forward_kinematics(states[label][0])[:, :2].tolist()
                for label in projections
            }
            paths[scenario]["target"] = [float(goal[0]), float(goal[1])]
    result: dict[str, Any] = {"rms": rms}
    if keep_paths:
        result["paths"] = paths
        # the data's own trajectory, which the "true" test rollout must reproduce
        result["recorded_error"] = float(
            np.max(
                np.abs(
                    np.asarray(paths["test"]["true"])[:-1] - arm.forward_kinematics(test.X)[:, :2]
                )
            )
        )
    return result


def run(
    out_dir: str | os.PathLike,
    *,
    trials: int = 50,
    seed: int = 0,
    jobs: int = 2,
    n_trajectories: int = 50,
    n_basis: int = 100,
    progress: bool = True,
) -> dict[str, Any]:
    """Reproduce Fig. 7; write ``trajectories.json``, ``.md`` and ``.png`` to ``out_dir``.

    Each trial trains its own model and re-simulates its own test trajectory; the figure
    shows the first trial.

    Returns
    -------
    dict
        The content of ``trajectories.json``: ``rms[scenario][method]`` as ``{"mean",
        "sd"}`` over trials and ``per_trial``, ``paths`` of the first trial, plus
        ``seconds`` (and ``trials_run``, ``trials_read_back``), ``trials``, ``seed``.
    """
    out_dir = prepare_output(out_dir)
    seeds = trial_seeds(seed, trials)
    clock = RunClock()
    results = run_trials(
        trajectory_trial,
        seeds,
        n_jobs=jobs,
        desc="trajectories",
        progress=progress,
        n_trajectories=n_trajectories,
        n_basis=n_basis,
    )
    # the first trial again, with its paths (cheap next to the whole run)
    first = trajectory_trial(
        seeds[0], n_trajectories=n_trajectories, n_basis=n_basis, keep_paths=True
    )
    summary: dict[str, Any] = {
        "constraint": CONSTRAINT,
        "rms": {
            scenario: {
                method: {
                    **summarise(r["rms"][scenario][method] for r in results),
                    "per_trial": [r["rms"][scenario][method] for r in results],
                }
                for method in METHODS
            }
            for scenario in SCENARIOS
        },
        "paths": first["paths"],
        "new_policy": f"pi'(q) = -{NEW_POLICY_GAIN} q = -grad(0.05 |q|^2)",
        "new_target": list(NEW_TARGET),
        **clock.summary(),
        "trials": trials,
        "seed": seed,
        "n_trajectories": n_trajectories,
        "n_basis": n_basis,
    }
    write_json(out_dir / f"{NAME}.json", summary)
    rows = [
        [
            SCENARIOS[scenario],
            *(
                "{mean:.3g} ± {sd:.2g}".format(**summary["rms"][scenario][method])
                for method in METHODS
            ),
        ]
        for scenario in SCENARIOS
    ]
    write_text(
        out_dir / f"{NAME}.md",
        f"# Fig. 7: re-simulated arm trajectories, constraint xz ({trials} trials, seed "
        f"{seed})\n\n"
        + markdown_table(
            ["scenario", *(f"RMS joint error, {label} [rad]" for label in METHODS.values())],
            rows,
        )
        + "\nRMS over the 51 states of one trajectory of ‖q(learnt Ñ) − q(true N)‖, mean ± "
        "s.d. over trials; the paper shows these only as figures (a close match). π′ = −0.05‖x‖² "
        "is read as π′ = −∇(0.05‖q‖²) = −0.1 q. "
        f"{run_time_text(summary)}.\n",
    )
    plot_paths(
        {
            SCENARIOS[scenario]: {
                "true N": first["paths"][scenario]["true"],
                "learnt Ñ (learn Λ)": first["paths"][scenario]["lambda"],
                "learnt Ñ (learn α)": first["paths"][scenario]["alpha"],
            }
            for scenario in SCENARIOS
        },
        out_dir / f"{NAME}.png",
        targets={SCENARIOS[s]: first["paths"][s]["target"] for s in SCENARIOS},
        title="Three-link arm, end-effector paths (first trial)",
    )
    return summary


# ------------------------------------------------------------------- figure
def plot_paths(
    panels: Mapping[str, Mapping[str, ArrayLike]],
    path: str | os.PathLike,
    *,
    targets: Mapping[str, ArrayLike] | None = None,
    title: str | None = None,
) -> None:
    """End-effector paths in the (x, z) plane, one panel per scenario.

    The first path of each panel is drawn black and solid (the reference, e.g. the true
    projection), the second red and dashed, any further ones dotted.

    Parameters
    ----------
    panels : mapping of str to mapping of str to array-like of shape (n_points, 2)
        Per panel title, the paths by label.
    path : str or path-like
        Output file.
    targets : mapping of str to array-like of shape (2,), optional
        A target marked with a cross in the panel of that title.
    title : str, optional
    """
    if not panels:
        raise ValueError("panels must hold at least one panel; got none.")
    styles = [
        {"color": "black", "linestyle": "-", "linewidth": 2.0},
        {"color": "red", "linestyle": "--", "linewidth": 1.5},
    ]
    figure = new_figure((4.0 * len(panels) + 0.4, 4.0))
    axes = figure.subplots(1, len(panels), squeeze=False)[0]
    for axis, (panel, curves) in zip(axes, panels.items(), strict=True):
        for k, (label, points) in enumerate(curves.items()):
            points = np.asarray(points, dtype=np.float64)
            if points.ndim != 2 or points.shape[1] != 2:
                raise ValueError(
                    f"panels[{panel!r}][{label!r}] must have shape (n_points, 2); "
                    f"got {points.shape}."
                )
            style = styles[k] if k < len(styles) else {"linestyle": ":", "linewidth": 1.3}
            axis.plot(points[:, 0], points[:, 1], label=label, **style)
            if k == 0:
                axis.plot(*points[0], marker="o", color="black", linestyle="none")
        if targets is not None and panel in targets:
            axis.plot(
                *np.asarray(targets[panel], dtype=np.float64),
                marker="x",
                color="blue",
                markersize=9,
                linestyle="none",
                label="target",
            )
        axis.set_title(panel, fontsize="medium")
        axis.set_xlabel("x [m]")
        axis.set_aspect("equal", adjustable="datalim")
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("z [m]")
    axes[0].legend(loc="best", fontsize="small")
    if title:
        figure.suptitle(title)
    save_figure(figure, path)
