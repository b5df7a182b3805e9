"""Reading named columns from CSV and NPZ data files, and writing them back.

Used by the command line; every problem with a file is raised as a :class:`ValueError`
whose message names the file and, for CSV, the place at fault as ``FILE:LINE`` or
``FILE:LINE:COLUMN`` (lines from 1, counting the header, blank and comment lines).

* CSV: a header row of column names, then one sample per row, read in one streaming pass.
  The delimiter, one of ``,`` ``;`` and tab, is the one the header line contains (or given
  by the caller); lines starting with ``#`` (after optional whitespace) are comments and
  skipped. A repeated header name means its first occurrence; ``name.k`` addresses the
  occurrence after the first k and ``#k`` the k-th column (from 1).
* NPZ: arrays named by the requested columns. One name selects a 2-D array (or a 1-D
  array as one column); several names select 1-D arrays of equal length, stacked as
  columns.
"""

from __future__ import annotations

import contextlib
import contextvars
import csv
import itertools
import os
import re
import zipfile
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._atomic import atomic_output

__all__ = [
    "DELIMITERS",
    "delimiter_default",
    "parse_columns",
    "parse_delimiter",
    "read_columns",
    "read_csv_table",
    "read_header",
    "resolve_columns",
    "write_columns",
]

#: The delimiters a CSV file may use, by the name they are reported under.
DELIMITERS = {",": "comma", ";": "semicolon", "\t": "tab"}

# the delimiter of the CSV files read in the current context (None: detect from the header)
_DELIMITER: contextvars.ContextVar[str | None] = contextvars.ContextVar(
    "cclearn_csv_delimiter", default=None
)


def parse_columns(text: str, option: str) -> list[str]:
    """Split a comma-separated list of column names, refusing empty or repeated names."""
    names = [name.strip() for name in text.split(",")]
    if not names or any(not name for name in names):
        raise ValueError(f"{option} must be a comma-separated list of column names; got {text!r}.")
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise ValueError(f"{option} names column(s) {', '.join(repeated)} more than once.")
    return names


def parse_delimiter(text: str, option: str = "--delimiter") -> str:
    """The delimiter ``text`` names: ``,`` ``;`` or a tab (given as ``tab``, ``\\t`` or itself)."""
    delimiter = "\t" if text in ("tab", "\\t") else text
    if delimiter not in DELIMITERS:
        raise ValueError(f"{option} must be ',', ';' or 'tab'; got {text!r}.")
    return delimiter


@contextlib.contextmanager
def delimiter_default(delimiter: str | None) -> Iterator[None]:
    """Within the block, CSV files read without an explicit delimiter use ``delimiter``.

    For callers that reach :func:`read_csv_table` through code that does not pass a
    delimiter on (``cclearn fit-recording --delimiter`` through the recordings loader);
    ``None`` keeps the detection from the header line.
    """
    if delimiter is not None:
        delimiter = parse_delimiter(delimiter, "delimiter")
    token = _DELIMITER.set(delimiter)
    try:
        yield
    finally:
        _DELIMITER.reset(token)


def _is_npz(path: Path) -> bool:
    return path.suffix.lower() == ".npz"


def read_columns(
    path: str | os.PathLike,
    *groups: Sequence[str],
    min_rows: int = 1,
    delimiter: str | None = None,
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
    delimiter : {",", ";", "\\t"} or None, default=None
        Of a CSV file; ``None``: the one its header line contains.

    Returns
    -------
    list of ndarray of shape (n_samples, n_columns)
        One matrix per group. For NPZ with a single 2-D array, n_columns is its width.

    Raises
    ------
    ValueError
        If the file is missing or unreadable, a column is unknown, a CSV cell is empty
        or not a finite number (named as ``FILE:LINE:COLUMN``), the groups differ in
        length, or there are fewer than ``min_rows`` rows.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no such data file: {str(path)!r}.")
    if _is_npz(path):
        matrices = [_read_npz(path, names) for names in groups]
    else:
        names = [name for group in groups for name in group]
        table = read_csv_table(path, names, delimiter=delimiter)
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


def resolve_columns(header: Sequence[str], names: Sequence[str], path: Path) -> list[int]:
    """Positions in ``header`` of the requested column names.

    A name means its first occurrence in the header. A header may repeat names (a sensor
    log with position ``x,y,z`` then quaternion ``x,y,z,w``); a later occurrence is
    addressed as ``name.k``, the occurrence after the first k (``x.1`` is the second
    ``x``), or by position as ``#k``, the k-th column counting from 1. A header name that
    literally reads ``x.1`` or ``#5`` takes precedence over these forms.
    """
    first: dict[str, int] = {}
    occurrences: dict[str, list[int]] = {}
    for index, name in enumerate(header):
        first.setdefault(name, index)
        occurrences.setdefault(name, []).append(index)
    indices, missing = [], []
    for name in names:
        if name in first:
            indices.append(first[name])
            continue
        base, dot, suffix = name.rpartition(".")
        if dot and base in occurrences and suffix.isdigit() and int(suffix) >= 1:
            if int(suffix) < len(occurrences[base]):
                indices.append(occurrences[base][int(suffix)])
                continue
            raise ValueError(
                f"{str(path)!r}: column {name!r} asks for occurrence {int(suffix) + 1} of "
                f"{base!r}, but the header has {len(occurrences[base])}."
            )
        if name.startswith("#") and name[1:].isdigit():
            position = int(name[1:])
            if 1 <= position <= len(header):
                indices.append(position - 1)
                continue
            raise ValueError(
                f"{str(path)!r}: column {name!r} is out of range; the header has "
                f"{len(header)} column(s), numbered #1 to #{len(header)}."
            )
        missing.append(name)
    if missing:
        repeated = [name for name, where in occurrences.items() if len(where) > 1]
        hint = (
            f" (repeated names mean their first occurrence; address a later one as "
            f"{repeated[0]}.1 or by position as #k)"
            if repeated
            else ""
        )
        raise ValueError(
            f"{str(path)!r} has no column(s) {', '.join(map(repr, dict.fromkeys(missing)))}; "
            f"its columns are {', '.join(header)}{hint}."
        )
    return indices


def read_csv_table(
    path: str | os.PathLike,
    columns: Sequence[str],
    *,
    empty_as_nan: bool = False,
    chunk_rows: int = 65536,
    delimiter: str | None = None,
) -> NDArray[np.float64]:
    """Read named columns of a CSV file as a float64 matrix in one streaming pass.

    Rows are parsed with the :mod:`csv` module (quoted fields as it reads them) and
    converted ``chunk_rows`` at a time, so memory holds the result plus one chunk of text,
    never the whole file as Python objects. Blank lines and comment lines (starting with
    ``#`` after optional whitespace) are skipped, before the header too. Columns are
    named as described in :func:`resolve_columns`.

    Parameters
    ----------
    path : str or path-like
    columns : sequence of str
    empty_as_nan : bool, default=False
        Read an empty cell as NaN and accept NaN and infinite cells (missing readings,
        dropped by the caller) instead of refusing them.
    chunk_rows : int, default=65536
    delimiter : {",", ";", "\\t"} or None, default=None
        ``None``: the one set by :func:`delimiter_default`, else the one of the three the
        header line contains (``,`` for a header of one column).

    Returns
    -------
    ndarray of shape (n_rows, len(columns))

    Raises
    ------
    ValueError
        Naming the file and the place at fault, ``FILE:LINE`` for a row with a different
        number of fields than the header or a header line with several delimiters,
        ``FILE:LINE:COLUMN`` (and the column's name) for a cell that is empty or not a
        finite number.
    """
    path = Path(path)
    chunks: list[NDArray[np.float64]] = []
    try:
        with open(path, newline="", encoding="utf-8-sig") as stream:
            lines = _Lines(stream)
            reader, header, delimiter = _open_table(path, lines, delimiter)
            try:
                indices = resolve_columns(header, columns, path)
            except ValueError:
                if not all(_is_number(name) for name in header):
                    raise
                raise ValueError(
                    f"{path}:{lines.number}: the header line holds numbers, not the column "
                    f"names {', '.join(map(repr, columns))}; a header line starting with # "
                    "(as numpy.savetxt writes by default) is a comment: write it without the #."
                ) from None
            width = len(header)
            where = _Where(path, header, indices)
            cells: list[list[str]] = []
            for fields in reader:
                if not fields or all(not field.strip() for field in fields):
                    continue  # blank lines carry no sample
                if len(fields) != width:
                    raise ValueError(
                        f"{path}:{lines.number}: {len(fields)} field(s), but the header has "
                        f"{width}{_delimiter_hint(fields, delimiter)}."
                    )
                cells.append([fields[i] for i in indices])
                where.lines.append(lines.number)
                if len(cells) >= chunk_rows:
                    chunks.append(_convert(cells, where, empty_as_nan))
                    cells, where.lines = [], []
            if cells:
                chunks.append(_convert(cells, where, empty_as_nan))
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a UTF-8 text (CSV) file: {exc}") from None
    except csv.Error as exc:
        raise ValueError(f"{path}:{lines.number}: not valid CSV: {exc}") from None
    if not chunks:
        return np.zeros((0, len(columns)))
    return chunks[0] if len(chunks) == 1 else np.concatenate(chunks)


def read_header(path: str | os.PathLike, delimiter: str | None = None) -> list[str]:
    """The column names of a CSV file (its header row, found as :func:`read_csv_table`
    finds it) or the array names of an NPZ archive, without reading the data.

    Raises
    ------
    ValueError
        If the file is missing, empty or not UTF-8 text or valid CSV.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no such data file: {str(path)!r}.")
    if _is_npz(path):
        with np.load(path, allow_pickle=False) as archive:
            return list(archive.files)
    try:
        with open(path, newline="", encoding="utf-8-sig") as stream:
            lines = _Lines(stream)
            return _open_table(path, lines, delimiter)[1]
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a UTF-8 text (CSV) file: {exc}") from None
    except csv.Error as exc:
        raise ValueError(f"{path}: not valid CSV: {exc}") from None


def _open_table(path: Path, lines, delimiter: str | None):
    """A csv reader past the header of an open file, the header and the delimiter used
    (given, set by :func:`delimiter_default`, or detected from the header line)."""
    if delimiter is None:
        delimiter = _DELIMITER.get()
    text = iter(lines)
    first = next((line for line in text if line.strip()), None)
    if first is None:
        raise ValueError(
            f"{path}: empty (no header row: only blank or comment lines, if any); "
            "expected a header row of column names."
        )
    if delimiter is None:
        delimiter = _detect_delimiter(first, f"{path}:{lines.number}")
    reader = csv.reader(itertools.chain([first], text), delimiter=delimiter)
    header = [name.strip() for name in next(reader)]
    return reader, header, delimiter


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


class _Lines:
    """The lines of a text stream without its comment lines; ``number`` counts every line
    read so far, so that it is the file line on which the last row handed out ends."""

    def __init__(self, stream) -> None:
        self.stream = stream
        self.number = 0

    def __iter__(self) -> Iterator[str]:
        for line in self.stream:
            self.number += 1
            if not line.lstrip().startswith("#"):
                yield line


def _detect_delimiter(line: str, where: str) -> str:
    """The one of ``,`` ``;`` and tab that the header ``line`` contains outside quotes."""
    unquoted = re.sub(r'"[^"]*"?', "", line)
    found = [delimiter for delimiter in DELIMITERS if delimiter in unquoted]
    if len(found) > 1:
        names = " and ".join(DELIMITERS[delimiter] for delimiter in found)
        raise ValueError(
            f"{where}: the header line has both {names} between its names; say which "
            "delimiter the file uses with --delimiter."
        )
    return found[0] if found else ","


def _delimiter_hint(fields: list[str], delimiter: str) -> str:
    """A hint when a row of the wrong width holds another delimiter than the header."""
    others = [d for d in DELIMITERS if d != delimiter and any(d in field for field in fields)]
    if not others:
        return ""
    return (
        f" (the header is split at the {DELIMITERS[delimiter]}s; this row also has "
        f"{DELIMITERS[others[0]]}s: give the delimiter with --delimiter)"
    )


class _Where:
    """What a message about a cell needs: the file, the header, the requested columns'
    positions in it and the file line of each row of the current chunk."""

    def __init__(self, path: Path, header: list[str], indices: list[int]) -> None:
        self.path = path
        self.header = header
        self.indices = indices
        self.lines: list[int] = []

    def cell(self, row: int, column: int) -> str:
        position = self.indices[column] + 1
        name = self.header[self.indices[column]]
        return f"{self.path}:{self.lines[row]}:{position}: column {name!r} (column {position})"


def _convert(cells: list[list[str]], where: _Where, empty_as_nan: bool) -> NDArray[np.float64]:
    """Convert one chunk of cells; on failure, find the first bad cell for the message."""
    try:
        values = np.array(cells, dtype=np.float64).reshape(len(cells), len(where.indices))
    except ValueError:
        values = _convert_cell_by_cell(cells, where, empty_as_nan)
    if not empty_as_nan:
        bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
        if bad.size:
            row = int(bad[0])
            column = int(np.flatnonzero(~np.isfinite(values[row]))[0])
            raise ValueError(
                f"{where.cell(row, column)}: {cells[row][column].strip()!r} is not a finite "
                "number; remove or fill in this sample."
            )
    return values


def _convert_cell_by_cell(
    cells: list[list[str]], where: _Where, empty_as_nan: bool
) -> NDArray[np.float64]:
    """The chunk converted one cell at a time (some cell is not a number: say which)."""
    out = np.empty((len(cells), len(where.indices)))
    for r, row in enumerate(cells):
        for c, cell in enumerate(row):
            if not cell.strip():
                if empty_as_nan:
                    out[r, c] = np.nan
                    continue
                raise ValueError(f"{where.cell(r, c)}: the cell is empty; expected a number.")
            try:
                out[r, c] = float(cell)
            except ValueError:
                raise ValueError(f"{where.cell(r, c)}: {cell!r} is not a number.") from None
    return out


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
