"""Reading a position recording: CSV columns, time in seconds, trajectories by id.

Steps 1 and 2 of :func:`~cclearn.recordings.load_recording`: the time, position (and
optional trajectory-id) columns are read in one streaming pass; a row with a missing
(empty) or NaN cell in these columns is dropped ("nan"); the time is converted to seconds
(:func:`to_seconds`); rows with equal id form one trajectory, in file order.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._tabular import read_csv_table
from .._validation import check_choice

__all__ = ["TIME_UNITS", "column_names", "read_trajectories", "to_seconds"]

#: Seconds per unit of the time column.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}


def to_seconds(values: ArrayLike, time_unit: str = "auto") -> tuple[NDArray[np.float64], str]:
    """Convert a time column to seconds since its first finite value.

    Parameters
    ----------
    values : array-like of shape (n,)
        Raw timestamps (NaN allowed; they stay NaN).
    time_unit : {"auto", "s", "ms", "us", "ns"}, default="auto"
        ``"auto"`` tells nanoseconds (e.g. ROS time) from seconds: the column is in
        nanoseconds if its median positive spacing exceeds 1000 (one sample per 17
        minutes, were it seconds) or its magnitude exceeds 1e12 (after the year 33000,
        were it seconds); otherwise in seconds. Milliseconds and microseconds are never
        guessed: give them explicitly.

    Returns
    -------
    seconds : ndarray of shape (n,)
    unit : str
        The unit used.
    """
    check_choice(time_unit, "time_unit", ("auto", *TIME_UNITS))
    raw = np.array(values, dtype=np.float64).ravel()
    finite = raw[np.isfinite(raw)]
    if finite.size == 0:
        return raw, ("s" if time_unit == "auto" else time_unit)
    unit = time_unit
    if unit == "auto":
        steps = np.diff(finite)
        steps = steps[steps > 0]
        spacing = float(np.median(steps)) if steps.size else 0.0
        unit = "ns" if spacing > 1e3 or float(np.max(np.abs(finite))) > 1e12 else "s"
    # subtract the origin before scaling: large epochs keep their spacing exactly
    return (raw - finite[0]) * TIME_UNITS[unit], unit


def column_names(value, name: str) -> list[str]:
    """Column names from a sequence or a comma-separated string; ``name`` is the argument's."""
    if isinstance(value, str):
        value = value.split(",")
    try:
        names = [str(v).strip() for v in value]
    except TypeError:
        raise ValueError(f"{name} must be a sequence of column names; got {value!r}.") from None
    if not names or any(not n for n in names):
        raise ValueError(f"{name} must name at least one column; got {value!r}.")
    return names


def read_trajectories(
    path: Path,
    time: str,
    positions: list[str],
    trajectory: str | None,
    time_unit: str,
    counts: dict[str, int],
) -> tuple[str, list[tuple[str, NDArray[np.float64], NDArray[np.float64]]]]:
    """The trajectories of one CSV file, time in seconds, rows with a missing value dropped.

    Parameters
    ----------
    path : Path
    time : str
        Time column.
    positions : list of d str
        Position columns.
    trajectory : str or None
        Column of trajectory ids; ``None``: the file is one trajectory.
    time_unit : {"auto", "s", "ms", "us", "ns"}
        See :func:`to_seconds`.
    counts : dict of str to int
        ``"n_rows"`` and ``"nan"`` are increased by the rows read and dropped.

    Returns
    -------
    unit : str
        The time unit used.
    trajectories : list of (str, ndarray of shape (n,), ndarray of shape (n, d))
        Per trajectory in order of first appearance: its tag ``"file[:id]"``, its times in
        seconds since the file's first sample, and its positions.
    """
    if not path.is_file():
        raise ValueError(f"no such data file: {str(path)!r}.")
    columns = [time, *positions] + ([trajectory] if trajectory else [])
    table = read_csv_table(path, columns, empty_as_nan=True)
    counts["n_rows"] += table.shape[0]
    seconds, unit = to_seconds(table[:, 0], time_unit)
    P_all = table[:, 1 : 1 + len(positions)]
    ids = table[:, -1] if trajectory else np.zeros(table.shape[0])
    valid = np.isfinite(seconds) & np.isfinite(P_all).all(axis=1) & np.isfinite(ids)
    counts["nan"] += int((~valid).sum())
    seconds, P_all, ids = seconds[valid], P_all[valid], ids[valid]
    labels, first = np.unique(ids, return_index=True)
    trajectories = []
    for label in labels[np.argsort(first)]:
        rows = ids == label
        tag = f"{path.name}:{label:g}" if trajectory else path.name
        trajectories.append((tag, seconds[rows], P_all[rows]))
    return unit, trajectories
