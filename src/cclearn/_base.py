"""The base class shared by cclearn's estimators, and the names of their columns.

A model fitted on a table with string column names (a pandas DataFrame, or a
:class:`NamedColumns` from the command line) remembers them, as scikit-learn estimators
do: ``feature_names_in_`` names the state columns of X and ``action_names_`` the columns
of the actions (U, or U_ns in step 2), each an ndarray of str objects. Later, a table X
with the same columns in another order is put into the fitted order; a table with missing,
extra or renamed columns is refused with a ``ValueError`` listing them; a plain array is
taken by position, as is every input of a model fitted without names. Nothing here imports
pandas: a table is anything with a ``columns`` attribute that NumPy can convert.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator

from ._persistence import PersistenceMixin
from ._validation import check_matrix

__all__ = ["ActionEstimator", "NamedColumns", "column_names", "column_order", "named"]

#: The fitted attribute holding the names of each kind of column.
STATE_NAMES = "feature_names_in_"
ACTION_NAMES = "action_names_"


class NamedColumns:
    """A matrix with a name per column: the command line's stand-in for a DataFrame.

    Parameters
    ----------
    values : array-like of shape (n_samples, n_columns)
    columns : sequence of str
        One name per column.
    """

    def __init__(self, values: ArrayLike, columns: Sequence[str]):
        self.values = np.asarray(values)
        self.columns = list(columns)
        if self.values.ndim != 2 or self.values.shape[1] != len(self.columns):
            raise ValueError(
                f"expected values of shape (n_samples, {len(self.columns)}), one column per "
                f"name; got shape {self.values.shape}."
            )

    @property
    def shape(self) -> tuple[int, ...]:
        return self.values.shape

    def __len__(self) -> int:
        return len(self.values)

    def __array__(self, dtype=None, copy=None) -> NDArray:
        return np.array(self.values, dtype=dtype, copy=True)


def named(values: NDArray, columns: Sequence[str]) -> NamedColumns | NDArray:
    """``values`` with ``columns`` as their names, or as they are when the counts differ
    (an NPZ array of several columns selected by one name carries no column names)."""
    if values.ndim == 2 and values.shape[1] == len(columns):
        return NamedColumns(values, columns)
    return values


def column_names(data: Any, name: str) -> NDArray[np.object_] | None:
    """The string column names of a table, or None (an array, or names that are not str).

    Parameters
    ----------
    data : array-like or table
        A table is anything with a ``columns`` attribute (pandas, polars, NamedColumns).
    name : str
        The argument's name, for the error message.

    Returns
    -------
    ndarray of object of shape (n_columns,) or None

    Raises
    ------
    ValueError
        If some column names are strings and others are not, or a name is repeated.
    """
    if isinstance(data, np.ndarray) or not hasattr(data, "columns"):
        return None
    names = list(data.columns)
    strings = [isinstance(column, str) for column in names]
    if not names or not any(strings):
        return None  # e.g. a DataFrame with the default integer column labels
    if not all(strings):
        kinds = sorted({type(column).__name__ for column in names})
        raise ValueError(
            f"{name}'s column names must all be strings to be checked by name; got names of "
            f"types {kinds}. Convert them (df.columns = df.columns.astype(str)) or pass an "
            "array."
        )
    repeated = sorted({column for column in names if names.count(column) > 1})
    if repeated:
        raise ValueError(f"{name} repeats the column name(s) {repeated}; names must be unique.")
    return np.array(names, dtype=object)


def column_order(
    fitted: NDArray[np.object_] | None, given: NDArray[np.object_] | None, name: str
) -> NDArray[np.intp] | None:
    """Positions in ``given`` of the ``fitted`` names, or None when no reordering is due.

    None when either side has no names (the columns are taken by position) or when the
    names already come in the fitted order.

    Raises
    ------
    ValueError
        Listing the fitted names missing from ``given`` and the names it has in excess.
    """
    if fitted is None or given is None:
        return None
    fitted_set, given_set = set(fitted), set(given)
    missing = [column for column in fitted if column not in given_set]
    unexpected = [column for column in given if column not in fitted_set]
    if missing or unexpected:
        parts = []
        if missing:
            parts.append(f"missing {missing}")
        if unexpected:
            parts.append(f"unexpected {unexpected}")
        raise ValueError(
            f"{name}'s columns do not match the ones the model was fitted on: "
            f"{'; '.join(parts)}. Expected the columns {list(fitted)} (in any order)."
        )
    position = {column: i for i, column in enumerate(given)}
    order = np.array([position[column] for column in fitted], dtype=np.intp)
    return None if np.array_equal(order, np.arange(len(order))) else order


class ActionEstimator(PersistenceMixin, BaseEstimator):
    """A scikit-learn estimator fitted on states X and (multi-column) actions U.

    Declares to scikit-learn that ``fit`` needs a target and that the target has several
    columns, adds :meth:`save`, and keeps the names of the columns (module notes).
    """

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.required = True
        tags.target_tags.single_output = False
        tags.target_tags.multi_output = True
        return tags

    def _record_names(self, X: Any, **actions: Any) -> None:
        """Remember the column names of the fit's states and actions (or forget old ones).

        ``actions`` are the fit's action arguments by name (``U=U``, or ``U_ns=U_ns,
        U_ts=U_ts``); the action names come from those that are named tables, which must
        agree with each other.
        """
        names = {STATE_NAMES: column_names(X, "X"), ACTION_NAMES: None}
        for label, table in actions.items():
            given = column_names(table, label)
            if given is None:
                continue
            known = names[ACTION_NAMES]
            if known is not None and not np.array_equal(known, given):
                raise ValueError(
                    f"the action tables name their columns differently: {list(known)} and "
                    f"{list(given)}."
                )
            names[ACTION_NAMES] = given
        for attribute, value in names.items():
            if value is not None:
                setattr(self, attribute, value)
            elif hasattr(self, attribute):
                delattr(self, attribute)  # refitted on data without names

    def _copy_names(self, *steps: ActionEstimator) -> None:
        """Give fitted sub-estimators the names this estimator was fitted with."""
        for step in steps:
            for attribute in (STATE_NAMES, ACTION_NAMES):
                if hasattr(self, attribute):
                    setattr(step, attribute, getattr(self, attribute))
                elif hasattr(step, attribute):
                    delattr(step, attribute)

    def _check_columns(
        self,
        data: Any,
        name: str,
        attribute: str = STATE_NAMES,
        check: Callable[..., NDArray[np.float64]] = check_matrix,
        **kwargs: Any,
    ) -> NDArray[np.float64]:
        """Validate input of a fitted model: ``check(data, name, **kwargs)``, its columns
        put into the fitted order when both the model and ``data`` name them.

        ``attribute`` is ``"feature_names_in_"`` for states and ``"action_names_"`` for
        actions; the default check is :func:`check_matrix` with ``n_columns`` defaulting
        to ``n_features_in_`` for states.
        """
        order = column_order(getattr(self, attribute, None), column_names(data, name), name)
        if check is check_matrix and attribute == STATE_NAMES:
            kwargs.setdefault("n_columns", self.n_features_in_)
        out = check(data, name, **kwargs)
        return out if order is None else out[:, order]
