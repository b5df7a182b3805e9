"""The ``cclearn`` command line: ``demo``, ``fit``, ``predict`` and ``reproduce``.

It sits on top of the library and adds no learning of its own. Every failure the user can
cause (a missing file, an unknown column, a non-numeric cell, too few rows, an invalid
parameter) ends with one line ``cclearn: error: <message>`` on stderr and exit status 2.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import click
import numpy as np

import cclearn

from ._tabular import parse_columns, read_columns, write_columns

__all__ = ["main"]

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


# raised by click (8.2 and later) for a bare ``cclearn``; older click prints help itself
_NoArgsIsHelp = getattr(click.exceptions, "NoArgsIsHelpError", ())


class _OneLineUsage(click.Command):
    """Reports a bad option or argument as one line ``cclearn: error: …``, exit status 2."""

    def make_context(self, info_name, args, parent=None, **extra) -> click.Context:
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except click.UsageError as exc:
            raise CliError(exc.format_message()) from None


class _Group(click.Group):
    """Turns the library's ValueError (and OSError from files) into a :class:`CliError`;
    usage errors of the group and of every command are one line too."""

    command_class = _OneLineUsage

    def make_context(self, info_name, args, parent=None, **extra) -> click.Context:
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except _NoArgsIsHelp:
            raise  # plain ``cclearn``: click prints the help
        except click.UsageError as exc:
            raise CliError(exc.format_message()) from None

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except click.UsageError as exc:
            raise CliError(exc.format_message()) from None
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
    from .experiments import demo as experiment

    summary = experiment.run(out_dir, seed=seed, n_trajectories=n_trajectories)
    click.echo(experiment.format_table(summary["results"]))
    click.echo(f"total {summary['total_seconds']:.1f} s; results and figures in {out_dir}")


@cli.command()
@click.argument("data", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--states",
    metavar="COLS",
    callback=_columns("--states"),
    help="Comma-separated state columns (CSV) or arrays (NPZ).",
)
@click.option(
    "--actions",
    metavar="COLS",
    callback=_columns("--actions"),
    help="Comma-separated action columns (CSV) or arrays (NPZ).",
)
@click.option(
    "--positions",
    metavar="COLS",
    callback=_columns("--positions"),
    help="Recording mode: comma-separated position columns (CSV). A repeated header "
    "name means its first occurrence; NAME.k is the occurrence after the first k, #k "
    "the k-th column.",
)
@click.option(
    "--time",
    "time_column",
    metavar="COL",
    help="Recording mode: the time column (ns or s, detected; see --time-unit).",
)
@click.option(
    "--velocity-from-positions",
    is_flag=True,
    help="Recording mode: estimate velocities from the positions (Savitzky-Golay) and "
    "learn the constraint from them, with b = 0.",
)
@click.option(
    "--time-unit",
    type=click.Choice(["auto", "s", "ms", "us", "ns"]),
    default=None,
    help="Recording mode: unit of the time column  [default: auto, telling ns from s].",
)
@click.option(
    "--trajectory",
    "trajectory_column",
    metavar="COL",
    help="Recording mode: column of trajectory ids.",
)
@click.option(
    "--figure",
    "figure_path",
    type=click.Path(path_type=Path),
    metavar="PATH",
    help="Recording mode: write a 3-D figure of positions, plane and constraint.",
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
    default=None,
    callback=lambda ctx, param, value: None if value is None else _kind(ctx, param, value),
    metavar="[" + "|".join(_CLI_KINDS) + "]",
    help="Constraint model  [default: state_dependent; state_independent for recordings].",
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
@click.option(
    "--method",
    type=click.Choice(["iterative", "closed_form"]),
    default="iterative",
    show_default=True,
    help="Step 2: Algorithm 1 (Levenberg-Marquardt) or the closed-form estimator.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
def fit(
    data: tuple[Path, ...],
    states: list[str] | None,
    actions: list[str] | None,
    positions: list[str] | None,
    time_column: str | None,
    velocity_from_positions: bool,
    time_unit: str | None,
    trajectory_column: str | None,
    figure_path: Path | None,
    model_path: Path,
    kind: str | None,
    n_basis: int,
    n_constraints: int | None,
    method: str,
    seed: int,
) -> None:
    """Fit a model to states and actions in DATA and save it.

    DATA is CSV with a header row (columns by name) or NPZ (arrays by name), with
    --states and --actions.

    Recording mode: with --positions COLS --time COL --velocity-from-positions, DATA is
    one or more CSV recordings of positions under a constant constraint with no task
    part (e.g. a fingertip sliding on a surface). They are cleaned (glitches repaired or
    dropped, stationary parts dropped), differentiated, and a constraint model is fitted
    to the velocities; printed are the cleaning report, S and the rule that chose it, the
    angle to a plane fitted to the positions and a held-out NPOE (fit on the first 70 %,
    test on the rest).
    """
    recording_options = {
        "--time": time_column,
        "--time-unit": time_unit,
        "--trajectory": trajectory_column,
        "--figure": figure_path,
    }
    if positions is not None or velocity_from_positions:
        _fit_recording(**click.get_current_context().params)
        return
    given = [name for name, value in recording_options.items() if value is not None]
    if given:
        raise CliError(
            f"{', '.join(given)} belong(s) to recording mode: use with --positions COLS "
            "--velocity-from-positions (and without --states/--actions)."
        )
    if states is None or actions is None:
        raise CliError(
            "fit needs --states and --actions, or (for a position recording) --positions, "
            "--time and --velocity-from-positions."
        )
    if len(data) != 1:
        raise CliError(
            f"fit with --states and --actions reads one DATA file; got {len(data)}. "
            "Several files are accepted in recording mode (--positions)."
        )
    (data_path,) = data
    kind = "state_dependent" if kind is None else kind
    _check_folder(model_path)
    X, U = read_columns(data_path, states, actions, min_rows=2)
    model = cclearn.ProjectionLearner(
        kind=kind,
        n_basis=n_basis,
        n_constraints=n_constraints,
        method=method,
        random_state=seed,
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
    if method == "iterative":
        rule = constraint.rank_rule_
    else:
        rule = "S is the smallest minimiser of 'combined'"
    click.echo(f"rank trace (objectives for S = 0, 1, ...; {rule}):")
    names = ("ns", "ts", "combined")
    click.echo("  S  " + "".join(f"{name:>14}" for name in names))
    for s in range(len(constraint.rank_trace_["ns"])):
        values = "".join(f"{constraint.rank_trace_[name][s]:>14.6g}" for name in names)
        mark = "  <- chosen" if s == model.n_constraints_ else ""
        click.echo(f"  {s:<3}{values}{mark}")
    click.echo(f"model saved to {model_path}")


def _fit_recording(
    *, data, states, actions, positions, time_column, velocity_from_positions, time_unit,
    trajectory_column, figure_path, model_path, kind, n_basis, n_constraints, method, seed,
) -> None:  # fmt: skip
    """``cclearn fit`` in recording mode (see :func:`fit`)."""
    from . import recordings

    if states is not None or actions is not None:
        raise CliError(
            "--positions/--velocity-from-positions learn from a position recording and "
            "cannot be combined with --states/--actions; use one mode or the other."
        )
    if positions is None:
        raise CliError("--velocity-from-positions needs --positions COLS (e.g. x,y,z).")
    if not velocity_from_positions:
        raise CliError(
            "--positions needs --velocity-from-positions: the actions are the velocities "
            "estimated from the positions."
        )
    if time_column is None:
        raise CliError("--positions needs --time COL, the column of timestamps.")
    kind = "state_independent" if kind is None else kind
    _check_folder(model_path)
    if figure_path is not None:
        _check_folder(figure_path)
    started = time.perf_counter()
    recording = recordings.load_recording(
        list(data),
        positions,
        time_column,
        time_unit=time_unit or "auto",
        trajectory=trajectory_column,
    )
    report = recording.report
    click.echo("cleaning:")
    for line in report.lines():
        click.echo(f"  {line}")
    validation = recordings.validate_surface(
        recording,
        kind=kind,
        n_constraints=n_constraints,
        n_basis=n_basis,
        method=method,
        random_state=seed,
    )
    found = validation.fit
    click.echo(f"constraints found: {found.n_constraints}")
    click.echo(f"  rule: {found.rule}")
    if np.isfinite(found.noise_energy) and found.noise_energy > 0:
        units = ", ".join(f"{e:.3g}" for e in found.direction_energies / found.noise_energy)
        click.echo(f"  energy of U along its principal directions, in units of N sigma^2: {units}")
    normal = ", ".join(f"{c:+.4f}" for c in validation.normal)
    click.echo(
        f"plane fitted to {recording.positions.shape[0]} cleaned positions: normal "
        f"({normal}), rms distance {validation.plane_rms:.4g}"
    )
    angle = (
        "n/a (no constraint learnt)"
        if np.isnan(validation.angle)
        else (f"{validation.angle:.2f} deg")
    )
    click.echo(f"angle between learnt constraint and plane normal: {angle}")
    held = validation.heldout_fit
    click.echo(
        f"held-out NPOE (fit on the first {validation.n_train} samples, tested on the last "
        f"{validation.n_test}; S = {held.n_constraints}): {validation.heldout_npoe:.4g} "
        f"(best constant S = {held.n_constraints} constraint of the test part itself: "
        f"{validation.heldout_floor:.4g})"
    )
    found.model.save(model_path)
    if figure_path is not None:
        from .recordings._figure import plot_surface_recording

        rows = found.model.predict_constraint(recording.X[:1])[0]
        plot_surface_recording(
            recording.positions,
            validation.normal,
            validation.centre,
            rows,
            figure_path,
            title=f"{', '.join(p.name for p in data)}: S = {found.n_constraints}, angle {angle}",
        )
        click.echo(f"figure written to {figure_path}")
    click.echo(f"model ({type(found.model).__name__}) saved to {model_path}")
    click.echo(f"total {time.perf_counter() - started:.2f} s")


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
    row by row). A constraint model alone (as saved by 'cclearn fit' in recording
    mode) predicts the projection only.
    """
    model = cclearn.load(model_path)
    if not hasattr(model, "predict_projection"):
        raise CliError(
            f"{str(model_path)!r} holds a {type(model).__name__}; predict needs a model "
            "with a projection, as saved by 'cclearn fit'."
        )
    _check_folder(out_path)
    (X,) = read_columns(data, states)
    if X.shape[1] != model.n_features_in_:
        raise CliError(
            f"the model was fitted on {model.n_features_in_} state column(s); --states gives "
            f"{X.shape[1]}."
        )
    projection = model.predict_projection(X)
    n_action = projection.shape[1]
    names = [f"N_{i}_{j}" for i in range(n_action) for j in range(n_action)]
    values = projection.reshape(X.shape[0], -1)
    if hasattr(model, "predict_null_space"):
        names = [f"u_ns_{i}" for i in range(n_action)] + names
        values = np.hstack([model.predict_null_space(X), values])
    write_columns(out_path, names, values)
    click.echo(f"wrote {values.shape[0]} rows x {values.shape[1]} columns to {out_path}")


# ---------------------------------------------------------------------- reproduce
def _reproduce_names() -> list[str]:
    # the names are fixed; listing them here keeps ``cclearn --help`` from importing
    # joblib and matplotlib through the experiments subpackage
    return [
        "toy",
        "arm",
        "arm-dt0.1",
        "rank",
        "sweep-size",
        "sweep-noise",
        "trajectories",
        "adapt",
        "compare",
        "all",
    ]


@cli.command()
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

    toy: Table 1; arm: Table 2 (arm-dt0.1: the same with the arm simulated at dt 0.1 s
    instead of 0.05 s); rank: Fig. 4; sweep-size and sweep-noise: Fig. 6;
    trajectories: Fig. 7; adapt: a learnt constraint and policy carried to a new
    constraint and a new task (§2); compare: the iterative against the closed-form
    constraint estimator. Writes DIR/<name>.json, DIR/<name>.md (the paper's values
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
