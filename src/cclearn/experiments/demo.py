"""``cclearn demo``: the three-link arm's constraints learnt two ways, in one short run (§4.3).

A quick look at Table 2 (see :mod:`.arm`) without trials: for each constraint, one training
and one independent test set of ``n_trajectories`` trajectories; "learn α" is a
:class:`~cclearn.ProjectionLearner` with a state-dependent constraint Ã(q), "learn Λ" the
selection model Ã(q) = Λ J(q) fitted on the same step 1 (:func:`.arm.fit_arm`). Writes
``demo.json`` (NNCE, NPPE, NPOE and S per constraint and method), ``errors.png`` (the errors
as bars) and ``null_space_<constraint>.png`` (true against learnt null-space components on
the first test trajectory). :func:`format_table` is the text ``cclearn demo`` prints.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import __version__, metrics
from .._atomic import atomic_output
from .._plotting import new_figure, save_figure
from ..systems import ThreeLinkArm, make_arm
from ._common import plot_errors, projection_errors
from .arm import fit_arm

__all__ = ["CONSTRAINTS", "METHODS", "NAME", "format_table", "plot_null_space", "run"]

NAME = "demo"
#: Constraints of the three-link arm simulated by ``cclearn demo`` (paper §4.3).
CONSTRAINTS = ("xz", "xtheta", "ztheta")
#: Method keys of the demo and their labels.
METHODS = {"alpha": "learn α", "lambda": "learn Λ"}
_METRICS = ("nnce", "nppe", "npoe")


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def run(
    out_dir: str | os.PathLike,
    *,
    seed: int = 0,
    n_trajectories: int = 50,
    n_basis: int = 100,
    constraints: Sequence[str] = CONSTRAINTS,
    progress: bool = True,
) -> dict[str, Any]:
    """Learn the three-link arm's constraints both ways and write numbers and figures.

    For each constraint, a :class:`~cclearn.ProjectionLearner` with
    ``kind="state_dependent"`` is fitted ("learn α"). "Learn Λ" shares its step 1 (the
    null-space component is learnt identically with the same seed), so only step 2 is
    fitted again, as a ``kind="selection"`` :class:`~cclearn.ConstraintModel` on the same
    (ũ_ts, ũ_ns) with the step-2 seed the α learner drew; the result equals
    ``ProjectionLearner(kind="selection", jacobian=arm.jacobian, random_state=seed)``.

    Parameters
    ----------
    out_dir : str or path-like
        Folder for ``demo.json``, ``errors.png`` and ``null_space_<constraint>.png``;
        created if missing.
    seed : int, default=0
        Seeds the training data and both learners. The test data are drawn from an
        independent stream, ``numpy.random.SeedSequence(seed).spawn(1)[0]``.
    n_trajectories : int, default=50
        Trajectories of 50 steps each, for training and for testing.
    n_basis : int, default=100
        Radial basis functions of step 1 and of the state-dependent constraint.
    constraints : sequence of str, default=("xz", "xtheta", "ztheta")
    progress : bool, default=True
        Show a progress bar over the constraints on stderr.

    Returns
    -------
    dict
        The content of ``demo.json``; ``results`` holds one record per constraint and
        method.
    """
    from tqdm import tqdm

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    arm = ThreeLinkArm()
    test_seed = np.random.SeedSequence(seed).spawn(1)[0]
    results: list[dict[str, Any]] = []
    started = time.perf_counter()
    bar = tqdm(
        constraints, desc="cclearn demo", unit="constraint", file=sys.stderr, disable=not progress
    )
    for constraint in bar:
        bar.set_postfix_str(constraint)
        train = make_arm(constraint, n_trajectories, random_state=seed, arm=arm)
        test = make_arm(
            constraint, n_trajectories, random_state=np.random.default_rng(test_seed), arm=arm
        )

        seconds: dict[str, float] = {}
        # one fit at a time, each in threads (every CPU): the same models as in one thread
        alpha, selection = fit_arm(
            train.X, train.U, n_basis=n_basis, random_state=seed, timings=seconds, n_jobs=-1
        )

        U_ns_pred = alpha.predict_null_space(test.X)
        nnce = metrics.nnce(test.U_ns, U_ns_pred, test.U)
        projections = {
            "alpha": alpha.predict_projection(test.X),
            "lambda": selection.predict_projection(test.X),
        }
        found = {"alpha": alpha.n_constraints_, "lambda": selection.n_constraints_}
        for method, projection in projections.items():
            results.append(
                {
                    "constraint": constraint,
                    "method": method,
                    "label": METHODS[method],
                    "n_constraints": int(found[method]),
                    "true_n_constraints": int(test.A.shape[1]),
                    "nnce": _finite_or_none(nnce),
                    **{
                        name: _finite_or_none(value)
                        for name, value in projection_errors(projection, test).items()
                    },
                    "fit_seconds": seconds[method],
                }
            )

        first = test.trajectory == 0
        plot_null_space(
            test.info["per_sample"]["time_index"][first] * test.info["dt"],
            test.U_ns[first],
            {
                "ũ_ns (step 1)": U_ns_pred[first],
                **{
                    f"Ñu, {METHODS[method]}": np.einsum(
                        "nij,nj->ni", projection[first], test.U[first]
                    )
                    for method, projection in projections.items()
                },
            },
            out_dir / f"null_space_{constraint}.png",
            joint_names=[f"joint {j + 1} [rad/s]" for j in range(test.U.shape[1])],
            title=f"Null-space component, constraint {constraint}, first test trajectory",
        )
    bar.close()

    errors = np.array(
        [
            [
                [np.nan if r[metric] is None else r[metric] for metric in _METRICS]
                for r in results
                if r["constraint"] == constraint
            ]
            for constraint in constraints
        ]
    )
    plot_errors(
        errors,
        list(constraints),
        list(METHODS.values()),
        [metric.upper() for metric in _METRICS],
        out_dir / "errors.png",
        title=f"Three-link arm, test data ({n_trajectories} trajectories)",
    )
    summary = {
        "cclearn_version": __version__,
        "system": "three_link_arm",
        "seed": seed,
        "test_seed": f"numpy.random.SeedSequence({seed}).spawn(1)[0]",
        "n_trajectories": n_trajectories,
        "n_basis": n_basis,
        "metrics_normalised_by": "total variance of the test actions U",
        "fit_seconds_note": "learn Λ: step 2 only (step 1 is shared with learn α)",
        "results": results,
        "total_seconds": time.perf_counter() - started,
    }
    with atomic_output(out_dir / f"{NAME}.json", "w") as stream:
        stream.write(json.dumps(summary, indent=2) + "\n")
    return summary


def format_table(results: Sequence[dict[str, Any]]) -> str:
    """Plain-text table of demo results, columns aligned."""
    header = ["constraint", "method", "S found", "NNCE", "NPPE", "NPOE", "fit s"]
    rows = [header]
    for r in results:
        rows.append(
            [
                r["constraint"],
                r["label"],
                f"{r['n_constraints']} (true {r['true_n_constraints']})",
                *("n/a" if r[m] is None else f"{r[m]:.3e}" for m in _METRICS),
                f"{r['fit_seconds']:.2f}" + ("*" if r["method"] == "lambda" else ""),
            ]
        )
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
    lines = [
        "  ".join(
            cell.ljust(width) if i < 3 else cell.rjust(width)
            for i, (cell, width) in enumerate(zip(row, widths, strict=True))
        ).rstrip()
        for row in rows
    ]
    lines.insert(1, "-" * len(lines[0]))
    lines.append("* step 2 only: learn Λ reuses the null-space component learnt for learn α")
    return "\n".join(lines)


# ------------------------------------------------------------------- figure
def plot_null_space(
    time: ArrayLike,
    true: ArrayLike,
    learnt: Mapping[str, ArrayLike],
    path: str | os.PathLike,
    *,
    joint_names: Sequence[str] | None = None,
    title: str | None = None,
) -> None:
    """True against learnt null-space components over time, one panel per action dimension.

    Parameters
    ----------
    time : array-like of shape (n_steps,)
    true : array-like of shape (n_steps, n_action)
        True null-space component u_ns.
    learnt : mapping of str to array-like of shape (n_steps, n_action)
        Learnt estimates by label (e.g. ũ_ns from step 1, Ñu from a learnt projection).
    path : str or path-like
        Output file.
    joint_names : sequence of n_action str, optional
        Panel labels; ``"u_1"``, ``"u_2"``, … by default.
    title : str, optional
    """
    time = np.asarray(time, dtype=np.float64)
    true = np.asarray(true, dtype=np.float64)
    if time.ndim != 1 or true.ndim != 2 or true.shape[0] != time.shape[0]:
        raise ValueError(
            "time must have shape (n_steps,) and true shape (n_steps, n_action); "
            f"got {time.shape} and {true.shape}."
        )
    curves = {label: np.asarray(values, dtype=np.float64) for label, values in learnt.items()}
    for label, values in curves.items():
        if values.shape != true.shape:
            raise ValueError(
                f"learnt[{label!r}] must have the shape of true, {true.shape}; got {values.shape}."
            )
    n_action = true.shape[1]
    names = (
        list(joint_names) if joint_names is not None else [f"u_{i + 1}" for i in range(n_action)]
    )
    if len(names) != n_action:
        raise ValueError(f"joint_names must have {n_action} entries; got {len(names)}.")
    figure = new_figure((7.0, 1.9 * n_action + 0.6))
    axes = figure.subplots(n_action, 1, sharex=True, squeeze=False)[:, 0]
    for i, axis in enumerate(axes):
        axis.plot(time, true[:, i], color="black", linewidth=2.0, label="true")
        for label, values in curves.items():
            axis.plot(time, values[:, i], linestyle="--", linewidth=1.3, label=label)
        axis.set_ylabel(names[i])
        axis.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(loc="best", fontsize="small")
    if title:
        figure.suptitle(title)
    save_figure(figure, path)
