"""``cclearn predict``: null-space components and projections of a saved model."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from .. import load
from .._tabular import read_columns, write_columns
from ._shared import CliError, OneLineUsage, check_folder, columns, delimiter_option

__all__ = ["predict"]


@click.command(cls=OneLineUsage)
@click.argument("model_path", metavar="MODEL", type=click.Path(path_type=Path))
@click.argument("data", type=click.Path(path_type=Path))
@click.option(
    "--states",
    required=True,
    metavar="COLS",
    callback=columns("--states"),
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
@delimiter_option
def predict(
    model_path: Path, data: Path, states: list[str], out_path: Path, delimiter: str | None
) -> None:
    """Predict null-space components and projections for states in DATA.

    FILE gets columns u_ns_0.. (null-space component) and N_0_0.. (projection,
    row by row). A constraint model alone (as saved by 'cclearn fit-recording')
    predicts the projection only.
    """
    model = load(model_path)
    if not hasattr(model, "predict_projection"):
        raise CliError(
            f"{str(model_path)!r} holds a {type(model).__name__}; predict needs a model "
            "with a projection, as saved by 'cclearn fit'."
        )
    check_folder(out_path)
    (X,) = read_columns(data, states, delimiter=delimiter)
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
