"""Both steps of the paper's method chained: ũ_ns from (X, U), then Ã, Ñ and S.

Algorithm 1, line 1 is :class:`~cclearn.NullSpaceComponent` (eq. (5) ``learn-uns``); the rest
is :class:`~cclearn.ConstraintModel` fitted on ũ_ns and ũ_ts = u − ũ_ns, or with
``method="closed_form"`` the eigen-decomposition estimator
:class:`~cclearn._closed_form.ClosedFormConstraint` (Armesto et al., 2018).

The two steps are either built from :class:`ProjectionLearner`'s documented arguments or
given as unfitted estimators (``null_space=`` and ``constraint=``), whose parameters are
then reachable in scikit-learn's nested way (``null_space__max_iter``,
``constraint__screen_iter``, …) by ``get_params``, ``set_params`` and ``GridSearchCV``.
"""

from __future__ import annotations

import inspect
import logging
import warnings
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import clone
from sklearn.utils.validation import check_is_fitted

from ._base import ActionEstimator
from ._closed_form import ClosedFormConstraint
from ._constraints import ConstraintModel
from ._noise_check import (
    NOISE_CONTRAST,
    ROWS_WITHIN_NOISE,
    motion_beyond,
    rejected_row_contrast,
    smooth_bases,
    task_span_cap,
    warn_if_no_null_space,
    warn_if_rows_beyond_task_span,
    warn_if_rows_within_noise,
    warn_of_task_span_cap,
)
from ._null_space import NullSpaceComponent, _candidates
from ._persistence import persist_state, restore_state
from ._refine import (
    RANK_SHARE,
    REFINABLE_KINDS,
    doubtful_rejection,
    first_rows,
    refine_rank,
    refine_with_null_space,
)
from ._step2 import STRONG_TASK_SHARE, IdentifiabilityWarning, task_span_rank
from ._validation import (
    check_actions,
    check_choice,
    check_matrix,
    check_n_jobs,
    check_nonnegative_float,
    check_positive_int,
    check_same_rows,
    make_rng,
)

__all__ = [
    "METHODS",
    "NULL_SPACE_ARGUMENTS",
    "CONSTRAINT_ARGUMENTS",
    "REFINE_CHOICES",
    "ProjectionLearner",
]

# the steps of a fit, as INFO records: silent unless a caller adds a handler (the CLI's
# progress lines, cclearn.cli._progress)
_log = logging.getLogger(__name__)

#: Step-2 estimators: the paper's Levenberg–Marquardt fit or the closed form.
METHODS = ("iterative", "closed_form")
#: Values of ``refine``.
REFINE_CHOICES = ("auto", True, False, "rank")
_STEP2_CLASSES = (ConstraintModel, ClosedFormConstraint)
_STEP_EXAMPLES = {"null_space": "NullSpaceComponent()", "constraint": "ConstraintModel()"}

#: Documented arguments that build step 1, each with its name in NullSpaceComponent.
NULL_SPACE_ARGUMENTS = {
    "n_basis": "n_basis",
    "linear_features": "linear_features",
    "width_scale": "width_scale",
    "n_restarts": "n_restarts",
    "task_weight": "task_weight",
}
#: Documented arguments that build step 2, each with its name in the step-2 estimator
#: (``method`` chooses that estimator's class).
CONSTRAINT_ARGUMENTS = {
    "kind": "kind",
    "constraint_basis": "n_basis",
    "objective": "objective",
    "rank_objective": "rank_objective",
    "n_constraints": "n_constraints",
    "tol": "tol",
    "jacobian": "jacobian",
}


class ProjectionLearner(ActionEstimator):
    """Learn the null-space projection Ñ(x) from states and actions alone.

    Parameters
    ----------
    kind : {"state_dependent", "state_independent", "selection", "vector_field"}, \
default="state_dependent"
        Constraint model of step 2 (see :class:`ConstraintModel`; the closed form has
        no ``"vector_field"``).
    n_basis : int or sequence of int, default=16
        Radial basis functions of the null-space component (step 1); a sequence is
        searched by held-out cost (see :class:`NullSpaceComponent`).
    constraint_basis : int or None, default=None
        Radial basis functions of a ``"state_dependent"`` or ``"vector_field"``
        constraint; ``None`` uses
        step 1's (chosen) number.
    objective, rank_objective, n_constraints, tol, jacobian
        Passed to :class:`ConstraintModel` (``objective`` and ``rank_objective`` other
        than their defaults are refused with ``method="closed_form"``, which has neither;
        ``n_constraints``, ``tol`` and ``jacobian`` are passed to it too).
    linear_features : bool, default=False
        Append x to the basis of step 1.
    width_scale : float or sequence of float, default=1.0
        Kernel width (both steps) as a multiple of the mean distance between centres; a
        sequence is searched in step 1 and its choice used in step 2 too.
    n_restarts : int, default=5
        Random restarts of step 1 (see :class:`NullSpaceComponent`).
    task_weight : float or "auto", default=0.0
        Step 1's weight on the task-space energy (see :class:`NullSpaceComponent`): for
        constraints that leave two or more directions free; 0 is the paper's objective.
    random_state : int, RandomState instance or None, default=None
        Seeds both steps.
    method : {"iterative", "closed_form"}, default="iterative"
        Step 2: the paper's :class:`ConstraintModel` (Algorithm 1, Levenberg–Marquardt) or
        :class:`~cclearn._closed_form.ClosedFormConstraint` (eigen-decompositions).

    refine : {"auto", True, False, "rank"}, default="auto"
        After step 2, refine the constraint with the observations themselves
        (:mod:`cclearn._refine`): Ñ u must be a smooth function of x, which holds exactly
        for the true Ñ. Then ũ_ns is re-estimated as the smooth fit of Ñ u. Supported for
        the iterative step 2 (every kind); ``"auto"`` refines there and skips the closed
        form, ``True`` raises for it. With either, where step 2's two runs of
        ``objective="auto"`` found different S (``row_counts_``), the refinement chooses S
        as ``"rank"`` does, from the rows of the run that kept more (step 2's rule is
        misled where step 1's ũ_ns has shrunk; ``refinement_["row_counts"]`` records
        both runs' S), but never fewer rows than the local directions that carry
        ``STRONG_TASK_SHARE`` of the task variation (``cclearn._step2.task_span_rank``;
        the rule's S and that floor are ``refinement_["rank_rule"]`` and
        ``["task_span_floor"]``). With either, too, where S was chosen and noise moves
        the task variation along every local direction (the weakest carries
        ``NOISY_SPAN_SHARE`` of it, ``cclearn._noise_check``), S is lowered to the number
        of directions that stand out of it (``TASK_SPAN_CONTRAST`` times the weakest's
        share), the first rows of those found; an :class:`~cclearn.IdentifiabilityWarning`
        ("rows within the noise") says so, in place of step 2's warnings about its rows
        (which are dropped too where the refinement keeps no row), and
        ``refinement_["task_span_cap"]`` holds the S found and the S kept (beyond the
        paper: on noisy planes Algorithm 1 takes rows of noise). Without such noise the
        same cap applies where the actions move along the rows beyond those directions
        (``QUIET_MOTION_SHARE`` of their energy per row): motion that is the same in
        every demonstration through a state, which a row with b = 0 never carries; its
        warning gives the reason "task part fixed by the state". ``"rank"`` refines as
        ``True`` and also chooses S
        by the refinement (:func:`cclearn._refine.refine_rank`): step 2 is fitted again
        with every vector, and its first 1, 2, … are refined while each further one
        takes out of Ñ u motion that is not a smooth function of x (``RANK_SHARE``); an
        :class:`~cclearn.IdentifiabilityWarning` says when the row it rejected took out
        at least ``RANK_DOUBT`` of the non-smooth motion of u all the same, as only
        constraint rows were measured to (S may be too low). It
        does not rest on step 1's ũ_ns, which shrinks where two or more directions are
        free (on the 7-joint arm it gets S right where eq. (9) does not, see
        ``docs/guides/arms.md``); with ``n_constraints`` given it is ``True``. Not the
        default: on the paper's three-link arm it lost S in 1 of 10 learn-α trials
        (``benchmarks/refine_rank_paper.py``).
    refine_basis : int or None, default=None
        The smooth functions the refinement measures Ñ u against: None takes step 1's
        basis (at the rank step 1 chose; then ũ_ns is re-estimated in it); a number
        takes that many RBFs of their own (with x appended when ``linear_features``;
        the widest kernels whose span keeps every direction,
        :func:`cclearn._refine.rbf_smooth_functions`), and step 1 is left as it is. Where
        step 1's basis cannot fit the null-space motion much better than the task motion
        is large, the refinement's criterion is lower at wrong rows than at the true one;
        a richer basis puts its minimum back at the truth (on a whole sphere: 200
        functions, ``benchmarks/sphere_kinds.py``).
    refine_removal : float, default=0.0
        With ``refine="rank"``: μ ≥ 0, the weight of the motion each row tried takes out
        of u, added to the refinement's criterion while S is chosen
        (:func:`cclearn._refine.refine_rank`); the rows kept are then refined on the
        criterion alone. The criterion cannot see a row take out null-space motion
        (smooth), so a tilted true row can take out much more motion than the task
        motion it explains, and fail the rule's share; the term keeps the row that takes
        out the least. 0 is the plain rule; 0.01 gets S right on a sphere in R⁴ from 30
        trajectories, where the plain rule drops the row (``benchmarks/sphere_kinds.py
        --refine-removal``). Refused unless S is chosen by ``refine="rank"``.
    null_space : NullSpaceComponent or None, default=None
        Step 1 as an unfitted estimator, whose every parameter is then reachable as
        ``null_space__<name>``; None builds it from ``n_basis``, ``linear_features``,
        ``width_scale``, ``n_restarts`` and ``task_weight``.
    constraint : ConstraintModel, ClosedFormConstraint or None, default=None
        Step 2 as an unfitted estimator (``constraint__<name>``); None builds it from
        ``method``, ``kind``, ``constraint_basis``, ``objective``, ``rank_objective``,
        ``n_constraints``, ``tol`` and ``jacobian``.
    n_jobs : int or None, default=None
        Threads for the independent parts of steps 1 and 2 (see
        :class:`NullSpaceComponent` and :class:`ConstraintModel`): None is one thread,
        −1 every CPU. The fitted model is the same, bit for bit, for every value. A given
        step whose own ``n_jobs`` is None takes this one.

    Notes
    -----
    **Given steps.** A step given as an estimator is cloned and fitted with its own
    parameters, so the documented arguments that would build it (listed under
    ``null_space`` and ``constraint`` above, and in :data:`NULL_SPACE_ARGUMENTS` and
    :data:`CONSTRAINT_ARGUMENTS`) must keep their defaults; setting one as well raises a
    ``ValueError`` naming the nested parameter to set instead (``method`` may also name
    the given estimator's own method). Two links between the steps hold as before:

    * ``random_state`` seeds each step whose own ``random_state`` is None (a step with
      its own seed keeps it), and ``n_jobs`` likewise sets its threads;
    * a step 2 built from the arguments takes step 1's chosen ``n_basis_`` (unless
      ``constraint_basis`` is set) and ``width_scale_``; a given step 2 keeps its own
      ``n_basis`` and ``width_scale``.

    So ``ProjectionLearner(null_space=NullSpaceComponent(), random_state=0)`` fits
    exactly as ``ProjectionLearner(random_state=0)``, and
    ``GridSearchCV(ProjectionLearner(null_space=NullSpaceComponent()),
    {"null_space__width_scale": [0.5, 1.0]})`` searches step 1's kernel width.

    Attributes
    ----------
    null_space_ : NullSpaceComponent
        Fitted step 1 (after a refinement, the fit of the candidate basis it used, with
        the refined ũ_ns as ``weights_``).
    refinement_ : dict or None
        ``cost_before`` and ``cost_after`` (the unexplained share of Ñ u, see
        :mod:`cclearn._refine`), ``n_evaluations``, ``reason``, ``basis`` (n_basis,
        width_scale of the smooth functions used) and ``basis_costs`` (the held-out cost
        of each of step 1's candidates, in the order of ``null_space_.candidates_``, or
        None without a basis search); with ``refine="rank"`` also ``rank_costs`` and
        ``rank_energies`` (the refined unexplained share E and Σ‖Ñ u‖² / Σ‖u‖² with 0,
        1, … rows, as tried) and
        ``step2_n_constraints`` (the S of step 2's own rule), and the same where the
        refinement chose between step 2's two runs, with their S as ``row_counts``,
        the rule's S as ``rank_rule`` and the floor of strong task directions as
        ``task_span_floor``; where S was lowered to the directions standing out of noisy
        task variation, ``task_span_cap`` ([the S found, the S kept]); None
        when not refined.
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
    feature_names_in_ : ndarray of str objects of shape (n_features_in_,)
        Names of the state columns, when X was a table with string column names (a
        DataFrame); a table given later is put into this order (:mod:`cclearn._base`).
    action_names_ : ndarray of str objects of shape (n_action_,)
        Names of the action columns, when the actions were such a table.
    """

    def __init__(
        self,
        kind: str = "state_dependent",
        n_basis: int = 16,
        *,
        constraint_basis: int | None = None,
        objective: str = "auto",
        rank_objective: str = "combined",
        n_constraints: int | None = None,
        tol: float = 1e-2,
        jacobian: Callable[[NDArray[np.float64]], ArrayLike] | None = None,
        linear_features: bool = False,
        width_scale: float = 1.0,
        n_restarts: int = 5,
        task_weight: float | str = 0.0,
        random_state=None,
        method: str = "iterative",
        refine: str | bool = "auto",
        refine_basis: int | None = None,
        refine_removal: float = 0.0,
        null_space: NullSpaceComponent | None = None,
        constraint: ConstraintModel | ClosedFormConstraint | None = None,
        n_jobs: int | None = None,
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
        self.task_weight = task_weight
        self.random_state = random_state
        self.method = method
        self.refine = refine
        self.refine_basis = refine_basis
        self.refine_removal = refine_removal
        self.null_space = null_space
        self.constraint = constraint
        self.n_jobs = n_jobs

    def set_params(self, **params) -> ProjectionLearner:
        """Set parameters, nested ones of a given step included (``null_space__max_iter``).

        Raises
        ------
        ValueError
            For a nested parameter of a step that is None (built from the documented
            arguments): give the step first, e.g. ``null_space=NullSpaceComponent()``.
        """
        for key in params:
            step, nested, _ = key.partition("__")
            if nested and step in ("null_space", "constraint"):
                if params.get(step, getattr(self, step)) is None:
                    example = _STEP_EXAMPLES[step]
                    raise ValueError(
                        f"cannot set {key}: {step} is None (built from the documented "
                        f"arguments); give the step, e.g. {step}={example}, to reach its "
                        "parameters."
                    )
        return super().set_params(**params)

    # ------------------------------------------------------------------ the steps
    def _steps(self, rng: np.random.Generator) -> tuple[NullSpaceComponent, ActionEstimator]:
        """Unfitted steps 1 and 2, seeded from ``rng`` (see the class Notes)."""
        seeds = rng.integers(np.iinfo(np.int32).max, size=2)
        if self.null_space is None:
            null_space = NullSpaceComponent(
                self.n_basis,
                linear_features=self.linear_features,
                width_scale=self.width_scale,
                n_restarts=self.n_restarts,
                task_weight=self.task_weight,
                random_state=int(seeds[0]),
                n_jobs=self.n_jobs,
            )
        else:
            null_space = self._given_step("null_space", (NullSpaceComponent,), int(seeds[0]))
        method = check_choice(self.method, "method", METHODS)
        if self.constraint is not None:
            constraint = self._given_step("constraint", _STEP2_CLASSES, int(seeds[1]))
            if method != self._default("method") and method != _method_of(constraint):
                raise ValueError(
                    f"method={method!r} disagrees with the given constraint, a "
                    f"{type(constraint).__name__} (method {_method_of(constraint)!r}); "
                    "leave method at its default or give the other estimator."
                )
            return null_space, constraint
        # with candidate bases for step 1, step 2 is checked with the first candidate and
        # given the chosen one once step 1 is fitted (see fit)
        n_basis = _candidates(null_space.n_basis)[0]
        width_scale = _candidates(null_space.width_scale)[0]
        if method == "closed_form":
            for argument in ("objective", "rank_objective"):  # Algorithm 1's, not its
                value, default = getattr(self, argument), self._default(argument)
                if not _is_default(value, default):
                    raise ValueError(
                        f"{argument}={value!r} is for method='iterative' (Algorithm 1): a "
                        f"ClosedFormConstraint has no {argument}; leave it at its default "
                        f"{default!r}."
                    )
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
            n_jobs=self.n_jobs,
        )
        return null_space, constraint

    @staticmethod
    def _default(name: str):
        return inspect.signature(ProjectionLearner.__init__).parameters[name].default

    def _given_step(self, name: str, classes: tuple[type, ...], seed: int) -> ActionEstimator:
        """A clone of the step given as ``name``, checked against the documented arguments."""
        template = getattr(self, name)
        if not isinstance(template, classes):
            expected = " or ".join(cls.__name__ for cls in classes)
            raise ValueError(
                f"{name} must be a {expected} (its parameters configure the step; it is "
                f"cloned, not fitted itself), or None; got {template!r}."
            )
        arguments = NULL_SPACE_ARGUMENTS if name == "null_space" else CONSTRAINT_ARGUMENTS
        own = template.get_params(deep=False)
        for argument, param in arguments.items():
            value, default = getattr(self, argument), self._default(argument)
            if _is_default(value, default):
                continue
            instead = (
                f"set {name}__{param} instead (the given one has {param}={own[param]!r})"
                if param in own
                else f"a {type(template).__name__} has no {param}"
            )
            raise ValueError(
                f"{argument}={value!r} would build the step given as {name}={template!r}: "
                f"{instead}, or leave {argument} at its default {default!r}."
            )
        step = clone(template)
        if step.random_state is None:
            step.set_params(random_state=seed)
        # a step with no thread count of its own takes this one (ClosedFormConstraint has
        # no n_jobs at all)
        if step.get_params(deep=False).get("n_jobs", 0) is None:
            step.set_params(n_jobs=self.n_jobs)
        return step

    # -------------------------------------------------------------------- fitting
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
        self._record_names(X, U=U)
        check_n_jobs(self.n_jobs)
        X = check_matrix(X, "X")
        U = check_actions(U, "U")
        check_same_rows(X=X, U=U)
        null_space, constraint = self._steps(make_rng(self.random_state))
        # parameters of step 2 are checked before the (longer) step 1 runs
        constraint._check_params()
        refine = self._refines(constraint)
        if self.refine_basis is not None:
            check_positive_int(self.refine_basis, "refine_basis")
            if not refine:
                raise ValueError(
                    f"refine_basis={self.refine_basis!r} is the refinement's basis, and "
                    f"this fit does not refine (refine={self.refine!r} with method="
                    f"{_method_of(constraint)!r}, kind={constraint.kind!r}); give "
                    "refine='auto' with the iterative step 2, or leave refine_basis None."
                )
        chooses_rank = refine and self.refine == "rank" and constraint.n_constraints is None
        if check_nonnegative_float(self.refine_removal, "refine_removal") > 0 and not chooses_rank:
            raise ValueError(
                f"refine_removal={self.refine_removal!r} weighs the motion taken out while "
                f"the refinement chooses S, and this fit does not (refine={self.refine!r}, "
                f"method={_method_of(constraint)!r}, n_constraints="
                f"{constraint.n_constraints!r}); give refine='rank' without n_constraints, "
                "or leave refine_removal 0."
            )
        _log.info("step 1: null-space component u_ns, eq. (5) (%d samples)", X.shape[0])
        null_space.fit(X, U)
        if self.constraint is None:  # step 2's basis follows step 1's choice
            if self.constraint_basis is None:
                constraint.n_basis = null_space.n_basis_
            constraint.width_scale = null_space.width_scale_
        U_ts, U_ns = null_space.decompose(X, U)
        null_space_share = float(np.sum(U_ns**2)) / max(float(np.sum(U**2)), 1e-300)
        _log.info("step 2: constraint (%s, %s)", constraint.kind, _method_of(constraint))
        # step 2's warnings point at the caller's line; with refine="rank" the refinement
        # chooses S and weighs its own rows
        # where the refinement may lower S to the directions standing out of the task
        # variation (_cap_at_task_span), step 2's warnings that its rows are within the
        # noise wait for the S returned: the cap's own warning replaces them
        caps = refine and self._chooses_s() and constraint.n_constraints is None
        deferred = _fit_step2(
            constraint, X, U_ns, U_ts, weigh_rows=not chooses_rank, defer=caps, stacklevel=2
        )
        self.null_space_ = null_space
        self.constraint_ = constraint
        self._copy_names(null_space, constraint)
        self.n_constraints_ = constraint.n_constraints_
        self.n_features_in_ = X.shape[1]
        self.n_action_ = U.shape[1]
        self.refinement_ = None
        if refine:
            self.refine_fit(X, U)
        else:
            self._set_iterations()
        # step 2's deferred warnings are about its rows: the cap's own warning replaces
        # them, and where the refinement kept no row (S = 0) none is left to be within
        # the noise (the warning would say "S = 2 may be too high" of an S = 0 model)
        if self.n_constraints_ == 0:
            if deferred and self.constraint_.identifiability_ == ROWS_WITHIN_NOISE:
                self.constraint_.identifiability_ = None
        elif self.refinement_ is None or "task_span_cap" not in self.refinement_:
            for warning in deferred:
                warnings.warn(warning.message, stacklevel=2)
        if constraint.n_constraints is None:  # S was chosen: is a null space left?
            reason = warn_if_no_null_space(
                self.n_constraints_, self.n_action_, null_space_share, stacklevel=2
            )
            if reason is not None and self.constraint_.identifiability_ is None:
                self.constraint_.identifiability_ = reason
            if self.constraint_.identifiability_ is None and refine:
                # the S returned against step 2's measure of the task variation (where
                # it made one); only refine="rank" can still keep more rows than stand
                # out of it: elsewhere _cap_at_task_span has lowered such an S
                reason = warn_if_rows_beyond_task_span(
                    self.n_constraints_, getattr(constraint, "task_span_", None), stacklevel=2
                )
                self.constraint_.identifiability_ = reason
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
        X = self._check_columns(X, "X")
        U = self._check_columns(U, "U", "action_names_", check_actions)
        check_same_rows(X=X, U=U)
        method, kind = _method_of(self.constraint_), self.constraint_.kind
        if method != "iterative" or kind not in REFINABLE_KINDS:
            raise ValueError(
                f"refinement needs method='iterative' and kind in {REFINABLE_KINDS}; got "
                f"method={method!r}, kind={kind!r}."
            )
        _log.info("refinement of the constraint with the training data")
        step2_n_constraints = int(self.constraint_.n_constraints_)
        # where step 2's two runs of objective="auto" found different S, a fit that
        # refines (refine="auto" or True; not "rank", which chooses S its own way, nor a
        # refine=False model refined by hand) lets the refinement choose S from the rows
        # of the run with more (see _rows_to_arbitrate); step 2's check of its rows
        # against the noise stands: rows within the noise say that the noise is large
        # enough to pass for task motion, whichever S is kept
        row_counts = getattr(self.constraint_, "row_counts_", None)
        arbitrated = capped = None
        chooses = self._chooses_s()
        if chooses and row_counts and len(set(row_counts.values())) > 1:
            U_ts, U_ns = self.null_space_.decompose(X, U)
            arbitrated = _rows_to_arbitrate(self.constraint_, X, U_ns, U_ts)
        if arbitrated is not None:
            result, floor, capped = self._arbitrate(X, U, arbitrated)
        elif self.refine == "rank" and self.constraint_.n_constraints is None:
            result = self._refine_rank(X, U)
        else:
            if chooses and self.constraint_.n_constraints is None:
                capped = self._cap_at_task_span(self.constraint_, self.constraint_, X, U, 4)
            result = self._refine_step2(X, U)
        self.refinement_ = None  # no constraint: Ñ = I, nothing to refine
        if result is not None:
            self.refinement_ = {
                "cost_before": result.cost_before,
                "cost_after": result.cost_after,
                "n_evaluations": result.n_evaluations,
                "reason": result.reason,
                # the basis of the smooth functions: step 1's candidate with the lowest
                # held-out cost of explaining Ñ u (its fit is now null_space_'s)
                "basis": [int(self.null_space_.n_basis_), float(self.null_space_.width_scale_)],
                "basis_costs": (
                    None if result.basis_costs is None else result.basis_costs.tolist()
                ),
            }
            if self.refine_basis is not None:  # RBFs of its own; step 1 left as it was
                self.refinement_["smooth_basis"] = int(self.refine_basis)
            if float(self.refine_removal) > 0:
                self.refinement_["removal"] = float(self.refine_removal)
            if result.rank_costs is not None:
                self.refinement_["rank_costs"] = result.rank_costs.tolist()
                self.refinement_["rank_energies"] = result.rank_energies.tolist()
                self.refinement_["step2_n_constraints"] = step2_n_constraints
            if arbitrated is not None:
                self.refinement_["row_counts"] = dict(row_counts)
                # S by the refinement's rule, and the floor of strong task directions
                self.refinement_["rank_rule"], self.refinement_["task_span_floor"] = floor
            if capped is not None:
                # the S found (the rule's or step 2's) and the S kept
                self.refinement_["task_span_cap"] = list(capped)
        self._set_iterations()
        return self

    def _chooses_s(self) -> bool:
        """Whether the refinement, where ``fit`` runs it, may change step 2's S: choose
        between step 2's runs (``_arbitrate``) and cap it (``_cap_at_task_span``);
        ``refine="rank"`` chooses S its own way."""
        return self.refine is True or self.refine == "auto"

    def _arbitrate(self, X, U, full):
        """S where step 2's two runs disagreed, chosen as ``refine="rank"`` chooses it
        from the rows of ``full``, the run that kept more (:func:`_rows_to_arbitrate`).

        Where that is step 2's own S, step 2's model is refined as it would be without
        the choice (the same model and warnings, bit for bit); else the first S rows of
        ``full``, with the warnings of ``refine="rank"`` about them. S is at least the
        number of local directions that carry :data:`STRONG_TASK_SHARE` of the task
        variation (``task_span_rank``; at most the rows of ``full``; not where step 2
        warned), which where it raises S replaces the rule's warnings, and at most the
        directions standing out of noisy task variation (:meth:`_cap_at_task_span`),
        whose warning replaces them too. Returns the refinement, with the choice's
        ``rank_costs`` and ``rank_energies``, (the rule's S, the floor), and (the S
        found, the S kept) or None.
        """
        step2 = self.constraint_
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", IdentifiabilityWarning)
            trace = self._refine_rank(X, U, full, update_null_space=False)
        chosen = int(self.constraint_.n_constraints_)
        # a floor: the directions that carry a large share of the task variation are
        # constraint directions whatever the rule says (the rule can take a row's motion
        # for smooth where the basis is rich for the data: R^7, S = 3, 30 trajectories);
        # not where step 2 warned, that its rows are within the noise or the like: there
        # the task variation is not task motion alone (noise moved the floor above S)
        floor = chosen
        if step2.identifiability_ is None:
            strong = task_span_rank(step2.task_span_, STRONG_TASK_SHARE)
            floor = min(strong, full.n_constraints_)
        if floor > chosen:
            self.constraint_ = first_rows(full, floor)
            # step 2's None (the floor applies only there), not that of a refit ``full``,
            # whose warnings were silenced
            self.constraint_.identifiability_ = step2.identifiability_
        # then a cap, the directions that stand out of noisy task variation (at least
        # the floor: its share is the higher); its warning replaces the rule's
        capped = self._cap_at_task_span(step2, full, X, U, 5)
        if self.constraint_.n_constraints_ == step2.n_constraints_ and capped is None:
            self.constraint_ = step2
        elif floor <= chosen and capped is None:
            for warning in caught:
                warnings.warn(warning.message, stacklevel=4)  # at the caller of fit
        self.n_constraints_ = int(self.constraint_.n_constraints_)
        result = self._refine_step2(X, U)
        if result is None:  # S = 0 (the rule kept no row): nothing to refine, the rule's record
            return trace, (chosen, floor), capped
        result.rank_costs, result.rank_energies = trace.rank_costs, trace.rank_energies
        return result, (chosen, floor), capped

    def _cap_at_task_span(self, step2, rows_from, X, U, stacklevel: int) -> tuple[int, int] | None:
        """Keep only the first rows of ``rows_from``, as many as the local directions that
        stand out of the task variation, where the S found is more and that variation
        moves along every direction (:func:`cclearn._noise_check.task_span_cap`): noise
        then passes for task motion, and Algorithm 1 and the refinement's rule take rows
        of it. Beyond the paper. On the noisy planes of ``benchmarks/noise_contrast.py
        --groups grid`` (σ = 0.05 and 0.1 of RMS(u), 4 seeds) it takes S right from 47
        to 119 of 128 fits (seeds 0 and 1, on whose spectra the check was set: 25 to 60;
        seeds 2 and 3: 22 to 59). A row along which the task never moves (b = 0) is
        dropped too where noise is this large, which the warning says. Without such noise
        the rows beyond are dropped only where the training actions ``U`` move along
        them (:func:`cclearn._noise_check.motion_beyond` of ``constraint_``'s rows at
        ``X``): of the grid's 128 fits at σ = 0 and 0.01 that lowered one, its only
        wrong one. Not where step 2 gave another reason than rows within the noise. Warns
        (``stacklevel`` of the warning, from here) and returns (the S found, the S kept),
        or None where nothing changed.
        """
        if step2.identifiability_ not in (None, ROWS_WITHIN_NOISE):
            return None
        found = int(self.constraint_.n_constraints_)
        spectrum = getattr(step2, "task_span_", None)
        share = None

        def motion(standing):  # only asked for without noise, where S is above the count
            nonlocal share
            share = motion_beyond(self.constraint_.predict_constraint(X), U, standing)
            return share

        kept = task_span_cap(found, spectrum, motion)
        if kept is None:
            return None
        _log.info("S lowered from %d to %d, the directions standing out of the task variation",
                  found, kept)  # fmt: skip
        self.constraint_ = step2 if kept == step2.n_constraints_ else first_rows(rows_from, kept)
        self.constraint_.identifiability_ = warn_of_task_span_cap(
            found, kept, spectrum, stacklevel=stacklevel, motion=share
        )
        self.n_constraints_ = kept
        return found, kept

    def _refine_step2(self, X, U):
        """The refinement of ``constraint_`` as it is, S kept (:mod:`cclearn._refine`)."""
        return refine_with_null_space(
            self.constraint_,
            self.null_space_,
            X,
            U,
            random_state=self.random_state,
            smooth_basis=self.refine_basis,
            linear_features=self.linear_features,
        )

    def _refine_rank(self, X, U, full=None, update_null_space=True):
        """``refine="rank"``: step 2 with every vector, S chosen by the refinement; with
        ``full`` (a fitted step 2), S from its rows instead, at most as many (step 1
        left as it is without ``update_null_space``)."""
        step2 = self.constraint_
        most = min(int(step2.n_task_), int(step2.n_action_))
        if full is None and step2.n_constraints_ < most:
            U_ts, U_ns = self.null_space_.decompose(X, U)
            _log.info("step 2 again with all %d vectors, for the choice of S", most)
            full = clone(step2).set_params(n_constraints=most).fit(X, U_ns, U_ts)
        full = step2 if full is None else full
        constraint, result = refine_rank(
            full,
            self.null_space_,
            X,
            U,
            random_state=self.random_state,
            basis_from=step2,
            update_null_space=update_null_space,
            smooth_basis=self.refine_basis,
            linear_features=self.linear_features,
            removal=float(self.refine_removal),
        )
        constraint.identifiability_ = step2.identifiability_
        kept = int(constraint.n_constraints_)
        # the rule kept each row for its non-smooth motion, which must stand out of the
        # noise; Ñ u is weighed on the refinement's functions (refine_basis RBFs where
        # given: on a sphere in R^5 step 1's 16 leave null-space motion unexplained that
        # would pass for noise), then on richer ones (cclearn._noise_check)
        noisy = None
        # (where the refinement chooses between step 2's runs and step 2 already found
        # its rows within the noise, that warning stands for these rows too)
        if kept > 0 and step2.identifiability_ != ROWS_WITHIN_NOISE:
            rows_X, rows_U, bases = smooth_bases(
                self.null_space_, X, U, self.refine_basis, self.linear_features,
                self.random_state,
            )  # fmt: skip
            rows = constraint.predict_constraint(rows_X)
            noisy = warn_if_rows_within_noise(rows, rows_U, bases, stacklevel=4)
        doubt = doubtful_rejection(result.rank_costs, result.rank_energies, kept)
        # where step 2 found S unidentifiable, that is the reason to give; with rows kept
        # within the noise the rejected row was likely noise too; and a rejected row that
        # took out no more non-smooth motion than noise does (its own ρ, from the rule's
        # E) is no sign of a missing one: in none of these does the fit say that S may
        # be too low
        rejected = rejected_row_contrast(result.rank_costs, kept, int(step2.n_action_))
        if rejected < NOISE_CONTRAST:
            doubt = None
        if doubt is not None and constraint.identifiability_ is None and noisy is None:
            message = (
                f"S = {kept} may be too low (rank rule undecided): the refinement rejected "
                f"row {kept + 1} because only {doubt[0]:.1%} of the motion it took out of u "
                f"was not a smooth function of x (a row must show {RANK_SHARE:.0%}), yet it "
                f"took out {doubt[1]:.0%} of the motion of u that is not smooth, as "
                "constraint rows do and rows too many do not. The refinement's smooth "
                "functions may be absorbing the task motion (they leave only "
                f"{result.rank_costs[0]:.2g} of the action energy unexplained), as with few "
                "demonstrations for the state's dimension. Record more demonstrations, try "
                "fewer functions (refine_basis), or give n_constraints."
            )
            warnings.warn(IdentifiabilityWarning(message, "rank rule undecided"), stacklevel=4)
            if constraint.identifiability_ is None:
                constraint.identifiability_ = "rank rule undecided"
        if noisy is not None and constraint.identifiability_ is None:
            constraint.identifiability_ = noisy
        self.constraint_ = constraint
        self.n_constraints_ = kept
        return result

    def _refines(self, constraint: ActionEstimator) -> bool:
        """Whether fit refines, for the (unfitted) step 2 ``constraint``."""
        if not any(self.refine is choice or self.refine == choice for choice in REFINE_CHOICES):
            raise ValueError(f"refine must be 'auto', True, False or 'rank'; got {self.refine!r}.")
        method, kind = _method_of(constraint), constraint.kind
        supported = method == "iterative" and kind in REFINABLE_KINDS
        if (self.refine is True or self.refine == "rank") and not supported:
            raise ValueError(
                f"refine={self.refine!r} needs method='iterative' and kind in "
                f"{REFINABLE_KINDS}; got method={method!r}, kind={kind!r}. "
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

    # -------------------------------------------------------------- persistence
    def _persist_state(self, prefix: str, arrays: dict) -> dict:
        """Both fitted steps under their own prefixes; the JSON-able rest returned."""
        return {
            "null_space": persist_state(self.null_space_, prefix + "null_space/", arrays),
            "constraint": persist_state(self.constraint_, prefix + "constraint/", arrays),
            "scalars": {
                "refinement_": self.refinement_,
                "n_constraints_": self.n_constraints_,
                "n_features_in_": self.n_features_in_,
                "n_action_": self.n_action_,
            },
        }

    def _restore_state(self, meta: dict, prefix: str, arrays: dict, jacobian) -> None:
        """Set the fitted steps back (scalars are already set) and recount iterations."""
        self.null_space_ = restore_state(meta["null_space"], prefix + "null_space/", arrays)
        self.constraint_ = restore_state(
            meta["constraint"], prefix + "constraint/", arrays, jacobian
        )
        self._set_iterations()


def _fit_step2(
    constraint, X, U_ns, U_ts, *, weigh_rows: bool, defer: bool, stacklevel: int
) -> list:
    """Fit step 2 and raise its :class:`IdentifiabilityWarning` again from the caller of
    ``ProjectionLearner.fit`` (``stacklevel`` as for :func:`warnings.warn` from ``fit``),
    so that they point at the user's line, not at cclearn's; other warnings pass on as
    raised.

    Without ``weigh_rows`` (``refine="rank"``) step 2's check of its rows against the
    noise is dropped: it is about an S that the refinement then replaces, and the
    refinement weighs its own rows. With ``defer`` those warnings are returned instead of
    raised, for ``fit`` to raise once S is final; the list is empty otherwise.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentifiabilityWarning)
        constraint.fit(X, U_ns, U_ts)
    if not weigh_rows and constraint.identifiability_ == ROWS_WITHIN_NOISE:
        constraint.identifiability_ = None
    deferred = []
    for warning in caught:
        if not issubclass(warning.category, IdentifiabilityWarning):
            warnings.warn_explicit(warning.message, warning.category, warning.filename,
                                   warning.lineno)  # fmt: skip
        elif defer and warning.message.reason == ROWS_WITHIN_NOISE:
            deferred.append(warning)
        elif weigh_rows or warning.message.reason != ROWS_WITHIN_NOISE:
            warnings.warn(warning.message, stacklevel=stacklevel + 1)
    return deferred


def _rows_to_arbitrate(step2, X, U_ns, U_ts):
    """The run of Algorithm 1 whose rows the refinement chooses S from.

    Where ``ConstraintModel(objective="auto")`` ran Algorithm 1 with the rows of eq. (7)
    and with those of eq. (9) and they found different S, its rule picks one from the
    task variation (:func:`cclearn._constraints._keeps_eq_9_rows`), which an error
    direction of step 1's ũ_ns passes for a constraint where ũ_ns has shrunk (planes in
    R^5 with S = 1: eq. (7) kept 3 rows, eq. (9) 2, and the bound counted 2). Then S is
    chosen as ``refine="rank"`` chooses it (:func:`cclearn._refine.refine_rank`, which
    does not use ũ_ns), from the rows of the run that kept more, so at most as many.
    That run is step 2's own model, or the other objective's fitted again (the same
    rows: the same random draws). Called only where both runs were made and disagree
    (``step2.row_counts_``).
    """
    if step2.n_constraints_ == max(step2.row_counts_.values()):
        return step2
    other = "ns" if step2.row_objective_ == "combined" else "combined"
    _log.info("step 2 again with the rows of eq. (%s)", "7" if other == "ns" else "9")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentifiabilityWarning)
        return clone(step2).set_params(objective=other).fit(X, U_ns, U_ts)


def _method_of(constraint: ActionEstimator) -> str:
    """``method`` of a step-2 estimator: "iterative" or "closed_form"."""
    return "closed_form" if isinstance(constraint, ClosedFormConstraint) else "iterative"


def _is_default(value, default) -> bool:
    """Whether an argument keeps its default (every default here is a scalar or None)."""
    if default is None or value is None:
        return value is default
    if isinstance(value, (list, tuple, np.ndarray)):
        return False
    return bool(value == default)
