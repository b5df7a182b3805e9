"""One family of input validators used by every public entry point.

Each ``check_*`` function returns a new float64 array (the caller's array is never
modified or aliased) or a plain Python number, and raises :class:`ValueError` saying what
was expected, what came, and what to do about it. Counts are integers: ``2.5`` restarts or
basis functions are an error, never truncated (``True``/``False`` are not counts either).

``random_state`` follows one rule everywhere (estimators, simulated systems, experiments):
None, an int, a ``numpy.random.RandomState`` or a ``numpy.random.Generator``; anything else
is a ``ValueError``. See :func:`make_rng`.
"""

from __future__ import annotations

from numbers import Integral, Real
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "check_matrix",
    "check_same_rows",
    "check_stack",
    "check_choice",
    "check_positive_int",
    "check_nonnegative_int",
    "check_nonnegative_float",
    "check_positive_real",
    "check_n_jobs",
    "check_matrix_rows",
    "check_actions",
    "check_random_state_value",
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


def _is_count(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, Integral)


def check_positive_int(value: Any, name: str, *, allow_none: bool = False) -> int | None:
    """Check that ``value`` is an integer >= 1 (or None when allowed); return it as int."""
    if value is None and allow_none:
        return None
    if not _is_count(value) or value < 1:
        raise ValueError(f"{name} must be a positive integer; got {value!r}.")
    return int(value)


def check_nonnegative_int(value: Any, name: str) -> int:
    """Check that ``value`` is an integer >= 0; return it as int."""
    if not _is_count(value) or value < 0:
        raise ValueError(f"{name} must be a non-negative integer; got {value!r}.")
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


def check_positive_real(value: Any, name: str) -> float:
    """Check that ``value`` is a finite real number > 0; return it as float."""
    if isinstance(value, bool) or not isinstance(value, Real) or not np.isfinite(value):
        raise ValueError(f"{name} must be a finite positive number; got {value!r}.")
    if value <= 0:
        raise ValueError(f"{name} must be > 0; got {value!r}.")
    return float(value)


def check_n_jobs(value: Any, name: str = "n_jobs") -> int | None:
    """Check a thread count as scikit-learn counts them: None, or a non-zero integer (−1
    every CPU, −2 all but one, ...; see :func:`cclearn._threads.thread_count`); return it
    (an int, or None)."""
    if value is None:
        return None
    if not _is_count(value) or value == 0:
        raise ValueError(
            f"{name} must be None or a non-zero integer (-1 for every CPU); got {value!r}."
        )
    return int(value)


def check_matrix_rows(
    values: ArrayLike, n_columns: int, name: str
) -> tuple[NDArray[np.float64], bool]:
    """Return a float64 copy of ``values`` as finite rows of length ``n_columns``.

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
    rows = _as_float_array(values, name)
    was_single = rows.ndim == 1
    if was_single:
        rows = rows[np.newaxis, :]
    if rows.ndim != 2 or rows.shape[1] != n_columns:
        raise ValueError(
            f"{name} must have shape (n_samples, {n_columns}) or ({n_columns},); "
            f"got shape {np.shape(values)}."
        )
    if not np.all(np.isfinite(rows)):
        raise ValueError(f"{name} must contain only finite values (found NaN or inf).")
    return rows, was_single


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


def check_random_state_value(random_state: Any, name: str = "random_state") -> None:
    """Raise ``ValueError`` unless ``random_state`` is None, an int (not a bool), a
    ``numpy.random.RandomState`` or a ``numpy.random.Generator``."""
    if random_state is None or _is_count(random_state):
        return
    if isinstance(random_state, (np.random.RandomState, np.random.Generator)):
        return
    raise ValueError(
        f"{name} must be None, an int, a numpy.random.RandomState or a "
        f"numpy.random.Generator; got {type(random_state).__name__} {random_state!r}."
    )


def make_rng(random_state: Any, *, stream: str = "estimator") -> np.random.Generator:
    """Turn ``random_state`` into a NumPy Generator (the one rule of the package).

    Parameters
    ----------
    random_state : None, int, numpy.random.RandomState or numpy.random.Generator
        A Generator is used as is (so one generator can be threaded through several
        calls); None gives fresh OS entropy; anything else is a ``ValueError``.
    stream : {"estimator", "data"}, default="estimator"
        How an int or a RandomState becomes a Generator. ``"estimator"`` (the fits):
        through :func:`sklearn.utils.check_random_state`, whose first 31-bit draw seeds
        ``numpy.random.default_rng``, as scikit-learn estimators seed theirs.
        ``"data"`` (the simulated systems): an int seeds ``default_rng`` directly (a
        RandomState gives its first draw). Both mappings are kept so that every published
        result reproduces to the digit.

    Returns
    -------
    numpy.random.Generator
    """
    check_random_state_value(random_state)
    if isinstance(random_state, np.random.Generator):
        return random_state
    if stream == "data":
        if isinstance(random_state, np.random.RandomState):
            random_state = int(random_state.randint(np.iinfo(np.int32).max))
        return np.random.default_rng(None if random_state is None else int(random_state))
    if stream != "estimator":
        raise ValueError(f"stream must be 'estimator' or 'data'; got {stream!r}.")
    from sklearn.utils import check_random_state

    seed = check_random_state(random_state).randint(np.iinfo(np.int32).max)
    return np.random.default_rng(seed)
