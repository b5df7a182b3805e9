"""The ``cclearn`` command line: ``demo``, ``fit``, ``predict`` and ``reproduce``.

It sits on top of the library and adds no learning of its own. Every failure the user can
cause (a missing file, an unknown column, a non-numeric cell, too few rows, an invalid
parameter) ends with one line ``cclearn: error: <message>`` on stderr and exit status 2.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import click
import numpy as np

import cclearn

from ._atomic import atomic_output
from ._tabular import parse_columns, read_columns, write_columns

__all__ = ["main", "run_demo", "format_table", "DEMO_CONSTRAINTS", "DEMO_METHODS"]

#: Constraints of the three-link arm simulated by ``cclearn demo`` (paper §4.3).
DEMO_CONSTRAINTS = ("xz", "xtheta", "ztheta")
#: Method keys of the demo and their labels.
DEMO_METHODS = {"alpha": "learn α", "lambda": "learn Λ"}
_METRICS = ("nnce", "nppe", "npoe")
# kinds that need nothing but data; "selection" also needs a Jacobian function
_CLI_KINDS = tuple(kind for kind in cclearn.KINDS if kind != "selection")


class CliError(click.ClickException):
    """A user error: shown as one line ``cclearn: error: …``, exit status 2."""

    exit_code = 2

    def __init__(self, message: object) -> None:
        # a message over several lines would break "one line per error"
        super().__init__(" ".join(str(message).split()))

    def show(self, file=None) -> None:
        click.echo(f"cclearn: error: {self.format_message()}", err=True, file=file)


class _Group(click.Group):
    """Turns the library's ValueError (and OSError from files) into a :class:`CliError`."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except (ValueError, OSError) as exc:
            raise CliError(exc) from None


def _columns(option: str):
    def convert(ctx: click.Context, param: click.Parameter, value: str | None):
        if value is None:
            return None
        try:
            return parse_columns(value, option)
        except ValueError as exc:
            raise CliError(exc) from None

    return convert


def _kind(ctx: click.Context, param: click.Parameter, value: str) -> str:
    if value == "selection":
        raise CliError(
            "--kind selection needs the Jacobian function J(x), which cannot be given on the "
            "command line; fit it from Python with "
            "cclearn.ProjectionLearner(kind='selection', jacobian=f), or choose --kind "
            f"{' or '.join(_CLI_KINDS)}."
        )
    if value not in _CLI_KINDS:
        raise CliError(f"--kind must be one of {', '.join(_CLI_KINDS)}; got {value!r}.")
    return value


def _check_folder(path: Path) -> None:
    """Refuse an output path in a missing folder before any work is done."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise CliError(f"cannot write {str(path)!r}: there is no folder {str(folder)!r}.")


# --------------------------------------------------------------------------- demo
def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def run_demo(
    out_dir: str | os.PathLike,
    *,
    seed: int = 0,
    n_trajectories: int = 50,
    n_basis: int = 100,
    constraints: Sequence[str] = DEMO_CONSTRAINTS,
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

    from . import plotting
    from .experiments._common import projection_errors
    from .experiments.arm import fit_arm
    from .systems import ThreeLinkArm, make_arm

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
        alpha, selection = fit_arm(
            train.X, train.U, n_basis=n_basis, random_state=seed, timings=seconds
        )

        U_ns_pred = alpha.predict_null_space(test.X)
        nnce = cclearn.metrics.nnce(test.U_ns, U_ns_pred, test.U)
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
                    "label": DEMO_METHODS[method],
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
        plotting.plot_null_space(
            test.info["per_sample"]["time_index"][first] * test.info["dt"],
            test.U_ns[first],
            {
                "ũ_ns (step 1)": U_ns_pred[first],
                **{
                    f"Ñu, {DEMO_METHODS[method]}": np.einsum(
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
    plotting.plot_errors(
        errors,
        list(constraints),
        list(DEMO_METHODS.values()),
        [metric.upper() for metric in _METRICS],
        out_dir / "errors.png",
        title=f"Three-link arm, test data ({n_trajectories} trajectories)",
    )
    summary = {
        "cclearn_version": cclearn.__version__,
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
    with atomic_output(out_dir / "demo.json", "w") as stream:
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


# ------------------------------------------------------------------------ commands
@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(cclearn.__version__, "--version", prog_name="cclearn")
def cli() -> None:
    """Constraint-consistent learning: learn null-space projections from (state, action)
    data (Lin & Howard, 2016)."""


@cli.command()
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("cclearn-demo"),
    show_default=True,
    metavar="DIR",
    help="Folder for demo.json and the figures.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
@click.option(
    "--trajectories",
    "n_trajectories",
    type=click.IntRange(min=1),
    default=50,
    show_default=True,
    help="Trajectories (of 50 steps) for training and for testing.",
)
def demo(out_dir: Path, seed: int, n_trajectories: int) -> None:
    """Learn a simulated three-link arm's constraints two ways and compare.

    Writes DIR/demo.json, DIR/errors.png and DIR/null_space_<constraint>.png.
    """
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(
            f"cannot create the output folder {str(out_dir)!r}: {exc.strerror}."
        ) from None
    summary = run_demo(out_dir, seed=seed, n_trajectories=n_trajectories)
    click.echo(format_table(summary["results"]))
    click.echo(f"total {summary['total_seconds']:.1f} s; results and figures in {out_dir}")


@cli.command()
@click.argument("data", type=click.Path(path_type=Path))
@click.option(
    "--states",
    required=True,
    metavar="COLS",
    callback=_columns("--states"),
    help="Comma-separated state columns (CSV) or arrays (NPZ).",
)
@click.option(
    "--actions",
    required=True,
    metavar="COLS",
    callback=_columns("--actions"),
    help="Comma-separated action columns (CSV) or arrays (NPZ).",
)
@click.option(
    "--out",
    "model_path",
    required=True,
    type=click.Path(path_type=Path),
    metavar="MODEL",
    help="Where to save the fitted model (.npz).",
)
@click.option(
    "--kind",
    default="state_dependent",
    show_default=True,
    callback=_kind,
    metavar="[" + "|".join(_CLI_KINDS) + "]",
    help="Constraint model.",
)
@click.option(
    "--n-basis",
    type=click.IntRange(min=1),
    default=16,
    show_default=True,
    help="Radial basis functions.",
)
@click.option(
    "--n-constraints",
    type=click.IntRange(min=0),
    default=None,
    help="Fix the number of constraints instead of choosing it.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
def fit(
    data: Path,
    states: list[str],
    actions: list[str],
    model_path: Path,
    kind: str,
    n_basis: int,
    n_constraints: int | None,
    seed: int,
) -> None:
    """Fit a model to states and actions in DATA and save it.

    DATA is CSV with a header row (columns by name) or NPZ (arrays by name).
    """
    _check_folder(model_path)
    X, U = read_columns(data, states, actions, min_rows=2)
    model = cclearn.ProjectionLearner(
        kind=kind, n_basis=n_basis, n_constraints=n_constraints, random_state=seed
    )
    tic = time.perf_counter()
    model.fit(X, U)
    seconds = time.perf_counter() - tic
    model.save(model_path)
    constraint = model.constraint_
    click.echo(
        f"fitted on {X.shape[0]} samples ({X.shape[1]} state, {U.shape[1]} action columns) "
        f"in {seconds:.2f} s"
    )
    click.echo(f"constraints found: {model.n_constraints_}")
    threshold = constraint.tol * constraint.rank_scale_
    click.echo(
        f"rank trace (objectives for S = 0, 1, ...; S grows while {constraint.rank_objective!r} "
        f"rises by at most {threshold:.4g}):"
    )
    names = ("ns", "ts", "combined")
    click.echo("  S  " + "".join(f"{name:>14}" for name in names))
    for s in range(len(constraint.rank_trace_["ns"])):
        values = "".join(f"{constraint.rank_trace_[name][s]:>14.6g}" for name in names)
        mark = "  <- chosen" if s == model.n_constraints_ else ""
        click.echo(f"  {s:<3}{values}{mark}")
    click.echo(f"model saved to {model_path}")


@cli.command()
@click.argument("model_path", metavar="MODEL", type=click.Path(path_type=Path))
@click.argument("data", type=click.Path(path_type=Path))
@click.option(
    "--states",
    required=True,
    metavar="COLS",
    callback=_columns("--states"),
    help="Comma-separated state columns (CSV) or arrays (NPZ), as in fit.",
)
@click.option(
    "--out",
    "out_path",
    required=True,
    type=click.Path(path_type=Path),
    metavar="FILE",
    help="Output: NPZ if FILE ends in .npz, CSV otherwise.",
)
def predict(model_path: Path, data: Path, states: list[str], out_path: Path) -> None:
    """Predict null-space components and projections for states in DATA.

    FILE gets columns u_ns_0.. (null-space component) and N_0_0.. (projection,
    row by row).
    """
    model = cclearn.load(model_path)
    if not isinstance(model, cclearn.ProjectionLearner):
        raise CliError(
            f"{str(model_path)!r} holds a {type(model).__name__}; predict needs a "
            "ProjectionLearner, as saved by 'cclearn fit'."
        )
    _check_folder(out_path)
    (X,) = read_columns(data, states)
    if X.shape[1] != model.n_features_in_:
        raise CliError(
            f"the model was fitted on {model.n_features_in_} state column(s); --states gives "
            f"{X.shape[1]}."
        )
    null_space = model.predict_null_space(X)
    projection = model.predict_projection(X)
    n_action = null_space.shape[1]
    names = [f"u_ns_{i}" for i in range(n_action)]
    names += [f"N_{i}_{j}" for i in range(n_action) for j in range(n_action)]
    values = np.hstack([null_space, projection.reshape(X.shape[0], -1)])
    write_columns(out_path, names, values)
    click.echo(f"wrote {values.shape[0]} rows x {values.shape[1]} columns to {out_path}")


# ---------------------------------------------------------------------- reproduce
class _OneLineUsage(click.Command):
    """Reports a bad option or argument as one line ``cclearn: error: …``, exit status 2."""

    def make_context(self, info_name, args, parent=None, **extra) -> click.Context:
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except click.UsageError as exc:
            raise CliError(exc.format_message()) from None


def _reproduce_names() -> list[str]:
    # the names are fixed; listing them here keeps ``cclearn --help`` from importing
    # joblib and matplotlib through the experiments subpackage
    return ["toy", "arm", "rank", "sweep-size", "sweep-noise", "trajectories", "all"]


@cli.command(cls=_OneLineUsage)
@click.argument("experiment", type=click.Choice(_reproduce_names()), metavar="EXPERIMENT")
@click.option(
    "--trials",
    type=click.IntRange(min=1),
    default=50,
    show_default=True,
    help="Trials per setting; trial k is seeded by SeedSequence(SEED).spawn(TRIALS)[k].",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
@click.option(
    "--jobs",
    type=click.IntRange(min=1),
    default=2,
    show_default=True,
    help="Worker processes for the trials.",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("cclearn-results"),
    show_default=True,
    metavar="DIR",
    help="Folder for <name>.json, <name>.md and <name>.png.",
)
def reproduce(experiment: str, trials: int, seed: int, jobs: int, out_dir: Path) -> None:
    """Reproduce a table or figure of the paper (§4), or all of them.

    toy: Table 1; arm: Table 2; rank: Fig. 4; sweep-size and sweep-noise: Fig. 6;
    trajectories: Fig. 7. Writes DIR/<name>.json, DIR/<name>.md (the paper's values
    beside ours) and DIR/<name>.png.
    """
    from .experiments import EXPERIMENTS

    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(
            f"cannot create the output folder {str(out_dir)!r}: {exc.strerror}."
        ) from None
    names = list(EXPERIMENTS) if experiment == "all" else [experiment]
    started = time.perf_counter()
    for name in names:
        EXPERIMENTS[name](out_dir, trials=trials, seed=seed, jobs=jobs)
        click.echo((out_dir / f"{name}.md").read_text(encoding="utf-8"))
    click.echo(f"total {time.perf_counter() - started:.1f} s; results and figures in {out_dir}")


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the ``cclearn`` console script."""
    cli.main(args=list(argv) if argv is not None else None, prog_name="cclearn")


if __name__ == "__main__":
    main()
