"""Input checks and random-state resolution shared by the simulated systems."""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["_rng", "check_matrix_rows", "check_positive_int", "check_positive_real"]


def _rng(random_state: None | int | np.random.Generator) -> np.random.Generator:
    """Resolve ``random_state`` into a :class:`numpy.random.Generator`.

    Parameters
    ----------
    random_state : None, int or numpy.random.Generator
        ``None`` gives fresh OS entropy, an int seeds a new generator, and a
        generator is returned unchanged (so a caller can thread one generator
        through several calls).

    Returns
    -------
    rng : numpy.random.Generator
    """
    if isinstance(random_state, np.random.Generator):
        return random_state
    if random_state is None or isinstance(random_state, Integral):
        return np.random.default_rng(random_state)
    raise ValueError(
        "random_state must be None, an int or a numpy.random.Generator, "
        f"got {type(random_state).__name__}."
    )


def check_positive_int(value: object, name: str) -> int:
    """Return ``value`` as an int, raising ``ValueError`` unless it is an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}.")
    return int(value)


def check_positive_real(value: object, name: str) -> float:
    """Return ``value`` as a float, raising ``ValueError`` unless it is finite and > 0."""
    if isinstance(value, bool) or not isinstance(value, Real) or not np.isfinite(value):
        raise ValueError(f"{name} must be a finite positive number, got {value!r}.")
    if value <= 0:
        raise ValueError(f"{name} must be > 0, got {value!r}.")
    return float(value)


def check_matrix_rows(values: ArrayLike, n_columns: int, name: str) -> tuple[NDArray, bool]:
    """Return a float64 copy of ``values`` as rows of length ``n_columns``.

    Parameters
    ----------
    values : array-like of shape (n_samples, n_columns) or (n_columns,)
        A single row is accepted and promoted to shape (1, n_columns).
    n_columns : int
        Required length of every row.
    name : str
        Name used in error messages.

    Returns
    -------
    rows : ndarray of shape (n_samples, n_columns)
        A new float64 array (the caller's array is never modified).
    was_single : bool
        True if ``values`` was one row of shape (n_columns,).
    """
    rows = np.array(values, dtype=np.float64, copy=True)
    was_single = rows.ndim == 1
    if was_single:
        rows = rows[np.newaxis, :]
    if rows.ndim != 2 or rows.shape[1] != n_columns:
        raise ValueError(
            f"{name} must have shape (n_samples, {n_columns}) or ({n_columns},), "
            f"got shape {np.shape(values)}."
        )
    if not np.all(np.isfinite(rows)):
        raise ValueError(f"{name} must contain only finite values (found NaN or inf).")
    return rows, was_single
