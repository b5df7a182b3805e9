"""Reading named columns from CSV and NPZ data files, and writing them back.

Used by the command line; every problem with a file is raised as a :class:`ValueError`
whose message names the file and, for CSV, the line at fault.

* CSV: a header row of column names, then one sample per row, comma-separated.
* NPZ: arrays named by the requested columns. One name selects a 2-D array (or a 1-D
  array as one column); several names select 1-D arrays of equal length, stacked as
  columns.
"""

from __future__ import annotations

import csv
import os
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._atomic import atomic_output

__all__ = ["parse_columns", "read_columns", "write_columns"]


def parse_columns(text: str, option: str) -> list[str]:
    """Split a comma-separated list of column names, refusing empty or repeated names."""
    names = [name.strip() for name in text.split(",")]
    if not names or any(not name for name in names):
        raise ValueError(f"{option} must be a comma-separated list of column names; got {text!r}.")
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise ValueError(f"{option} names column(s) {', '.join(repeated)} more than once.")
    return names


def _is_npz(path: Path) -> bool:
    return path.suffix.lower() == ".npz"


def read_columns(
    path: str | os.PathLike, *groups: Sequence[str], min_rows: int = 1
) -> list[NDArray[np.float64]]:
    """Read groups of named columns of a CSV or NPZ file as float64 matrices.

    A CSV file is read once, however many groups are asked for.

    Parameters
    ----------
    path : str or path-like
        A ``.npz`` archive, or else a CSV file with a header row.
    *groups : sequence of str
        Each a list of column (CSV) or array (NPZ) names, e.g. the states and the actions.
    min_rows : int, default=1
        Fewest data rows accepted.

    Returns
    -------
    list of ndarray of shape (n_samples, n_columns)
        One matrix per group. For NPZ with a single 2-D array, n_columns is its width.

    Raises
    ------
    ValueError
        If the file is missing or unreadable, a column is unknown, a cell is not a
        number, the groups differ in length, or there are fewer than ``min_rows`` rows.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no such data file: {str(path)!r}.")
    if _is_npz(path):
        matrices = [_read_npz(path, names) for names in groups]
    else:
        names = [name for group in groups for name in group]
        table = _read_csv(path, names)
        bounds = np.cumsum([0] + [len(group) for group in groups])
        matrices = [table[:, a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    counts = {matrix.shape[0] for matrix in matrices}
    if len(counts) > 1:
        raise ValueError(
            f"the arrays named in {str(path)!r} differ in length ({sorted(counts)} rows); "
            "every column must have one entry per sample."
        )
    n_rows = matrices[0].shape[0] if matrices else 0
    if n_rows < min_rows:
        raise ValueError(
            f"{str(path)!r} has {n_rows} data row(s); at least {min_rows} are needed."
        )
    return matrices


def _read_csv(path: Path, columns: Sequence[str]) -> NDArray[np.float64]:
    try:
        with open(path, newline="", encoding="utf-8-sig") as stream:
            reader = csv.reader(stream)
            header = next(reader, None)
            if header is None:
                raise ValueError(f"{str(path)!r} is empty; expected a header row of column names.")
            header = [name.strip() for name in header]
            missing = [name for name in dict.fromkeys(columns) if name not in header]
            if missing:
                raise ValueError(
                    f"{str(path)!r} has no column(s) {', '.join(map(repr, missing))}; "
                    f"its columns are {', '.join(header)}."
                )
            indices = [header.index(name) for name in columns]
            rows = []
            for fields in reader:
                if not fields or all(not field.strip() for field in fields):
                    continue  # blank lines carry no sample
                if len(fields) != len(header):
                    raise ValueError(
                        f"{str(path)!r}, line {reader.line_num}: {len(fields)} field(s), but the "
                        f"header has {len(header)}."
                    )
                row = []
                for name, index in zip(columns, indices, strict=True):
                    try:
                        row.append(float(fields[index]))
                    except ValueError:
                        raise ValueError(
                            f"{str(path)!r}, line {reader.line_num}, column {name!r}: "
                            f"{fields[index]!r} is not a number."
                        ) from None
                rows.append(row)
    except UnicodeDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not a UTF-8 text (CSV) file: {exc}") from None
    except csv.Error as exc:
        raise ValueError(f"{str(path)!r} is not valid CSV: {exc}") from None
    return np.array(rows, dtype=np.float64).reshape(len(rows), len(columns))


def _read_npz(path: Path, columns: Sequence[str]) -> NDArray[np.float64]:
    try:
        with np.load(path, allow_pickle=False) as archive:
            missing = [name for name in columns if name not in archive.files]
            if missing:
                raise ValueError(
                    f"{str(path)!r} has no array(s) {', '.join(map(repr, missing))}; "
                    f"its arrays are {', '.join(archive.files) or '(none)'}."
                )
            arrays = {name: archive[name] for name in columns}
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise ValueError(f"{str(path)!r} is not a readable .npz archive: {exc}") from None
    for name, array in arrays.items():
        if not (np.issubdtype(array.dtype, np.number) or array.dtype == np.bool_):
            raise ValueError(
                f"array {name!r} in {str(path)!r} is not numeric (dtype {array.dtype})."
            )
    if len(columns) == 1:
        array = arrays[columns[0]]
        if array.ndim == 1:
            array = array[:, None]
        if array.ndim != 2:
            raise ValueError(
                f"array {columns[0]!r} in {str(path)!r} must be 1-D or 2-D (rows are samples); "
                f"got shape {array.shape}."
            )
        return array.astype(np.float64)
    shapes = {name: array.shape for name, array in arrays.items()}
    if any(len(shape) != 1 for shape in shapes.values()) or len(set(shapes.values())) != 1:
        listed = ", ".join(f"{name} {shape}" for name, shape in shapes.items())
        raise ValueError(
            f"several arrays named together must be 1-D of equal length; in {str(path)!r} "
            f"they have shapes {listed}. Name a single 2-D array instead."
        )
    return np.column_stack([arrays[name] for name in columns]).astype(np.float64)


def write_columns(path: str | os.PathLike, names: Sequence[str], values: ArrayLike) -> None:
    """Write a matrix as named columns, atomically: NPZ (one 1-D array per column) if
    ``path`` ends in ``.npz``, CSV with a header row otherwise.

    Parameters
    ----------
    path : str or path-like
    names : sequence of str
        One name per column.
    values : array-like of shape (n_samples, len(names))
    """
    path = Path(path)
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] != len(names):
        raise ValueError(
            f"expected values of shape (n_samples, {len(names)}); got shape {values.shape}."
        )
    if _is_npz(path):
        with atomic_output(path, "wb") as stream:
            np.savez(stream, **{name: values[:, i] for i, name in enumerate(names)})
    else:
        with atomic_output(path, "w") as stream:
            # 17 significant digits round-trip a float64 exactly
            np.savetxt(
                stream, values, fmt="%.17g", delimiter=",", header=",".join(names), comments=""
            )
