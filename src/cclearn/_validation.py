"""One family of input validators used by every public entry point.

Each ``check_*`` function returns a new float64 array (the caller's array is never
modified or aliased) and raises :class:`ValueError` saying what was expected, what came,
and what to do about it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "check_matrix",
    "check_same_rows",
    "check_stack",
    "check_choice",
    "check_positive_int",
    "check_nonnegative_float",
    "check_actions",
    "make_rng",
]


def _as_float_array(array: Any, name: str) -> NDArray[np.float64]:
    if hasattr(array, "toarray") or hasattr(array, "tocsr"):
        raise ValueError(
            f"{name}: sparse input is not supported; pass a dense array (e.g. X.toarray())."
        )
    if np.iscomplexobj(array):
        raise ValueError(f"{name} must be real-valued; got complex data.")
    try:
        return np.array(array, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{name} must be a numeric array; got {type(array).__name__}: {exc}"
        ) from None


def check_matrix(
    array: ArrayLike,
    name: str,
    *,
    n_columns: int | None = None,
    min_rows: int = 1,
) -> NDArray[np.float64]:
    """Return ``array`` as a new finite float64 matrix of shape (n_rows, n_columns).

    Parameters
    ----------
    array : array-like of shape (n_rows, n_columns)
        Rows are samples.
    name : str
        The argument's name, quoted in error messages.
    n_columns : int, optional
        Required number of columns.
    min_rows : int, default=1
        Minimum number of rows.

    Returns
    -------
    ndarray of shape (n_rows, n_columns)
        A float64 copy.

    Raises
    ------
    ValueError
        If the array is not numeric, not two-dimensional, has the wrong number of columns,
        too few rows, or contains NaN or infinity.
    """
    out = _as_float_array(array, name)
    if out.ndim != 2:
        raise ValueError(
            f"{name} must be a 2-D array of shape (n_samples, n_features) with rows as samples; "
            f"got an array with {out.ndim} dimension(s), shape {out.shape}. "
            "Reshape a single feature with x.reshape(-1, 1) "
            "or a single sample with x.reshape(1, -1)."
        )
    if n_columns is not None and out.shape[1] != n_columns:
        raise ValueError(f"{name} must have {n_columns} column(s); got shape {out.shape}.")
    if out.shape[0] < min_rows:
        raise ValueError(f"{name} must have at least {min_rows} row(s); got {out.shape[0]}.")
    if out.shape[1] < 1:
        raise ValueError(f"{name} must have at least one column; got shape {out.shape}.")
    bad = ~np.isfinite(out)
    if bad.any():
        rows = np.unique(np.nonzero(bad)[0])
        shown = ", ".join(str(r) for r in rows[:5]) + (" ..." if rows.size > 5 else "")
        raise ValueError(
            f"{name} contains NaN or infinity in {rows.size} row(s) (first: {shown}); "
            "remove or impute those samples."
        )
    return out


def check_same_rows(**arrays: NDArray[Any]) -> int:
    """Check that every array has the same number of rows and return it.

    Raises
    ------
    ValueError
        Naming each array and its row count when they differ.
    """
    counts = {name: a.shape[0] for name, a in arrays.items()}
    if len(set(counts.values())) > 1:
        listed = ", ".join(f"{name} has {n}" for name, n in counts.items())
        raise ValueError(f"all arrays must have the same number of rows (samples); {listed}.")
    return next(iter(counts.values()))


def check_stack(
    array: ArrayLike,
    name: str,
    shape: tuple[int | None, int | None, int | None],
) -> NDArray[np.float64]:
    """Return a finite float64 copy of a stack of matrices with the given shape.

    Parameters
    ----------
    array : array-like of shape (n_samples, n_rows, n_columns)
    name : str
    shape : tuple of three int or None
        Expected shape; ``None`` leaves that axis free.
    """
    out = _as_float_array(array, name)
    expected = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
    if out.ndim != 3 or any(
        s is not None and s != o for s, o in zip(shape, out.shape, strict=False)
    ):
        raise ValueError(f"{name} must have shape {expected}; got shape {out.shape}.")
    if not np.isfinite(out).all():
        raise ValueError(f"{name} contains NaN or infinity.")
    return out


def check_choice(value: Any, name: str, choices: tuple[str, ...]) -> str:
    """Check that ``value`` is one of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        listed = ", ".join(repr(c) for c in choices)
        raise ValueError(f"{name} must be one of {listed}; got {value!r}.")
    return value


def check_positive_int(value: Any, name: str, *, allow_none: bool = False) -> int | None:
    """Check that ``value`` is an int >= 1 (or None when allowed)."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer; got {value!r}.")
    return int(value)


def check_nonnegative_float(value: Any, name: str) -> float:
    """Check that ``value`` is a finite real number >= 0."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a non-negative number; got {value!r}.") from None
    if not np.isfinite(out) or out < 0:
        raise ValueError(f"{name} must be a non-negative finite number; got {value!r}.")
    return out


def check_actions(
    array: ArrayLike, name: str, *, n_rows: int | None = None
) -> NDArray[np.float64]:
    """Return actions as a float64 matrix with at least two columns and not all zero.

    A constraint on a one-dimensional action leaves nothing to learn, and all-zero
    actions carry no information about either component.
    """
    if array is None:
        raise ValueError(
            f"{name} is required: this estimator requires y to be passed, but the target y "
            "is None."
        )
    out = check_matrix(array, name)
    if out.shape[1] < 2:
        raise ValueError(
            f"{name} must have at least 2 columns (action dimensions) for a constraint to be "
            f"learnable; got shape {out.shape}."
        )
    if n_rows is not None and out.shape[0] != n_rows:
        raise ValueError(f"{name} must have {n_rows} rows, one per state; got {out.shape[0]}.")
    if not np.any(out):
        raise ValueError(f"{name} is zero everywhere; there is nothing to learn from.")
    return out


def make_rng(random_state: Any) -> np.random.Generator:
    """Turn a scikit-learn style ``random_state`` into a NumPy Generator.

    ``None``, an int or a ``numpy.random.RandomState`` are accepted, as by
    :func:`sklearn.utils.check_random_state`; a ``numpy.random.Generator`` is used as is.
    """
    if isinstance(random_state, np.random.Generator):
        return random_state
    from sklearn.utils import check_random_state

    seed = check_random_state(random_state).randint(np.iinfo(np.int32).max)
    return np.random.default_rng(seed)
