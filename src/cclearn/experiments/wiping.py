"""Wiping (paper §2): learn a table's constraint and the wiping policy on a 7-joint arm from
joint states and velocities alone, and predict the wiping on tables never shown.

The system is :mod:`cclearn.systems.wiping`: a KUKA LBR iiwa 14 wipes circles with its
tool tip on a table and the tool normal to it; the constraint is A(q) = Λ J(q) with Λ the
table's normal-velocity and two tangential angular-velocity rows, learnt as a
``kind="selection"`` :class:`~cclearn.ProjectionLearner` with the arm's Jacobian (Λ is
3 × 6 in the task space of J). Per trial:

* demonstrations on each of the :data:`TRAINING_TABLES` (tilted by 20° in roll or pitch,
  at heights ±4 cm), ``n_trajectories`` each of ``n_steps`` steps at 50 Hz, with a
  per-demonstration pressing offset and tool-axis target (the task part that varies);
* one ProjectionLearner per table learns Ñ and ũ_ns; a :class:`~cclearn.PolicyLearner`
  learns π̃ on the ũ_ns of all tables pooled (``pooled``), on the first table's only
  (``single``), or on the true u_ns pooled (``oracle``, what the constraint data alone
  identify without the errors of step 1);
* rollouts of the true system and of the learnt one from the same starts (on the table,
  tool normal to it, on the circle): ``reproduce`` on the first training table with the
  learnt Ñ; ``new_tilt`` on a table at a tilt never shown, (roll, pitch) ~ U[−10°, 10°]²
  through the training circle centre; ``new_centre`` on that table raised or lowered by
  3 cm, which moves the wiped circle's centre (the wiping axis of π meets the table
  elsewhere). The new table's Λ′ is given (it is what a user knows of a new table), the
  task part too; π̃ is what transfers.

Reported: per training table the NPPE / NPOE of Ñ on held-out demonstrations, S, and the
angle between the learnt and the true normal (the direction of the linear block of the
learnt Λ̃); per scenario and variant the tool-tip path error against the ground truth (RMS
and largest, metres) and the tool-axis error (RMS, degrees). ``zero`` (π̃ ≡ 0, the arm
only holds the tool on the table) gives the scale of a policy that learnt nothing.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._basis import RadialBasis
from .._null_space import NullSpaceComponent
from .._plotting import new_figure, save_figure
from .._policy import PolicyLearner
from .._projection import ProjectionLearner
from .._validation import check_matrix, check_same_rows, check_stack, make_rng
from ..systems.wiping import CIRCLE_RADIUS, Table, WipingArm, make_wiping
from ._common import (
    RunClock,
    format_median,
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
    "NAME",
    "NEW_HEIGHT",
    "SCENARIOS",
    "TRAINING_TABLES",
    "VARIANTS",
    "plot_wiping",
    "run",
    "trial",
]

NAME = "wiping"
#: The tables demonstrations are shown on.
TRAINING_TABLES = (
    Table(20.0, 0.0, -0.04),
    Table(-20.0, 0.0, 0.04),
    Table(0.0, 20.0, 0.04),
    Table(0.0, -20.0, -0.04),
)
#: Largest |roll| and |pitch| of the new table, degrees.
NEW_TILT = 10.0
#: |height| of the new-centre table, metres.
NEW_HEIGHT = 0.03
SCENARIOS = {
    "reproduce": "training table, learnt Ñ",
    "new_tilt": "new tilt",
    "new_centre": "new tilt and centre",
}
VARIANTS = {
    "pooled": "Ñ π̃ = ũ_ns, all tables",
    "single": "Ñ π̃ = ũ_ns, table 1",
    "howard": "PolicyLearner, all tables",
    "oracle": "N π̃ = u_ns (true), all tables",
    "zero": "π̃ = 0",
}
_STARTS = 5
_TEST_TRAJECTORIES = 5


def _step1(n_basis: int) -> NullSpaceComponent:
    """Step 1 as used here (see the guide): one spectral stage from the regression of U,
    fits carrying under 90 % of the action energy refused, and one iteration.

    Eq. (5) has a family of zero-cost solutions ũ = P_D u_ns for any sub-bundle D of the
    null space; with a 4-dimensional null space (7 joints, 3 constraints) the default
    continuation drifts into them (ũ_ns → a small fraction of u_ns); starting from the
    regression of U and stopping early keeps ũ_ns near the largest-energy member, u_ns.
    """
    return NullSpaceComponent(
        n_basis=n_basis, min_energy=0.9, first_rcond=1e-8, max_iter=1, screen_iter=1
    )


class ProjectedPolicy:
    """π̃(x) = W β(x) fitted to Σ_n ‖Ñ_n π̃(x_n) − ũ_ns,n‖² + ridge (linear least squares).

    :class:`~cclearn.PolicyLearner` (Howard et al.) sees π̃ only along each ũ_ns,n: one
    number per sample, which identifies π where the constraints vary from sample to sample
    (the paper's systems have a one-dimensional null space). Here the null space has four
    dimensions at every state and each table holds one constraint, so one direction per
    sample leaves three of π's four null-space components at each state unseen. With a
    learnt Ñ every sample gives all of them: Ñ_n π = ũ_ns,n (as for the true N, N π =
    u_ns), which is what this fit uses. Pooled over tables it is what carries to a new one.

    Parameters
    ----------
    n_basis : int
        Normalised Gaussian RBFs (k-means centres, :class:`cclearn._basis.RadialBasis`).
    ridge : float, default=1e-6
        Penalty on ‖W‖², relative to the mean diagonal of the normal equations.
    linear_features : bool, default=False
        Append x to β(x).
    random_state : int or None
        Seeds k-means.
    """

    def __init__(
        self,
        n_basis: int,
        *,
        ridge: float = 1e-6,
        linear_features: bool = False,
        random_state=None,
    ) -> None:
        self.n_basis = n_basis
        self.ridge = ridge
        self.linear_features = linear_features
        self.random_state = random_state

    def fit(self, X, U_ns, projections) -> ProjectedPolicy:
        """Fit to states X (n, d), null-space components U_ns (n, Q) and projections
        (n, Q, Q) (learnt Ñ or, for the oracle, the true N)."""
        X = check_matrix(X, "X")
        U_ns = check_matrix(U_ns, "U_ns")
        check_same_rows(X=X, U_ns=U_ns)
        n_action = U_ns.shape[1]
        projections = check_stack(projections, "projections", (X.shape[0], n_action, n_action))
        self.basis_ = RadialBasis(self.n_basis, linear_features=self.linear_features)
        self.basis_.fit(X, make_rng(self.random_state))
        features = self.basis_.transform(X)
        # Ñ_n W β_n = (Ñ_n ⊗ β_nᵀ) vec(W), W of shape (Q, M) in row-major order
        design = np.einsum("nij,nm->nijm", projections, features).reshape(
            X.shape[0] * n_action, -1
        )
        normal = design.T @ design
        normal[np.diag_indices_from(normal)] += self.ridge * np.trace(normal) / len(normal)
        weights = np.linalg.solve(normal, design.T @ U_ns.ravel())
        self.weights_ = weights.reshape(n_action, -1)
        return self

    def predict(self, X) -> NDArray[np.float64]:
        """π̃(X), shape (n, Q)."""
        return self.basis_.transform(X) @ self.weights_.T


def _learnt_normal(selection: NDArray[np.float64]) -> NDArray[np.float64]:
    """The direction of the linear-velocity block of Λ̃ (its leading right singular
    vector): the learnt table normal."""
    if selection.shape[0] == 0:
        return np.zeros(3)
    return np.linalg.svd(selection[:, :3])[2][0]


def _angle_degrees(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles between unit vectors along the last axis, in degrees."""
    cosine = np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)
    return np.degrees(np.arccos(cosine))


def _starts(arm: WipingArm, table: Table, rng: np.random.Generator, n: int):
    """Starts on the circle, on the table, tool normal to it."""
    phase = rng.uniform(0.0, 2 * np.pi, n)
    tips = table.point + CIRCLE_RADIUS * np.stack([np.cos(phase), np.sin(phase)], 1) @ (
        table.tangents
    )
    return arm.place(tips, np.tile(-table.normal, (n, 1)))


def _path_distance(predicted: NDArray[np.float64], true: NDArray[np.float64]) -> float:
    """Symmetric RMS distance between paths, metres: each point's distance to the nearest
    point of the other path (both ways, paths paired in order), the shape error without
    the timing. Both of shape (n_paths, n_points, 3)."""
    gaps = np.linalg.norm(predicted[:, :, None, :] - true[:, None, :, :], axis=-1)
    nearest = np.concatenate([np.min(gaps, axis=2), np.min(gaps, axis=1)], axis=1)
    return float(np.sqrt(np.mean(nearest**2)))


def _figure_data(values: NDArray[np.float64]) -> list:
    return np.round(values, 5).tolist()


def trial(
    seed: int,
    *,
    n_trajectories: int = 20,
    n_steps: int = 150,
    n_basis: int = 50,
    policy_basis: int = 50,
    keep_paths: bool = False,
) -> dict[str, Any]:
    """One wiping trial; see the module docstring.

    Returns
    -------
    dict
        ``tables``: per training table ``nppe``, ``npoe``, ``n_constraints``,
        ``normal_deg``, ``fit_seconds``; ``errors[scenario][variant]``: ``rms_m``,
        ``max_m`` (tool tip, same time steps), ``path_m`` (symmetric RMS distance of the
        points of either path to the other: the path's shape without its timing) and
        ``axis_deg`` (RMS tool-axis angle); ``truth_on_table``:
        largest normal distance (m) and axis tilt (deg) of the true new-table rollouts;
        ``policy_seconds``; ``new_table`` (roll, pitch, height); with ``keep_paths`` the
        tip paths for the figure.
    """
    n_tables = len(TRAINING_TABLES)
    seeds = split_seed(seed, 3 * n_tables + 3)
    rng = np.random.default_rng(seeds[0])
    arm = WipingArm()
    jacobian = arm.chain.jacobian_function()
    tables_out, learners, states, learnt_ns, true_ns = [], [], [], [], []
    learnt_N, true_N = [], []
    for k, table in enumerate(TRAINING_TABLES):
        data = make_wiping(table, n_trajectories, n_steps, arm=arm, random_state=seeds[1 + k])
        test = make_wiping(
            table, _TEST_TRAJECTORIES, n_steps, arm=arm, random_state=seeds[1 + n_tables + k]
        )
        started = time.perf_counter()
        learner = ProjectionLearner(
            "selection",
            jacobian=jacobian,
            null_space=_step1(n_basis),
            refine=False,
            random_state=seeds[1 + 2 * n_tables + k],
        ).fit(data.X, data.U)
        fit_seconds = time.perf_counter() - started
        normal = _learnt_normal(learner.constraint_.selection_)
        tables_out.append(
            {
                **projection_errors(learner.predict_projection(test.X), test),
                "n_constraints": int(learner.n_constraints_),
                # a learnt row's sign is arbitrary: the angle between the lines
                "normal_deg": float(np.degrees(np.arccos(min(1.0, abs(normal @ table.normal))))),
                "fit_seconds": fit_seconds,
            }
        )
        learners.append(learner)
        states.append(data.X)
        learnt_ns.append(learner.predict_null_space(data.X))
        true_ns.append(data.U_ns)
        learnt_N.append(learner.predict_projection(data.X))
        true_N.append(data.N)

    policy_seed = seeds[-2]
    training = {
        "pooled": (np.vstack(states), np.vstack(learnt_ns), np.vstack(learnt_N)),
        "single": (states[0], learnt_ns[0], learnt_N[0]),
        "oracle": (np.vstack(states), np.vstack(true_ns), np.vstack(true_N)),
    }
    started = time.perf_counter()
    policies = {
        variant: ProjectedPolicy(policy_basis, linear_features=True, random_state=policy_seed)
        .fit(X, U, N)
        .predict
        for variant, (X, U, N) in training.items()
    }
    policy_seconds = time.perf_counter() - started
    policies["howard"] = (
        PolicyLearner("rbf", policy_basis, random_state=policy_seed)
        .fit(training["pooled"][0], training["pooled"][1])
        .predict
    )
    policies["zero"] = lambda q: np.zeros_like(q)

    roll, pitch = rng.uniform(-NEW_TILT, NEW_TILT, 2)
    height = NEW_HEIGHT * rng.choice([-1.0, 1.0])
    new_tilt = Table(float(roll), float(pitch), 0.0)
    new_centre = Table(float(roll), float(pitch), float(height))
    # scenario → (table, projection used with π̃: None = the table's own, given)
    settings = {
        "reproduce": (TRAINING_TABLES[0], learners[0].predict_projection),
        "new_tilt": (new_tilt, None),
        "new_centre": (new_centre, None),
    }
    start_rng = np.random.default_rng(seeds[-1])
    errors: dict[str, dict[str, dict[str, float]]] = {}
    paths: dict[str, dict[str, Any]] = {}
    on_table = {"distance_m": 0.0, "tilt_deg": 0.0}
    for scenario, (table, projection) in settings.items():
        q0 = _starts(arm, table, start_rng, _STARTS)
        truth = arm.rollout(q0, n_steps, table)["states"]
        true_tip, true_axis = arm.tool(truth.reshape(-1, 7))
        if scenario != "reproduce":
            on_table["distance_m"] = max(
                on_table["distance_m"],
                float(np.max(np.abs((true_tip - table.point) @ table.normal))),
            )
            on_table["tilt_deg"] = max(
                on_table["tilt_deg"], float(np.max(_angle_degrees(true_axis, -table.normal)))
            )
        entry = {}
        kept = {"true": true_tip.reshape(_STARTS, -1, 3)}
        for variant, policy in policies.items():
            predicted = arm.rollout(q0, n_steps, table, policy=policy, projection=projection)
            tip, axis = arm.tool(predicted["states"].reshape(-1, 7))
            distance = np.linalg.norm(tip - true_tip, axis=1)
            entry[variant] = {
                "rms_m": float(np.sqrt(np.mean(distance**2))),
                "max_m": float(np.max(distance)),
                "path_m": _path_distance(tip.reshape(_STARTS, -1, 3), kept["true"]),
                "axis_deg": float(np.sqrt(np.mean(_angle_degrees(axis, true_axis) ** 2))),
            }
            kept[variant] = tip.reshape(_STARTS, -1, 3)
        errors[scenario] = entry
        if keep_paths:
            paths[scenario] = {
                "table": [table.roll, table.pitch, table.height],
                **{key: [_figure_data(value[0])] for key, value in kept.items() if key != "zero"},
            }
    result: dict[str, Any] = {
        "tables": tables_out,
        "errors": errors,
        "truth_on_table": on_table,
        "policy_seconds": policy_seconds,
        "new_table": [float(roll), float(pitch), float(height)],
    }
    if keep_paths:
        paths["training"] = {
            "tables": [[t.roll, t.pitch, t.height] for t in TRAINING_TABLES],
        }
        result["paths"] = paths
    return result


def _entry(values) -> dict[str, Any]:
    values = list(values)
    return {**summarise(values), "per_trial": values}


def run(
    out_dir: str | os.PathLike,
    *,
    trials: int = 50,
    seed: int = 0,
    jobs: int = 2,
    progress: bool = True,
    n_trajectories: int = 20,
    n_steps: int = 150,
    n_basis: int = 50,
) -> dict[str, Any]:
    """Run the wiping experiment; write ``wiping.json``, ``.md`` and ``.png``.

    Parameters
    ----------
    out_dir : str or path-like
    trials, seed, jobs, progress
        As for the other runners (trial k seeded from ``SeedSequence(seed).spawn``).
    n_trajectories, n_steps, n_basis : int, default=20, 150, 50
        Demonstrations per table, their steps (dt = 0.02 s), and step 1's basis size.

    Returns
    -------
    dict
        The content of ``wiping.json``: ``tables[k][metric]`` and
        ``errors[scenario][variant][metric]`` as ``{"mean", "sd", "median", "failed",
        "per_trial"}``; ``truth_on_table`` (largest over trials); the first trial's
        ``paths``; ``seconds`` (and ``trials_run``, ``trials_read_back``) and the protocol.
    """
    out_dir = prepare_output(out_dir)
    seeds = trial_seeds(seed, trials)
    clock = RunClock()
    options = {"n_trajectories": n_trajectories, "n_steps": n_steps, "n_basis": n_basis}
    # every trial keeps a few paths (small), so the figure's needs no second run
    results = run_trials(
        trial, seeds, n_jobs=jobs, desc="wiping", progress=progress, keep_paths=True, **options
    )
    first = results[0]
    summary: dict[str, Any] = {
        "tables": [
            {
                "table": [table.roll, table.pitch, table.height],
                **{
                    key: _entry(r["tables"][k][key] for r in results)
                    for key in results[0]["tables"][k]
                },
            }
            for k, table in enumerate(TRAINING_TABLES)
        ],
        "errors": {
            scenario: {
                variant: {
                    key: _entry(r["errors"][scenario][variant][key] for r in results)
                    for key in ("rms_m", "max_m", "path_m", "axis_deg")
                }
                for variant in VARIANTS
            }
            for scenario in SCENARIOS
        },
        "policy_seconds": _entry(r["policy_seconds"] for r in results),
        "truth_on_table": {
            key: max(r["truth_on_table"][key] for r in results)
            for key in ("distance_m", "tilt_deg")
        },
        "new_tables": [r["new_table"] for r in results],
        "first_trial": {"paths": first["paths"]},
        "scenarios": SCENARIOS,
        "variants": VARIANTS,
        **clock.summary(),
        "trials": trials,
        "seed": seed,
        **options,
    }
    write_json(out_dir / f"{NAME}.json", summary)
    write_text(out_dir / f"{NAME}.md", format_markdown(summary))
    plot_wiping(summary["first_trial"]["paths"], out_dir / f"{NAME}.png")
    return summary


def _cell(entry: dict[str, Any], scale: float = 1.0, digits: str = ".3g") -> str:
    if entry["mean"] is None:
        return "n/a"
    scaled = {
        key: (entry[key] * scale if entry.get(key) is not None else None)
        for key in ("mean", "sd", "median")
    }
    text = f"{scaled['mean']:{digits}} ± {scaled['sd']:.2g}"
    median = format_median({"median": scaled["median"], "failed": entry.get("failed")})
    return f"{text} (median {median})"


def format_markdown(summary: dict[str, Any]) -> str:
    """The wiping results as Markdown tables (mean ± s.d. and median over trials)."""
    lines = [
        f"# Wiping on a 7-joint arm ({summary['trials']} trials, seed {summary['seed']})\n",
        f"\n{summary['n_trajectories']} demonstrations of {summary['n_steps']} steps "
        f"(dt 0.02 s) per training table; step 1 with {summary['n_basis']} basis functions. "
        "Learnt from joint angles and velocities alone.\n",
        "\n## The learnt constraints (held-out demonstrations of each training table)\n\n",
    ]
    rows = [
        [
            Table(*entry["table"]).label(),
            _cell(entry["nppe"]),
            _cell(entry["npoe"]),
            _cell(entry["n_constraints"]),
            _cell(entry["normal_deg"]),
            _cell(entry["fit_seconds"]),
        ]
        for entry in summary["tables"]
    ]
    lines.append(
        markdown_table(
            ["table", "NPPE", "NPOE", "S (true 3)", "normal angle [deg]", "fit [s]"], rows
        )
    )
    lines.append(
        "\n## Predicted wiping against the ground truth (tool tip [mm], tool axis [deg])\n\n"
    )
    rows = []
    for scenario, label in summary["scenarios"].items():
        for k, (variant, variant_label) in enumerate(summary["variants"].items()):
            content = summary["errors"][scenario][variant]
            rows.append(
                [
                    label if k == 0 else "",
                    variant_label,
                    _cell(content["rms_m"], 1000.0),
                    _cell(content["max_m"], 1000.0),
                    _cell(content["path_m"], 1000.0),
                    _cell(content["axis_deg"]),
                ]
            )
    lines.append(
        markdown_table(
            [
                "scenario",
                "π̃",
                "RMS tip error [mm]",
                "largest [mm]",
                "path shape [mm]",
                "RMS axis [deg]",
            ],
            rows,
        )
    )
    on_table = summary["truth_on_table"]
    lines.append(
        f"\nThe true rollouts on the new tables stay within "
        f"{on_table['distance_m'] * 1000:.2g} mm of the table and "
        f"{on_table['tilt_deg']:.2g}° of its normal. π̃ fits took "
        f"{_cell(summary['policy_seconds'])} s; {run_time_text(summary, capital=False)}.\n"
    )
    return "".join(lines)


# ------------------------------------------------------------------- figure
def _table_patch(axis, table: Table, colour: str, half: float = 0.16) -> None:
    """The table as a translucent square of side 2·half round its point."""
    steps = np.array([-half, half])
    grid = (
        table.point
        + steps[:, None, None] * table.tangents[0]
        + steps[None, :, None] * table.tangents[1]
    )
    axis.plot_surface(*np.moveaxis(grid, -1, 0), color=colour, alpha=0.18, linewidth=0)


def plot_wiping(paths: dict[str, Any], path: str | os.PathLike) -> None:
    """Tables as patches and tool-tip paths in 3-D, one panel per scenario.

    Parameters
    ----------
    paths : dict
        As in ``wiping.json``'s ``first_trial.paths``: per scenario ``table`` (roll,
        pitch, height) and, per label (``true`` and the variants), lists of paths of
        shape (n_points, 3); ``training.tables``: the training tables. Drawn: ``true``
        (black), ``pooled`` (red) and ``oracle`` (green); the axes span the tables, so a
        prediction that leaves them is cut off.
    path : str or path-like
        Output file.
    """
    scenarios = [s for s in SCENARIOS if s in paths]
    if not scenarios:
        raise ValueError(f"paths must hold at least one of {tuple(SCENARIOS)}; got none.")
    figure = new_figure((4.6 * len(scenarios), 4.8))
    styles = {
        "true": {"color": "black", "linewidth": 2.0},
        "pooled": {"color": "red", "linestyle": "--"},
        "oracle": {"color": "tab:green", "linestyle": ":"},
    }
    for k, scenario in enumerate(scenarios):
        axis = figure.add_subplot(1, len(scenarios), k + 1, projection="3d")
        entry = paths[scenario]
        table = Table(*entry["table"])
        if scenario == "reproduce":
            for values in paths.get("training", {}).get("tables", []):
                _table_patch(axis, Table(*values), "tab:gray")
        _table_patch(axis, table, "tab:blue")
        for label, style in styles.items():
            for j, points in enumerate(entry.get(label, [])):
                points = np.asarray(points, dtype=np.float64)
                if points.ndim != 2 or points.shape[1] != 3:
                    raise ValueError(
                        f"paths[{scenario!r}][{label!r}] must hold arrays of shape "
                        f"(n_points, 3); got {points.shape}."
                    )
                axis.plot(*points.T, label=label if j == 0 else None, **style)
        centre = table.point
        axis.set_xlim(centre[0] - 0.2, centre[0] + 0.2)
        axis.set_ylim(centre[1] - 0.2, centre[1] + 0.2)
        axis.set_zlim(centre[2] - 0.15, centre[2] + 0.15)
        axis.set_title(f"{SCENARIOS[scenario]}\n({table.label()})", fontsize=9)
        axis.set_xlabel("x [m]")
        axis.set_ylabel("y [m]")
        axis.set_zlabel("z [m]")
        axis.legend(loc="upper left", fontsize="x-small")
    figure.suptitle("Wiping: true and predicted tool-tip paths (first trial, first start)")
    save_figure(figure, path)
