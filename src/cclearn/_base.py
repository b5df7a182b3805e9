"""The base class shared by cclearn's estimators."""

from __future__ import annotations

from sklearn.base import BaseEstimator

from ._persistence import PersistenceMixin

__all__ = ["ActionEstimator"]


class ActionEstimator(PersistenceMixin, BaseEstimator):
    """A scikit-learn estimator fitted on states X and (multi-column) actions U.

    Declares to scikit-learn that ``fit`` needs a target and that the target has several
    columns, and adds :meth:`save`.
    """

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.required = True
        tags.target_tags.single_output = False
        tags.target_tags.multi_output = True
        return tags
