"""Both steps of the paper's method chained: ũ_ns from (X, U), then Ã, Ñ and S.

Algorithm 1, line 1 is :class:`~cclearn.NullSpaceComponent` (eq. ``learn-uns``); the rest
is :class:`~cclearn.ConstraintModel` fitted on ũ_ns and ũ_ts = u − ũ_ns, or with
``method="closed_form"`` the eigen-decomposition estimator
:class:`~cclearn._closed_form.ClosedFormConstraint` (Armesto et al., 2018).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.utils.validation import check_is_fitted

from ._base import ActionEstimator
from ._constraints import ConstraintModel
from ._null_space import NullSpaceComponent, _candidates
from ._refine import REFINABLE_KINDS, refine_with_null_space
from ._validation import check_actions, check_choice, check_matrix, check_same_rows, make_rng

__all__ = ["METHODS", "ProjectionLearner"]

#: Step-2 estimators: the paper's Levenberg–Marquardt fit or the closed form.
METHODS = ("iterative", "closed_form")


class ProjectionLearner(ActionEstimator):
    """Learn the null-space projection Ñ(x) from states and actions alone.

    Parameters
    ----------
    kind : {"state_dependent", "state_independent", "selection"}, default="state_dependent"
        Constraint model of step 2 (see :class:`ConstraintModel`).
    n_basis : int or sequence of int, default=16
        Radial basis functions of the null-space component (step 1); a sequence is
        searched by held-out cost (see :class:`NullSpaceComponent`).
    constraint_basis : int or None, default=None
        Radial basis functions of a ``"state_dependent"`` constraint; ``None`` uses
        step 1's (chosen) number.
    objective, rank_objective, n_constraints, tol, jacobian
        Passed to :class:`ConstraintModel` (``objective`` and ``rank_objective`` are not
        used by the closed form; ``n_constraints``, ``tol`` and ``jacobian`` are).
    linear_features : bool, default=False
        Append x to the basis of step 1.
    width_scale : float or sequence of float, default=1.0
        Kernel width (both steps) as a multiple of the mean distance between centres; a
        sequence is searched in step 1 and its choice used in step 2 too.
    n_restarts : int, default=5
        Random restarts of step 1 (see :class:`NullSpaceComponent`).
    random_state : int, RandomState instance or None, default=None
        Seeds both steps.
    method : {"iterative", "closed_form"}, default="iterative"
        Step 2: the paper's :class:`ConstraintModel` (Algorithm 1, Levenberg–Marquardt) or
        :class:`~cclearn._closed_form.ClosedFormConstraint` (eigen-decompositions).

    refine : {"auto", True, False}, default="auto"
        After step 2, refine the constraint with the observations themselves
        (:mod:`cclearn._refine`): Ñ u must be a smooth function of x, which holds exactly
        for the true Ñ. Then ũ_ns is re-estimated as the smooth fit of Ñ u. Supported for
        the iterative step 2 (every kind); ``"auto"`` refines there and skips the closed
        form, ``True`` raises for it.

    Attributes
    ----------
    null_space_ : NullSpaceComponent
        Fitted step 1 (after a refinement, its ``weights_`` are the refined ũ_ns).
    refinement_ : dict or None
        ``cost_before`` and ``cost_after`` (the unexplained share of Ñ u, see
        :mod:`cclearn._refine`) and ``n_evaluations``; None when not refined.
    constraint_ : ConstraintModel or ClosedFormConstraint
        Fitted step 2.
    n_constraints_ : int
        S.
    n_iter_ : int
        Levenberg–Marquardt iterations of both steps.
    stop_reason_ : str
        ``"step 1: …; step 2: …"``, the ``stop_reason_`` of each step.
    n_features_in_ : int
    n_action_ : int
    """

    def __init__(
        self,
        kind: str = "state_dependent",
        n_basis: int = 16,
        *,
        constraint_basis: int | None = None,
        objective: str = "ns",
        rank_objective: str = "combined",
        n_constraints: int | None = None,
        tol: float = 1e-2,
        jacobian: Callable[[NDArray[np.float64]], ArrayLike] | None = None,
        linear_features: bool = False,
        width_scale: float = 1.0,
        n_restarts: int = 5,
        random_state=None,
        method: str = "iterative",
        refine: str | bool = "auto",
    ):
        self.kind = kind
        self.n_basis = n_basis
        self.constraint_basis = constraint_basis
        self.objective = objective
        self.rank_objective = rank_objective
        self.n_constraints = n_constraints
        self.tol = tol
        self.jacobian = jacobian
        self.linear_features = linear_features
        self.width_scale = width_scale
        self.n_restarts = n_restarts
        self.random_state = random_state
        self.method = method
        self.refine = refine

    def _steps(self, rng: np.random.Generator) -> tuple[NullSpaceComponent, ActionEstimator]:
        seeds = rng.integers(np.iinfo(np.int32).max, size=2)
        null_space = NullSpaceComponent(
            self.n_basis,
            linear_features=self.linear_features,
            width_scale=self.width_scale,
            n_restarts=self.n_restarts,
            random_state=int(seeds[0]),
        )
        check_choice(self.method, "method", METHODS)
        # with candidate bases for step 1, step 2 is checked with the first candidate and
        # given the chosen one once step 1 is fitted (see fit)
        n_basis = _candidates(self.n_basis)[0]
        width_scale = _candidates(self.width_scale)[0]
        if self.method == "closed_form":
            from ._closed_form import ClosedFormConstraint

            closed_form = ClosedFormConstraint(
                self.kind,
                n_basis if self.constraint_basis is None else self.constraint_basis,
                n_constraints=self.n_constraints,
                tol=self.tol,
                jacobian=self.jacobian,
                width_scale=width_scale,
                random_state=int(seeds[1]),
            )
            return null_space, closed_form
        constraint = ConstraintModel(
            self.kind,
            n_basis if self.constraint_basis is None else self.constraint_basis,
            objective=self.objective,
            rank_objective=self.rank_objective,
            n_constraints=self.n_constraints,
            tol=self.tol,
            jacobian=self.jacobian,
            width_scale=width_scale,
            random_state=int(seeds[1]),
        )
        return null_space, constraint

    def fit(self, X: ArrayLike, U: ArrayLike) -> ProjectionLearner:
        """Learn ũ_ns, then the constraint and its rank.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)
        U : array-like of shape (n_samples, n_action)

        Returns
        -------
        self
        """
        X = check_matrix(X, "X")
        U = check_actions(U, "U")
        check_same_rows(X=X, U=U)
        null_space, constraint = self._steps(make_rng(self.random_state))
        # parameters of step 2 are checked before the (longer) step 1 runs
        constraint._check_params()
        refine = self._refines()
        null_space.fit(X, U)
        if self.constraint_basis is None:
            constraint.n_basis = null_space.n_basis_
        constraint.width_scale = null_space.width_scale_
        U_ts, U_ns = null_space.decompose(X, U)
        constraint.fit(X, U_ns, U_ts)
        self.null_space_ = null_space
        self.constraint_ = constraint
        self.n_constraints_ = constraint.n_constraints_
        self.n_features_in_ = X.shape[1]
        self.n_action_ = U.shape[1]
        self.refinement_ = None
        if refine:
            self.refine_fit(X, U)
        else:
            self._set_iterations()
        return self

    def refine_fit(self, X: ArrayLike, U: ArrayLike) -> ProjectionLearner:
        """Refine the fitted constraint with the training data (:mod:`cclearn._refine`).

        ``fit`` calls this itself unless ``refine=False``; call it on such a model to
        compare the paper's method with its refinement on one fit.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)
        U : array-like of shape (n_samples, n_action)
            The data the model was fitted on.

        Returns
        -------
        self
        """
        check_is_fitted(self, "constraint_")
        X = check_matrix(X, "X", n_columns=self.n_features_in_)
        U = check_actions(U, "U")
        check_same_rows(X=X, U=U)
        if self.method != "iterative" or self.kind not in REFINABLE_KINDS:
            raise ValueError(
                f"refinement needs method='iterative' and kind in {REFINABLE_KINDS}; got "
                f"method={self.method!r}, kind={self.kind!r}."
            )
        result = refine_with_null_space(
            self.constraint_, self.null_space_, X, U, random_state=self.random_state
        )
        self.refinement_ = None  # no constraint: Ñ = I, nothing to refine
        if result is not None:
            self.refinement_ = {
                "cost_before": result.cost_before,
                "cost_after": result.cost_after,
                "n_evaluations": result.n_evaluations,
                "reason": result.reason,
            }
        self._set_iterations()
        return self

    def _refines(self) -> bool:
        if self.refine not in ("auto", True, False):
            raise ValueError(f"refine must be 'auto', True or False; got {self.refine!r}.")
        supported = self.method == "iterative" and self.kind in REFINABLE_KINDS
        if self.refine is True and not supported:
            raise ValueError(
                "refine=True needs method='iterative' and kind in "
                f"{REFINABLE_KINDS}; got method={self.method!r}, kind={self.kind!r}. "
                "Use refine='auto' to refine only where supported."
            )
        return bool(self.refine) and supported

    def _set_iterations(self) -> None:
        self.n_iter_ = self.null_space_.n_iter_ + self.constraint_.n_iter_
        self.stop_reason_ = (
            f"step 1: {self.null_space_.stop_reason_}; step 2: {self.constraint_.stop_reason_}"
        )
        refinement = getattr(self, "refinement_", None)
        if refinement is not None:
            self.n_iter_ += refinement["n_evaluations"]
            self.stop_reason_ += f"; refinement: {refinement.get('reason', 'n/a')}"

    def predict_projection(self, X: ArrayLike) -> NDArray[np.float64]:
        """Predict Ñ(x), shape (n_samples, n_action, n_action)."""
        check_is_fitted(self, "constraint_")
        return self.constraint_.predict_projection(X)

    def predict_constraint(self, X: ArrayLike) -> NDArray[np.float64]:
        """Predict Ã(x), shape (n_samples, S, n_action)."""
        check_is_fitted(self, "constraint_")
        return self.constraint_.predict_constraint(X)

    def predict_null_space(self, X: ArrayLike) -> NDArray[np.float64]:
        """Predict the null-space component ũ_ns(x), shape (n_samples, n_action)."""
        check_is_fitted(self, "null_space_")
        return self.null_space_.predict(X)

    def decompose(
        self, X: ArrayLike, U: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Split observed actions into (ũ_ts, ũ_ns), each of shape (n_samples, n_action)."""
        check_is_fitted(self, "null_space_")
        return self.null_space_.decompose(X, U)
