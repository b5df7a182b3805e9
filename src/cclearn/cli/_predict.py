"""``cclearn predict``: null-space components and projections of a saved model.

A model saved by ``cclearn fit`` knows the names of its state and action columns
(``feature_names_in_``, ``action_names_``): its states are read from DATA by name, the
actions too when DATA has them (then ũ_ts = u − ũ_ns is written as well), and the output
columns are named after the actions. A model without names needs ``--states`` and names its
outputs by position, as before.
"""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np
from numpy.typing import NDArray

from .. import load
from .._atomic import atomic_output
from .._base import named
from .._tabular import read_columns, read_header, resolve_columns, write_columns
from ._shared import CliError, OneLineUsage, check_folder, columns, delimiter_option

__all__ = ["predict"]

#: Arrays of an NPZ output besides the kept columns.
_NPZ_ARRAYS = ("u_ns", "u_ts", "N", "action_names", "state_names")


def _has_columns(path: Path, names: list[str], delimiter: str | None) -> bool:
    """Whether DATA's header (CSV) or arrays (NPZ) hold every one of ``names``."""
    try:
        header = read_header(path, delimiter)
        if path.suffix.lower() == ".npz":
            return set(names) <= set(header)
        resolve_columns(header, names, path)
    except (OSError, ValueError):
        return False  # unreadable files are reported when the states are read
    return True


def _write_npz(path: Path, arrays: dict[str, NDArray]) -> None:
    with atomic_output(path, "wb") as stream:
        np.savez(stream, **arrays)


@click.command(cls=OneLineUsage)
@click.argument("model_path", metavar="MODEL", type=click.Path(path_type=Path))
@click.argument("data", type=click.Path(path_type=Path))
@click.option(
    "--states",
    default=None,
    metavar="COLS",
    callback=columns("--states"),
    help="Comma-separated state columns (CSV) or arrays (NPZ), as in fit. Default: the "
    "columns the model was fitted on, by name.",
)
@click.option(
    "--actions",
    default=None,
    metavar="COLS",
    callback=columns("--actions"),
    help="Action columns, to also write u_ts = u - u_ns. Default: the model's action "
    "columns, when DATA has them.",
)
@click.option(
    "--keep",
    default=None,
    metavar="COLS",
    callback=columns("--keep"),
    help="Numeric input columns (an id, a time) copied to the output, first.",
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
    model_path: Path,
    data: Path,
    states: list[str] | None,
    actions: list[str] | None,
    keep: list[str] | None,
    out_path: Path,
    delimiter: str | None,
) -> None:
    """Predict null-space components and projections for states in DATA.

    CSV output has the --keep columns, then u_ns_<a> (null-space component),
    u_ts_<a> (task-space part, when the actions are in DATA) and N_<a>_<b>
    (projection, row by row), <a> and <b> the model's action names (0, 1, ...
    for a model fitted without names). NPZ output has arrays u_ns (n, Q), u_ts
    (n, Q), N (n, Q, Q), action_names, state_names and the kept columns. A
    constraint model alone (as saved by 'cclearn fit-recording') predicts the
    projection only.
    """
    model = load(model_path)
    if not hasattr(model, "predict_projection"):
        raise CliError(
            f"{str(model_path)!r} holds a {type(model).__name__}; predict needs a model "
            "with a projection, as saved by 'cclearn fit'."
        )
    check_folder(out_path)
    fitted_states = getattr(model, "feature_names_in_", None)
    fitted_actions = getattr(model, "action_names_", None)
    if states is None:
        if fitted_states is None:
            raise CliError(
                f"{str(model_path)!r} was fitted without column names; give the state "
                "columns with --states COLS."
            )
        states = [str(name) for name in fitted_states]
    has_null_space = hasattr(model, "predict_null_space")
    if actions is not None and not has_null_space:
        raise CliError(
            f"--actions needs a model with a null-space component; {str(model_path)!r} "
            f"holds a {type(model).__name__}."
        )
    if actions is None and has_null_space and fitted_actions is not None:
        candidates = [str(name) for name in fitted_actions]
        actions = candidates if _has_columns(data, candidates, delimiter) else None
    keep = keep or []
    groups = [states] + ([actions] if actions else []) + ([keep] if keep else [])
    matrices = read_columns(data, *groups, delimiter=delimiter)
    X = matrices[0]
    if X.shape[1] != model.n_features_in_:
        raise CliError(
            f"the model was fitted on {model.n_features_in_} state column(s); --states gives "
            f"{X.shape[1]}."
        )
    kept = matrices[-1] if keep else np.zeros((X.shape[0], 0))
    if keep and kept.shape[1] != len(keep):
        raise CliError(f"--keep names {len(keep)} column(s) but selects {kept.shape[1]}.")
    states_in = named(X, states)  # a model with names checks them and orders the columns
    projection = model.predict_projection(states_in)
    n_action = projection.shape[1]
    labels = (
        [str(name) for name in fitted_actions]
        if fitted_actions is not None
        else [str(i) for i in range(n_action)]
    )
    outputs: dict[str, NDArray] = {}
    if has_null_space:
        if actions:
            U = named(matrices[1], actions)
            outputs["u_ts"], outputs["u_ns"] = model.decompose(states_in, U)
        else:
            outputs["u_ns"] = model.predict_null_space(states_in)
    outputs["N"] = projection

    if out_path.suffix.lower() == ".npz":
        clash = sorted(set(keep) & set(_NPZ_ARRAYS))
        if clash:
            raise CliError(f"--keep column(s) {clash} clash with the output arrays {_NPZ_ARRAYS}.")
        arrays = {name: kept[:, i] for i, name in enumerate(keep)}
        arrays.update({key: outputs[key] for key in ("u_ns", "u_ts", "N") if key in outputs})
        arrays["action_names"] = np.array(labels, dtype=str)
        arrays["state_names"] = np.array(states, dtype=str)
        _write_npz(out_path, arrays)
        shapes = ", ".join(f"{key} {arrays[key].shape}" for key in outputs)
        click.echo(f"wrote {X.shape[0]} rows ({shapes}) to {out_path}")
        return

    names = list(keep)
    blocks = [kept]
    for key in ("u_ns", "u_ts"):
        if key in outputs:
            names += [f"{key}_{a}" for a in labels]
            blocks.append(outputs[key])
    names += [f"N_{a}_{b}" for a in labels for b in labels]
    blocks.append(projection.reshape(X.shape[0], -1))
    awkward = [name for name in names if any(c in name for c in ',"\r\n')]
    if awkward:  # the header row is written unquoted
        raise CliError(
            f"the output column name(s) {awkward} cannot be written to a CSV header; "
            "write NPZ instead (--out FILE.npz)."
        )
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise CliError(f"the output would repeat the column name(s) {repeated}; rename --keep.")
    values = np.hstack(blocks)
    write_columns(out_path, names, values)
    click.echo(f"wrote {values.shape[0]} rows x {values.shape[1]} columns to {out_path}")
