"""``cclearn fit-recording``: the constraint of position recordings made with b = 0.

The recordings are loaded, cleaned and differentiated by
:func:`cclearn.recordings.load_recording`; the constraint is learnt from the velocities and
checked by :func:`cclearn.recordings.validate_surface`. Progress: see :mod:`._progress`.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import click
import numpy as np

from .. import recordings
from .._step2 import IdentifiabilityWarning
from .._tabular import delimiter_default
from ._progress import Progress
from ._shared import (
    OneLineUsage,
    check_folder,
    columns,
    delimiter_option,
    echo,
    model_options,
    quiet_option,
)

__all__ = ["fit_recording"]


@click.command("fit-recording", cls=OneLineUsage)
@click.argument("data", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--positions",
    required=True,
    metavar="COLS",
    callback=columns("--positions"),
    help="Comma-separated position columns (CSV). A repeated header name means its first "
    "occurrence; NAME.k is the occurrence after the first k, #k the k-th column.",
)
@click.option(
    "--time",
    "time_column",
    required=True,
    metavar="COL",
    help="The time column (ns or s, detected; see --time-unit).",
)
@click.option(
    "--time-unit",
    type=click.Choice(["auto", *recordings.TIME_UNITS]),
    default="auto",
    show_default=True,
    help="Unit of the time column; auto tells ns from s.",
)
@click.option(
    "--trajectory",
    "trajectory_column",
    metavar="COL",
    help="Column of trajectory ids.",
)
@click.option(
    "--figure",
    "figure_path",
    type=click.Path(path_type=Path),
    metavar="PATH",
    help="Write a 3-D figure of positions, plane and constraint.",
)
@click.option(
    "--rule",
    type=click.Choice(["heldout", "noise"]),
    default="heldout",
    show_default=True,
    help="How S is chosen: held-out share of the motion along each constraint (scale-free), "
    "or a tolerance tied to the raw-difference noise.",
)
@click.option(
    "--share",
    type=click.FloatRange(min=0, max=1, min_open=True),
    default=recordings.HELDOUT_SHARE,
    show_default=True,
    help="--rule heldout: keep a constraint while its held-out share is at most this.",
)
@delimiter_option
@model_options(default_kind="state_independent")
@quiet_option
def fit_recording(
    data: tuple[Path, ...],
    positions: list[str],
    time_column: str,
    time_unit: str,
    trajectory_column: str | None,
    figure_path: Path | None,
    rule: str,
    share: float,
    delimiter: str | None,
    model_path: Path,
    kind: str,
    n_basis: int,
    n_constraints: int | None,
    method: str,
    seed: int,
    quiet: bool,
) -> None:
    """Learn the constraint of position recordings in DATA and save it.

    DATA is one or more CSV recordings of positions under a constant constraint with no
    task part (e.g. a fingertip sliding on a surface). They are cleaned (glitches repaired
    or dropped, stationary parts dropped), differentiated (Savitzky-Golay) and a constraint
    model is fitted to the velocities; printed are the cleaning report, S and the rule that
    chose it, the median angles to the normals of a plane and of a quadric fitted to the
    positions (on a curved surface use --kind state_dependent and read the quadric's) and a
    held-out NPOE (fit on the first 70 %, test on the rest).
    """
    check_folder(model_path)
    if figure_path is not None:
        check_folder(figure_path)
    started = time.perf_counter()
    # the recordings loader reads CSV without a delimiter argument: set for the call
    with delimiter_default(delimiter):
        recording = recordings.load_recording(
            list(data),
            positions,
            time_column,
            time_unit=time_unit,
            trajectory=trajectory_column,
        )
    report = recording.report
    progress = Progress.for_rows(report.n_rows, quiet, started)
    progress.step(f"read and cleaned {report.n_rows} rows: {recording.X.shape[0]} moving samples")
    echo("cleaning:")
    for line in report.lines():
        echo(f"  {line}")
    progress.step(
        f"fitting the constraint on {recording.X.shape[0]} samples, then the held-out check"
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentifiabilityWarning)
        validation = recordings.validate_surface(
            recording,
            kind=kind,
            n_constraints=n_constraints,
            rule=rule,
            share=share,
            n_basis=n_basis,
            method=method,
            random_state=seed,
        )
    margins = [w for w in caught if issubclass(w.category, IdentifiabilityWarning)]
    for warning in margins[:1]:  # the full fit's; the held-out fit's may repeat it
        click.echo(f"cclearn: warning: {warning.message}", err=True)
    for warning in caught:
        if warning not in margins:
            warnings.warn_explicit(
                warning.message, warning.category, warning.filename, warning.lineno
            )
    found = validation.fit
    echo(f"constraints found: {found.n_constraints}")
    echo(f"  rule: {found.rule}")
    if np.isfinite(found.noise_energy) and found.noise_energy > 0:
        units = ", ".join(f"{e:.3g}" for e in found.direction_energies / found.noise_energy)
        echo(f"  energy of U along its principal directions, in units of N sigma^2: {units}")
    normal = ", ".join(f"{c:+.4f}" for c in validation.normal)
    echo(
        f"plane fitted to {recording.positions.shape[0]} cleaned positions: normal "
        f"({normal}), rms distance {validation.plane_rms:.4g}"
    )
    angle = (
        "n/a (no constraint learnt)"
        if np.isnan(validation.angle)
        else (f"{validation.angle:.2f} deg")
    )
    echo(f"angle between learnt constraint and plane normal: {angle}")
    quadric = validation.quadric
    if not np.isnan(validation.quadric_angle):
        echo(
            f"quadric fitted to the positions (rms distance {quadric.rms:.4g}): median angle "
            f"between learnt constraint and its normals {validation.quadric_angle:.2f} deg"
        )
    held = validation.heldout_fit
    echo(
        f"held-out NPOE (fit on the first {validation.n_train} samples, tested on the last "
        f"{validation.n_test}; S = {held.n_constraints}): {validation.heldout_npoe:.4g} "
        f"(best constant S = {held.n_constraints} constraint of the test part itself: "
        f"{validation.heldout_floor:.4g})"
    )
    found.model.save(model_path)
    progress.step(f"done; model saved to {model_path}")
    if figure_path is not None:
        # imported here: matplotlib only when a figure is asked for
        from ..recordings._figure import plot_surface_recording

        plot_surface_recording(
            recording.positions,
            validation.normal,
            validation.centre,
            found.model,
            figure_path,
            quadric=quadric,
            title=(
                f"{', '.join(p.name for p in data)}: S = {found.n_constraints}; from the plane "
                f"normal {angle}, from the quadric's {validation.quadric_angle:.2f} deg"
            ),
        )
        echo(f"figure written to {figure_path}")
    echo(f"model ({type(found.model).__name__}) saved to {model_path}")
    echo(f"total {time.perf_counter() - started:.2f} s")
