"""``cclearn fit``: a :class:`~cclearn.ProjectionLearner` fitted to states and actions.

The old recording form, ``cclearn fit DATA... --positions COLS --velocity-from-positions
…``, still works: :class:`FitCommand` hands it on to ``cclearn fit-recording`` (without
``--velocity-from-positions``, which that command does not need) after a one-line
deprecation note on stderr (not with ``--quiet``).

Progress: see :mod:`._progress`.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from pathlib import Path

import click

from .. import (
    ClosedFormConstraint,
    ConstraintModel,
    IdentifiabilityWarning,
    ProjectionLearner,
)
from .._base import named
from .._noise_check import NOISE_CONTRAST
from .._refine import RANK_SHARE, non_smooth_shares
from .._tabular import read_columns
from ._fit_recording import fit_recording
from ._progress import Progress
from ._shared import (
    CliError,
    OneLineUsage,
    check_folder,
    columns,
    delimiter_option,
    echo,
    model_options,
    quiet_option,
)

__all__ = ["DEPRECATION_NOTE", "FitCommand", "fit"]

#: Printed on stderr when ``cclearn fit`` is given the old recording form.
DEPRECATION_NOTE = "note: `cclearn fit --positions` is deprecated; use `cclearn fit-recording`"
_RECORDING_FLAG = "--velocity-from-positions"


def _options(args: Sequence[str]) -> list[str]:
    """The arguments before a ``--`` (after it, everything is DATA)."""
    return list(args[: args.index("--")]) if "--" in args else list(args)


def _is_recording_form(args: Sequence[str]) -> bool:
    for arg in args:
        if arg == "--":  # what follows is DATA, not options
            return False
        if arg in ("--positions", _RECORDING_FLAG) or arg.startswith("--positions="):
            return True
    return False


def _constraint_model(
    kind,
    n_basis,
    n_constraints,
    method,
    tol,
    seed,
    linear_features=False,
    jobs=None,
    objective="auto",
):
    """Step 2: fitted alone for actions without a task part (``--no-task-part``), or
    given to the ProjectionLearner (``--linear-features``, which step 2 needs too)."""
    step2, own = ConstraintModel, {"n_jobs": jobs, "objective": objective}
    if method == "closed_form":  # eigen-decompositions: no threads, no row objective
        step2, own = ClosedFormConstraint, {}
    return step2(
        kind,
        n_basis,
        n_constraints=n_constraints,
        tol=tol,
        linear_features=linear_features,
        random_state=seed,
        **own,
    )


class FitCommand(OneLineUsage):
    """``cclearn fit``, which passes the old recording form on to ``fit-recording``."""

    def make_context(self, info_name, args, parent=None, **extra) -> click.Context:
        if _is_recording_form(args):
            if not {"--quiet", "-q"} & set(_options(args)):
                click.echo(DEPRECATION_NOTE, err=True)
            kept = [arg for arg in args if arg != _RECORDING_FLAG]
            return fit_recording.make_context("fit-recording", kept, parent=parent, **extra)
        return super().make_context(info_name, args, parent=parent, **extra)


def _task_weight(value: str) -> float | str:
    """``--task-weight``: "auto" or a number >= 0."""
    if value == "auto":
        return value
    try:
        weight = float(value)
    except ValueError:
        weight = float("nan")
    if not weight >= 0:  # also refuses nan
        raise click.BadParameter(f"expected a number >= 0 or 'auto'; got {value!r}.")
    return weight


@click.command(cls=FitCommand)
@click.argument("data", type=click.Path(path_type=Path))
@click.option(
    "--states",
    required=True,
    metavar="COLS",
    callback=columns("--states"),
    help="Comma-separated state columns (CSV) or arrays (NPZ).",
)
@click.option(
    "--actions",
    required=True,
    metavar="COLS",
    callback=columns("--actions"),
    help="Comma-separated action columns (CSV) or arrays (NPZ).",
)
@delimiter_option
@model_options(default_kind="state_dependent")
@click.option(
    "--no-task-part",
    is_flag=True,
    help="The actions have no task part (b = 0: u = N π, e.g. measured velocities of a "
    "motion that only the constraint shapes): fit the constraint to them directly, "
    "without step 1.",
)
@click.option(
    "--tol",
    type=click.FloatRange(min=0, min_open=True),
    default=1e-2,
    show_default=True,
    help="Rank tolerance of step 2. With --no-task-part: above the share of the action "
    "energy that noise puts along one direction.",
)
@click.option(
    "--task-weight",
    default="0",
    show_default=True,
    callback=lambda ctx, param, value: _task_weight(value),
    metavar="[τ|auto]",
    help="Step 1's weight on the task-space energy (ProjectionLearner's task_weight), for "
    "null spaces of two or more dimensions: a number >= 0, or 'auto' to try 0, 1e-5 and "
    "1e-3 and keep the smallest whose null-space component has not shrunk.",
)
@click.option(
    "--refine",
    type=click.Choice(["auto", "rank", "off"]),
    default="auto",
    show_default=True,
    help="Refine the constraint with the actions themselves (ProjectionLearner's refine): "
    "'auto' where supported, 'rank' also chooses the number of constraints by it (for "
    "null spaces of two or more dimensions, where step 1's component shrinks), 'off' is "
    "the paper's method.",
)
@click.option(
    "--constraint-basis",
    type=click.IntRange(min=1),
    default=None,
    metavar="M",
    help="Radial basis functions of step 2's constraint (default: --n-basis).",
)
@click.option(
    "--linear-features",
    is_flag=True,
    help="Append the state x to the radial basis functions of every step (step 1, step "
    "2's constraint and the refinement): for constraints whose normal is close to an "
    "affine function of x, such as the points of a sphere or another quadric.",
)
@click.option(
    "--refine-basis",
    type=click.IntRange(min=1),
    default=None,
    metavar="M",
    help="The refinement measures N u against M radial basis functions of its own "
    "instead of step 1's (ProjectionLearner's refine_basis), leaving step 1 as it is. "
    "For a constraint whose normal turns all the way round (a whole sphere: with "
    "--kind vector_field --linear-features --constraint-basis 1 --refine rank "
    "--task-weight auto, M = 200).",
)
@click.option(
    "--refine-removal",
    type=click.FloatRange(min=0),
    default=0.0,
    show_default=True,
    metavar="MU",
    help="With --refine rank: weigh the motion each row tried takes out of u by MU while "
    "the refinement chooses S (ProjectionLearner's refine_removal; the rows kept are then "
    "refined without it). 0 is the plain rule.",
)
@click.option(
    "--objective",
    type=click.Choice(["auto", "ns", "combined"]),
    default="auto",
    show_default=True,
    help="What step 2 fits each constraint row with (ConstraintModel's objective): 'ns' is "
    "eq. (7), the paper's; 'combined' eq. (9); 'auto' eq. (9) where rows that turn with x "
    "leave two or more free directions, which eq. (7) cannot pin, else eq. (7). The "
    "iterative method's only (not with --method closed_form).",
)
@click.option(
    "--jobs",
    type=click.IntRange(min=1),
    default=None,
    show_default="every CPU",
    metavar="N",
    help="Threads for the independent parts of the fit (step 1's fold paths, the "
    "screening of starts): the model is the same for every N, only the time changes.",
)
@quiet_option
def fit(
    data: Path,
    states: list[str],
    actions: list[str],
    delimiter: str | None,
    model_path: Path,
    kind: str,
    n_basis: int,
    n_constraints: int | None,
    method: str,
    seed: int,
    no_task_part: bool,
    tol: float,
    task_weight: float | str,
    refine: str,
    constraint_basis: int | None,
    linear_features: bool,
    refine_basis: int | None,
    refine_removal: float,
    objective: str,
    jobs: int | None,
    quiet: bool,
) -> None:
    """Fit a model to states and actions in DATA and save it.

    DATA is CSV with a header row (columns by name) or NPZ (arrays by name). Printed are
    the number of constraints found, the rank trace that chose it and how far each row
    kept stands out of the noise. For a recording of positions (no actions), see
    'cclearn fit-recording'.

    What the data must hold: the task part of the actions must vary between
    demonstrations through the same states (e.g. a target drawn per demonstration). A
    task part that is one fixed function of the state cannot be told from null-space
    motion (S = 0 comes out, with a warning). Actions with no task part at all (b = 0)
    need --no-task-part.
    """
    started = time.perf_counter()
    check_folder(model_path)
    jobs = -1 if jobs is None else jobs  # every CPU this process may use: the same model
    for given, option in ((refine_basis is not None, "basis"), (refine_removal > 0, "removal")):
        if no_task_part and given:
            raise CliError(
                f"--refine-{option} needs a task part to refine against; it does not go "
                "with --no-task-part."
            )
    if method == "closed_form" and objective != "auto":
        raise CliError(
            f"--objective {objective} chooses what the iterative method fits its rows with; "
            "it does not go with --method closed_form."
        )
    X, U = read_columns(data, states, actions, min_rows=2, delimiter=delimiter)
    progress = Progress.for_rows(X.shape[0], quiet, started)
    progress.step(f"read {X.shape[0]} rows from {data}")
    if no_task_part:
        basis = constraint_basis or n_basis
        model = _constraint_model(
            kind, basis, n_constraints, method, tol, seed, linear_features, jobs, objective
        )
    else:
        if linear_features:  # step 2 is given whole: its basis takes x too
            basis = constraint_basis or n_basis
            # unseeded, so that the learner seeds it from --seed as it seeds its own step 2
            constraint = _constraint_model(
                kind, basis, n_constraints, method, tol, None, True, objective=objective
            )
            step2 = {"constraint": constraint}
        else:
            step2 = {
                "kind": kind,
                "constraint_basis": constraint_basis,
                "n_constraints": n_constraints,
                "method": method,
                "tol": tol,
                "objective": objective,
            }
        model = ProjectionLearner(
            n_basis=n_basis,
            linear_features=linear_features,
            task_weight=task_weight,
            refine=False if refine == "off" else refine,
            refine_basis=refine_basis,
            refine_removal=refine_removal,
            random_state=seed,
            n_jobs=jobs,
            **step2,
        )
    tic = time.perf_counter()
    with progress.library_steps(), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentifiabilityWarning)
        # the model remembers the column names
        model.fit(named(X, states), named(U, actions))
    for warning in caught:
        if issubclass(warning.category, IdentifiabilityWarning):
            click.echo(f"cclearn: warning: {warning.message}", err=True)
        else:
            warnings.warn_explicit(
                warning.message, warning.category, warning.filename, warning.lineno
            )
    seconds = time.perf_counter() - tic
    model.save(model_path)
    progress.step(f"done; model saved to {model_path}")
    constraint = model if no_task_part else model.constraint_
    echo(
        f"fitted on {X.shape[0]} samples ({X.shape[1]} state, {U.shape[1]} action columns) "
        f"in {seconds:.2f} s" + (" as null-space motion (b = 0)" if no_task_part else "")
    )
    echo(f"constraints found: {model.n_constraints_}")
    ranked = None if no_task_part else (model.refinement_ or {}).get("rank_costs")
    if ranked is not None:
        shares = non_smooth_shares(ranked, model.refinement_["rank_energies"])
        echo(
            f"chosen by the refinement (step 2's own rule: "
            f"{model.refinement_['step2_n_constraints']}); a row is kept while the share of "
            "the motion it takes out of N u that is not smooth exceeds "
            f"{RANK_SHARE:g}:"
        )
        for s, share in enumerate(shares, start=1):
            mark = "  <- kept" if s <= model.n_constraints_ else "  <- rejected"
            echo(f"  row {s}: {share:.4g}{mark}")
        echo("step 2's rank trace, for its own rule:")
    echo(f"rank trace (objectives for S = 0, 1, ...; {constraint.rank_rule_}):")
    names = ("ns", "ts", "combined")
    echo("  S  " + "".join(f"{name:>14}" for name in names))
    for s in range(len(constraint.rank_trace_["ns"])):
        values = "".join(f"{constraint.rank_trace_[name][s]:>14.6g}" for name in names)
        mark = "  <- chosen" if s == model.n_constraints_ and ranked is None else ""
        echo(f"  {s:<3}{values}{mark}")
    contrasts = getattr(constraint, "task_contrasts_", None)
    if contrasts is not None and contrasts.size:
        echo(
            "rows against the noise (task variation along each row kept over that left per "
            f"free direction; about 1 for noise, each must reach {NOISE_CONTRAST:g}): "
            + ", ".join(f"{value:.3g}" for value in contrasts)
        )
    echo(f"model saved to {model_path}")
