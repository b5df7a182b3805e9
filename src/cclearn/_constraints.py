"""Step 2: learn the constraint matrix Ã(x), the projection Ñ(x) and the number of
constraints S from null-space and task-space components (paper §3.2–3.4, Algorithm 1).

Notation (paper → code)
-----------------------
x_n                 ``X[n]``                 state
ũ_ns,n, ũ_ts,n      ``U_ns[n]``, ``U_ts[n]`` null-space / task-space parts of u_n
α̂_s(x)              row s of ``predict_constraint`` (kinds ``state_*``)
θ_s(x) = W_s β(x)   ``weights_[s]``          angles of α̂_s (eq. (11) ``alpha-representation``)
Λ, J(x)             ``selection_``, ``jacobian(X)``   Ã(x) = Λ J(x) (eq. (10) ``learn-lambda``)
Ñ(x) = I − Ã⁺Ã      ``predict_projection``
S                   ``n_constraints_``

Algorithm 1: vectors are fitted one at a time, each orthogonal to those before it, by
Levenberg–Marquardt on the chosen objective (eq. (7) ``learn-n-uns`` by default, as in the
paper); the s-th vector is kept only if it lowers eq. (9) ``learn-n-with-tasks`` by more than
``tol`` × Σ‖ũ_ts^⊥‖², where ũ_ts^⊥ = ũ_ts − Π_β ũ_ts is the part of ũ_ts that is not a
function of the state (it varies between demonstrations through the same states) and
replaces ũ_ts in the task terms. Only that part tells a constraint from null-space motion:
with two or more free directions eq. (5) ``learn-uns`` is solved exactly by every
ũ = P(x) u_ns (P a projection onto part of the null space), and the smooth rest of u_ns
then sits in ũ_ts, where on raw ũ_ts it made the paper's rule add spurious vectors. Kind
``"selection"``, data without ũ_ts (b = 0) and the one-term rank objectives keep the rule
"grows by at most ``tol`` × Σ‖ũ_ns‖² + Σ‖ũ_ts‖²". When the varying part is negligible an
:class:`~cclearn.IdentifiabilityWarning` names the reason.

Which objective fits the rows (``objective``): eq. (7) alone pins a row that may turn with x
(kinds ``"state_dependent"`` and ``"vector_field"``) only where one free direction is left.
At each x, eq. (7) is zeroed by any row orthogonal to ũ_ns(x) and to the rows before it;
with S = Q − 1 those rows span the constraint, with S < Q − 1 they form a whole family, and
step 1's ũ_ns, which shrinks where two or more directions are free, then lets the first row
tilt and leave task variation for eq. (9) to keep more rows
(``benchmarks/row_objective.py``). The paper's experiments all have S = Q − 1.
``objective="auto"`` (the default) fits the rows with eq. (7) where the data show
S ≥ Q − 1: the task variation ũ_ts^⊥ lies in the row space of A(x), and where it moves
along all directions but one at each state (:func:`~cclearn._step2.task_span_rank`, a
lower bound on S) one run with eq. (7)'s rows is enough. Otherwise it runs Algorithm 1
with rows of eq. (9) and with rows of eq. (7), and returns eq. (9)'s where eq. (7)'s
found another S and eq. (9)'s leave two or more directions free (S < Q − 1), no fewer
than that bound; else eq. (7)'s (:func:`_keeps_eq_9_rows`). Where both find the same S,
eq. (7)'s rows are the more precise: ũ_ts^⊥ is in the row space only up to its smooth
part, so the task terms pull a row that turns with x a little off. One run is also
enough for constant kinds, Q = 2, data without ũ_ts, and a fixed S (eq. (9) below Q − 1,
where eq. (7)'s rows on step 1's components tilt; eq. (7) from Q − 1 on):
:meth:`ConstraintModel._fit_rows`. The bound counts an error direction of a shrunken
ũ_ns as task motion (planes in R^5 with S = 1); where the two runs found different S,
``ProjectionLearner`` therefore lets its refinement choose (``row_counts_``), above a
floor of the directions that carry much of the task variation (``STRONG_TASK_SHARE``),
which no error of step 1 was measured to carry. Where eq.
(7)'s rows are returned they are the model of ``objective="ns"``, bit for bit, so the
paper's experiments (all with S = Q − 1) fit as the paper's Algorithm 1 does.

Large data: above :data:`FIT_SAMPLES` rows, Algorithm 1 runs on a random
:data:`FIT_SAMPLES` of them (drawn from ``random_state``). The constraint has few
parameters (S(n_task − 1) for Λ, S(Q − 1) per basis function for a state-dependent Ã),
which that many rows determine many times over, while every iteration costs time linear in
the rows; smaller data are used whole, as before.

Code map: ``ConstraintModel._algorithm_1`` is the loop of Algorithm 1 (its docstring maps
its lines to the paper's); ``_VectorFit`` fits one vector; ``_RankRule`` keeps or stops;
what differs between the kinds (features, starts, unit-vector construction, number of
angles, Jacobian) is the kind object of :mod:`cclearn._kinds`.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.utils.validation import check_is_fitted

from ._base import ActionEstimator
from ._kinds import ConstraintKind, Design, make_kind
from ._noise_check import (
    task_contrasts,
    warn_if_rows_beyond_task_span,
    warn_if_task_variation_within_noise,
)
from ._objectives import OBJECTIVES, objective_terms, vector_residuals
from ._optimize import (
    LMResult,
    StructuredResiduals,
    minimise,
    screen_and_refine,
    summarise_reasons,
)
from ._step2 import (
    KINDS,
    ConstraintPredictions,
    check_common_params,
    check_components,
    task_span_rank,
    task_span_spectrum,
    varying_task_part,
    warn_if_unidentifiable,
)
from ._threads import single_threaded_blas, thread_map
from ._validation import (
    check_choice,
    check_n_jobs,
    check_nonnegative_int,
    check_positive_int,
    make_rng,
)

__all__ = ["ConstraintModel", "FIT_SAMPLES", "KINDS", "ROW_OBJECTIVES"]

#: Choices of ``ConstraintModel(objective=...)``: eqs. (7), (8), (9), or "auto" (module notes).
ROW_OBJECTIVES = (*OBJECTIVES, "auto")

#: Above this many rows Algorithm 1 runs on a random subset of this size (module notes).
FIT_SAMPLES = 20_000


@dataclass
class _RankRule:
    """Line 4 of Algorithm 1: whether the s-th vector is kept (see the module notes).

    With a task part (``strict``), a vector must lower the rank objective by more than
    ``tol`` × ``unit`` = tol × Σ‖ũ_ts^⊥‖²; otherwise (b = 0, kind ``"selection"``, or
    the one-term objectives of Fig. 4) it may raise it by at most tol × the energy.
    """

    objective: str
    tol: float
    strict: bool
    unit: float

    def stops(self, change: float) -> bool:
        """True when a vector that changes the rank objective by ``change`` is rejected."""
        return change >= -self.tol * self.unit if self.strict else change > self.tol * self.unit

    def describe(self) -> str:
        if self.strict:
            return (
                f"a vector is kept while it lowers {self.objective!r} by more than "
                f"{self.tol * self.unit:.4g} (tol x the task variation)"
            )
        return (
            f"a vector is kept while {self.objective!r} rises by at most "
            f"{self.tol * self.unit:.4g} (tol x the energy)"
        )


@dataclass
class _Vector:
    """One fitted constraint vector: its angle weights W_s (n_angles, n_features), frame R_s
    (or the basis B of the free task directions), new row of Λ (selection, else None),
    values α_s(x_n) (n, Q), and the iterations and last stopping reason of its fits."""

    weights: NDArray[np.float64]
    frame: NDArray[np.float64]
    row: NDArray[np.float64] | None
    alpha: NDArray[np.float64]
    n_iter: int
    reason: str | None


def _take(array: NDArray | None, rows) -> NDArray | None:
    return None if array is None else array[rows]


def _keeps_eq_9_rows(kept_ns: int, kept_combined: int, lower: int, pinned: int) -> bool:
    """Whether ``objective="auto"`` returns the rows of eq. (9) after both runs.

    Parameters
    ----------
    kept_ns, kept_combined : int
        S found with the rows of eq. (7) and with those of eq. (9).
    lower : int
        The lower bound on S from the task variation (:func:`task_span_rank`).
    pinned : int
        Q − 1, the S at which eq. (7) pins the rows.

    Eq. (9)'s rows are returned where eq. (7)'s found another S, eq. (9)'s leave two or
    more directions free, and they are no fewer than the bound; else eq. (7)'s, the more
    precise where both agree on S (ũ_ts^⊥ is in the row space only up to its smooth part,
    so eq. (9)'s task terms pull a row that turns with x a little off). The bound holds
    whatever S eq. (7)'s rows found. Where they leave one free direction it refuses eq.
    (9)'s under-count of a weak task direction (planes in R^7 with S = 6 kept 4). Where
    they leave more, it refuses eq. (9)'s rows on the 7-joint arm's three position rows
    (shares 1.5 %, 13 % and 86 %, bound 3; eq. (9)'s two rows had test NPPE 1.1 against
    0.17 for eq. (7)'s five, ``benchmarks/lwr_alpha_objective.py``), at the cost of
    planes in R^5 with S = 1, where step 1's error can pass the threshold as a fourth
    direction (0.58 %); there ``ProjectionLearner``'s refinement chooses S between the
    runs (:func:`cclearn._projection._rows_to_arbitrate`).
    """
    return kept_combined != kept_ns and lower <= kept_combined < pinned


def _vector_problem(vector_map, features, U_ns, W_ts, objective, weights):
    """``evaluate`` of :func:`~cclearn._optimize.minimise` for one vector: its residuals
    under ``objective`` (eqs. (7)–(9), one vector's terms) and their factored Jacobian."""
    alpha = vector_map(features @ weights.T)[0]
    return StructuredResiduals(*vector_residuals(alpha, U_ns, W_ts, objective))


class _VectorFit:
    """Lines 3 and 6 of Algorithm 1: fit α_s orthogonal to the vectors before it.

    The vector is α_n = normalise(N_prev,n R â(θ_n)), â the unit vector of eq. (11) and R
    a fixed rotation taking the start direction to â(π/2, …, π/2), a quarter turn from
    every singularity of the angles; for ``"selection"`` the new row of Λ is B â(θ) with
    B a basis of the task-space directions left by the earlier rows, and α_n spans the
    new row of Λ J_n (the kind builds both, :meth:`ConstraintKind.vector_map`). Its starts
    come from the kind; they are screened on a subset and the best refined
    (:func:`~cclearn._optimize.screen_and_refine`), or each fitted on all rows.
    """

    def __init__(
        self, kind: ConstraintKind, design: Design, previous, rows, U_ns, U_ts, objective, floor
    ):
        self.kind, self.design, self.previous, self.rows = kind, design, previous, rows
        self.U_ns, self.objective, self.floor = U_ns, objective, floor
        # the task part not yet explained by the earlier vectors, Ñ_{s−1} ũ_ts
        self.W_ts = None
        if U_ts is not None:
            along = np.einsum("nsq,nq->ns", previous, U_ts)
            self.W_ts = U_ts - np.einsum("nsq,ns->nq", previous, along)
        self.free = kind.free_directions(previous, rows)
        n_angles = kind.n_angles(self.free, U_ns.shape[1])
        self.start = kind.start_weights(n_angles, design.features.shape[1])

    def vector_map(self, frame, rows=slice(None)) -> Callable:
        """θ → (Direction, new row of Λ) on the samples ``rows``."""
        return self.kind.vector_map(
            frame, self.previous[rows], self.rows, _take(self.design.jacobians, rows)
        )

    def problem(self, start_direction, rows=slice(None)):
        """The residual problem of :func:`~cclearn._optimize.screen_and_refine`."""
        frame = self.kind.frame(self.free, start_direction)
        features = self.design.features[rows]
        evaluate = functools.partial(
            _vector_problem,
            self.vector_map(frame, rows),
            features,
            self.U_ns[rows],
            _take(self.W_ts, rows),
            self.objective,
        )
        return evaluate, features, self.start

    def rank_value(self, result: LMResult, start_direction) -> float:
        """Eq. (9) for this vector (kinds that rank their starts, with a task part; else
        the fit's own cost): eq. (7) has a whole subspace of minimisers wherever ũ_ns
        misses a free direction, and among them the one that explains the task variation
        best is kept. (For state-dependent rows the varying part of ũ_ts is not confined
        to their span, so there the fit's cost decides.)"""
        if self.W_ts is None or not self.kind.ranks_starts:
            return result.cost
        vector_map = self.vector_map(self.kind.frame(self.free, start_direction))
        alpha = vector_map(self.design.features @ result.weights.T, derivative=False)[0]
        residuals, _ = vector_residuals(alpha, self.U_ns, self.W_ts, "combined")
        return float(np.sum(residuals**2))

    def run(self, n_restarts, screen_iter: int, max_iter: int, rng, n_jobs=None) -> _Vector:
        """Fit the vector from the kind's starts (in ``n_jobs`` threads, see
        :func:`~cclearn._threads.thread_map`) and return it with its iterations."""
        starts = self.kind.vector_starts(
            self.free, self.U_ns, self.W_ts, self.objective, n_restarts, rng
        )
        if self.free.shape[1] == 1:  # one direction left: fixed up to sign, nothing to fit
            return self._vector(starts[0], self.start, 0, None)
        if self.kind.screens_starts and len(starts) > 1:
            screened = screen_and_refine(
                starts,
                self.problem,
                len(self.U_ns),
                rng,
                screen_iter=screen_iter,
                refine_iter=max_iter,
                cost_floor=self.floor,
                n_jobs=n_jobs,
            )
            result = screened.result
            return self._vector(starts[screened.index], result.weights, screened.n_iter, result)
        fits = thread_map(
            lambda start: minimise(*self.problem(start), max_iter=max_iter, cost_floor=self.floor),
            starts,
            n_jobs,
        )
        best = min(range(len(starts)), key=lambda i: self.rank_value(fits[i], starts[i]))
        n_iter = sum(fit.n_iter for fit in fits)
        return self._vector(starts[best], fits[best].weights, n_iter, fits[-1])

    def _vector(self, start_direction, weights, n_iter, last: LMResult | None) -> _Vector:
        frame = self.kind.frame(self.free, start_direction)
        alpha, row = self.vector_map(frame)(self.design.features @ weights.T, derivative=False)
        reason = None if last is None else last.reason
        return _Vector(weights, frame, row, alpha.alpha, n_iter, reason)


class ConstraintModel(ConstraintPredictions, ActionEstimator):
    """Learn Ã(x) and Ñ(x) = I − Ã⁺Ã one constraint vector at a time (Algorithm 1).

    Parameters
    ----------
    kind : {"state_dependent", "state_independent", "selection", "vector_field"}, \
default="state_dependent"
        ``"state_independent"``: a constant Ã with orthonormal rows.
        ``"state_dependent"``: rows α̂_s(x) with angles θ_s(x) = W_s β(x) (paper §3.4).
        ``"selection"``: Ã(x) = Λ J(x) for the given ``jacobian``, Λ with orthonormal rows
        in task space (paper eq. (10) ``learn-lambda``).
        ``"vector_field"`` (not in the paper): rows α_s(x) ∝ W_s β(x) ∈ R^Q, a field in
        action space, orthonormalised in turn. Angles cannot follow a normal that turns
        all the way round (a sphere's: :func:`~cclearn._kinds.field_direction`); a field
        can, and with ``linear_features`` holds the sphere's normal exactly.
    n_basis : int, default=16
        Radial basis functions for ``"state_dependent"`` and ``"vector_field"`` (ignored
        otherwise).
    objective : {"auto", "ns", "ts", "combined"}, default="auto"
        Objective used to fit each vector: eq. (7) ``learn-n-uns`` (the paper's choice in
        Algorithm 1), eq. (8) ``learn-n-uts``, or their sum eq. (9) ``learn-n-with-tasks``.
        ``"auto"`` (not in the paper): eq. (9) where eq. (7) cannot pin rows that turn
        with x (S < Q − 1), eq. (7) where it can (see the module notes); the one used is
        ``row_objective_``. Where eq. (7) is used, the model is that of ``"ns"``, bit for
        bit: on the paper's experiments (S = Q − 1) the two agree.
    rank_objective : {"ns", "ts", "combined"}, default="combined"
        Objective whose increase stops Algorithm 1 (the paper's: eq. (9) ``learn-n-with-tasks``).
        ``"ns"`` alone tends to stop too early and ``"ts"`` alone never stops; both are
        offered to show why (paper Fig. 4), not for use.
    n_constraints : int or None, default=None
        Fix S instead of choosing it.
    tol : float, default=1e-2
        With ``U_ts`` (kinds ``state_*``, rank objective ``"combined"``): a vector is kept
        only if it lowers the rank objective by more than ``tol`` × Σ‖ũ_ts^⊥‖², the task
        variation (see the module notes). Otherwise a vector is kept while the rank
        objective grows by at most ``tol`` times the total energy Σ‖ũ_ns‖² + Σ‖ũ_ts‖²;
        data with b = 0 need ``tol`` above the share of noise energy along one direction.
    jacobian : callable or None, default=None
        For ``"selection"``: maps states (n, n_state) to Jacobians (n, n_task, n_action).
    linear_features : bool, default=False
        Append x to β(x) for ``"state_dependent"`` and ``"vector_field"``.
    width_scale : float, default=1.0
        Kernel width as a multiple of the mean distance between centres.
    n_restarts : int, default=1
        Random constant directions tried per vector besides the principal ones.
    screen_iter : int, default=10
        Levenberg–Marquardt iterations per start (state-dependent kind) before the best
        is refined.
    max_iter : int, default=50
        Cap on iterations of each final fit.
    random_state : int, RandomState instance or None, default=None
    n_jobs : int or None, default=None
        Threads for the starts of each vector, fitted independently of one another (their
        screening, or their fits where they are not screened). None is one thread, −1
        every CPU (:func:`~cclearn._threads.thread_count`). The fitted model is the same,
        bit for bit, for every value.

    Attributes
    ----------
    n_constraints_ : int
        S, the number of constraint vectors kept.
    weights_ : ndarray of shape (S, d - 1, n_features)
        W_s, the angle weights of each vector (n_features = 1 for constant kinds; for
        ``"selection"`` row s of Λ uses the first d − s − 1 rows, the rest are zero).
    frames_ : ndarray of shape (S, d, d)
        Fixed rotations R_s (vector s is normalise(N_prev R_s â(θ_s(x))), d = n_action),
        or for ``"selection"`` the bases of the free task-space directions (d = n_task,
        padded with zeros). Each fit starts at angles (π/2, …), a quarter turn away from
        every singularity of eq. (11) ``alpha-representation``.
    selection_ : ndarray of shape (S, n_task)
        Λ, for ``kind="selection"`` only.
    rank_trace_ : dict of str to ndarray of shape (n_tried + 1,)
        Values of ``"ns"``, ``"ts"`` and ``"combined"`` objectives for S = 0, 1, … tried;
        the last entry is the rejected vector unless S reached its maximum or was fixed.
    rank_scale_ : float
        The unit of ``tol``: Σ‖ũ_ts^⊥‖² under the task-variation rule, else
        Σ‖ũ_ns‖² + Σ‖ũ_ts‖². The ``"ts"`` entries of ``rank_trace_`` use ũ_ts^⊥ too.
    rank_rule_ : str
        The rule that chose S, in words.
    identifiability_ : str or None
        The reason of an :class:`~cclearn.IdentifiabilityWarning` raised by the fit
        (``"no task part"``, ``"task part fixed by the state"`` or ``"rows within the
        noise"``: no row carries twice the task variation left per free direction,
        :mod:`cclearn._noise_check`; on a constraint that
        ``ProjectionLearner(refine="rank")`` chose S for, also ``"rank rule
        undecided"`` or ``"rows within the noise"``; on any constraint a
        ``ProjectionLearner`` chose S for, also ``"no null space left"``:
        :mod:`cclearn._noise_check`), else None. The first reason raised is recorded.
    task_contrasts_ : ndarray of shape (S,) or None
        Where Algorithm 1 chose S under the task-variation rule: each kept row's task
        variation over that left per free direction of Ñ (about 1 for a row of noise;
        empty for S = 0 or S = Q; :func:`cclearn._noise_check.task_contrasts`), else None.
    row_objective_ : {"ns", "ts", "combined"}
        The objective the returned rows were fitted with (``objective`` unless it is
        ``"auto"``).
    task_span_ : ndarray of shape (Q,) or None
        Where ``objective="auto"`` asked the task variation for a lower bound on S: how it
        spreads over the local directions, weakest first, as shares of the whole
        (:func:`~cclearn._step2.task_span_spectrum`; the bound is
        :func:`~cclearn._step2.task_span_rank` of it), else None.
    row_counts_ : dict of str to int, or None
        Where ``objective="auto"`` ran Algorithm 1 with both row objectives: the S each
        found (``{"ns": …, "combined": …}``; :meth:`_fit_rows`), else None. Where they
        differ, ``ProjectionLearner`` asks the refinement which is right
        (:func:`cclearn._projection._rows_to_arbitrate`).
    n_iter_ : int
        Levenberg–Marquardt iterations run in the whole fit (every start and vector, and
        every run of Algorithm 1 under ``objective="auto"``).
    stop_reason_ : str
        Why the final fits of the vectors tried stopped (see
        :func:`~cclearn._optimize.summarise_reasons`): ``"max_iter"`` if any of them hit
        the cap, else the convergence test that stopped most of them; ``"none"`` when no
        iterative fit was needed.
    basis_ : RadialBasis or None
        Fitted basis (``"state_dependent"`` only).
    n_features_in_ : int
    n_action_ : int
    feature_names_in_ : ndarray of str objects of shape (n_features_in_,)
        Names of the state columns, when X was a table with string column names (a
        DataFrame); a table given later is put into this order (:mod:`cclearn._base`).
    action_names_ : ndarray of str objects of shape (n_action_,)
        Names of the action columns, when the actions were such a table.
    n_task_ : int
        Rows of the Jacobian (``"selection"`` only; else equal to n_action).

    References
    ----------
    .. [1] Lin and Howard, "Learning null space projections in operational space
       formulation", 2016, §3 and Algorithm 1.
    .. [2] Lin, Howard and Vijayakumar, "Learning null space projections", ICRA 2015,
       doi:10.1109/ICRA.2015.7139551.
    """

    def __init__(
        self,
        kind: str = "state_dependent",
        n_basis: int = 16,
        *,
        objective: str = "auto",
        rank_objective: str = "combined",
        n_constraints: int | None = None,
        tol: float = 1e-2,
        jacobian: Callable[[NDArray[np.float64]], ArrayLike] | None = None,
        linear_features: bool = False,
        width_scale: float = 1.0,
        n_restarts: int = 1,
        screen_iter: int = 10,
        max_iter: int = 50,
        random_state=None,
        n_jobs: int | None = None,
    ):
        self.kind = kind
        self.n_basis = n_basis
        self.objective = objective
        self.rank_objective = rank_objective
        self.n_constraints = n_constraints
        self.tol = tol
        self.jacobian = jacobian
        self.linear_features = linear_features
        self.width_scale = width_scale
        self.n_restarts = n_restarts
        self.screen_iter = screen_iter
        self.max_iter = max_iter
        self.random_state = random_state
        self.n_jobs = n_jobs

    # ----------------------------------------------------------------- validation
    def _check_params(self) -> None:
        check_common_params(self, KINDS)
        check_choice(self.objective, "objective", ROW_OBJECTIVES)
        check_choice(self.rank_objective, "rank_objective", OBJECTIVES)
        check_nonnegative_int(self.n_restarts, "n_restarts")
        check_positive_int(self.screen_iter, "screen_iter")
        check_positive_int(self.max_iter, "max_iter")
        check_n_jobs(self.n_jobs)

    # ------------------------------------------------------------------ fitting
    def fit(self, X: ArrayLike, U_ns: ArrayLike, U_ts: ArrayLike | None = None) -> ConstraintModel:
        """Fit the constraint vectors and choose their number.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)
        U_ns : array-like of shape (n_samples, n_action)
            Null-space components ũ_ns (learnt, or true when known).
        U_ts : array-like of shape (n_samples, n_action), optional
            Task-space components ũ_ts = u − ũ_ns. Without it the task terms are zero
            (as for data with b = 0) and objectives ``"ts"`` are unavailable.

        Returns
        -------
        self
        """
        self._check_params()
        self._record_names(X, U_ns=U_ns, U_ts=U_ts)
        X, U_ns, U_ts, energy_ns, energy_ts = check_components(X, U_ns, U_ts)
        if U_ts is None:
            for name in ("objective", "rank_objective"):
                if getattr(self, name) == "ts":
                    raise ValueError(f"{name}='ts' needs U_ts; got U_ts=None.")
        rng = make_rng(self.random_state)
        if X.shape[0] > FIT_SAMPLES:  # see the module notes: large data
            subset = np.sort(rng.choice(X.shape[0], FIT_SAMPLES, replace=False))
            X, U_ns = X[subset], U_ns[subset]
            U_ts = None if U_ts is None else U_ts[subset]
            energy_ns = float(np.sum(U_ns**2))
            energy_ts = 0.0 if U_ts is None else float(np.sum(U_ts**2))
        kind = make_kind(self)
        design = kind.fit_design(X, U_ns.shape[1], rng)
        max_constraints = min(design.n_task, U_ns.shape[1])
        if self.n_constraints is not None and self.n_constraints > max_constraints:
            raise ValueError(
                f"n_constraints must be at most {max_constraints} here; got {self.n_constraints}."
            )
        # the task terms use the part of ũ_ts that varies between demonstrations at the
        # same state (see the module notes); without U_ts they are zero
        variation = varying_task_part(kind, X, U_ts, design.features, rng)
        strict = U_ts is not None and kind.splits_task_part and self.rank_objective == "combined"
        unit = float(np.sum(variation**2)) if strict else energy_ns + energy_ts
        rule = _RankRule(self.rank_objective, self.tol, strict, unit)
        n_tries = max_constraints if self.n_constraints is None else self.n_constraints
        kept, tried, terms, fitted = self._fit_rows(
            kind, design, U_ns, variation, rule, n_tries, rng
        )

        self._store_vectors(kind, design, kept)
        self.rank_trace_ = {name: np.array([t[name] for t in terms]) for name in OBJECTIVES}
        self.rank_scale_ = unit
        self.rank_rule_ = rule.describe()
        self.identifiability_ = None
        self.task_contrasts_ = None
        if self.n_constraints is None and strict:
            first_row = tried[0].alpha if tried else None
            self.identifiability_ = warn_if_unidentifiable(
                U_ns + U_ts, float(np.sum(variation**2)), first_row, float(self.tol)
            )
            # eq. (9) kept each row for its task variation: does any stand out of the
            # noise, which varies in every direction alike (cclearn._noise_check)
            self.task_contrasts_ = np.zeros(0)
            if kept:
                rows = np.stack([vector.alpha for vector in kept], axis=1)
                self.task_contrasts_ = task_contrasts(rows, variation)
            if self.identifiability_ is None:
                self.identifiability_ = warn_if_task_variation_within_noise(
                    self.task_contrasts_, stacklevel=2
                )
            if self.identifiability_ is None:  # more rows than the task variation shows
                self.identifiability_ = warn_if_rows_beyond_task_span(
                    len(kept), self.task_span_, stacklevel=2
                )
        self.n_iter_ = sum(vector.n_iter for vector in fitted)
        self.stop_reason_ = summarise_reasons([v.reason for v in fitted if v.reason is not None])
        self.n_features_in_ = X.shape[1]
        self.n_action_ = U_ns.shape[1]
        self.n_task_ = design.n_task
        return self

    def _fit_rows(self, kind, design, U_ns, U_ts, rule, n_tries, rng):
        """Algorithm 1 on the row objective, which ``objective="auto"`` chooses here.

        Returns
        -------
        kept, tried, terms
            Those of :meth:`_algorithm_1` for the returned rows.
        fitted : list of _Vector
            Every vector fitted in the runs made (one run, or two under ``"auto"``).
        """
        pinned = U_ns.shape[1] - 1  # S with one free direction left: eq. (7) pins the rows
        self.task_span_ = None
        self.row_counts_ = None
        objective = self._one_run_objective(kind, U_ts, pinned)
        if objective is None:
            self.task_span_ = task_span_spectrum(U_ts, design.features)
            lower = task_span_rank(self.task_span_)
            if lower >= pinned:
                # the task variation moves along all directions but one: S >= Q - 1 from
                # the data alone, and eq. (7) pins the rows (one run, the default's)
                objective = "ns"
        if objective is not None:
            self.row_objective_ = objective
            kept, tried, terms = self._algorithm_1(
                kind, design, U_ns, U_ts, rule, n_tries, rng, objective
            )
            return kept, tried, terms, tried
        # rows of eq. (9) first, on a copy of the generator; the rows of eq. (7) are fitted
        # from the generator as the default fits them (the same model, bit for bit)
        first = copy.deepcopy(rng)
        by_combined = self._algorithm_1(kind, design, U_ns, U_ts, rule, n_tries, first, "combined")
        by_ns = self._algorithm_1(kind, design, U_ns, U_ts, rule, n_tries, rng, "ns")
        fitted = by_combined[1] + by_ns[1]
        self.row_counts_ = {"ns": len(by_ns[0]), "combined": len(by_combined[0])}
        # the generator ends as the kept run left it
        if _keeps_eq_9_rows(len(by_ns[0]), len(by_combined[0]), lower, pinned):
            self.row_objective_ = "combined"
            rng.bit_generator.state = first.bit_generator.state
            return (*by_combined, fitted)
        self.row_objective_ = "ns"
        return (*by_ns, fitted)

    def _one_run_objective(self, kind, U_ts, pinned: int) -> str | None:
        """The row objective where one run of Algorithm 1 settles it; None where
        ``objective="auto"`` needs the run on eq. (9) to decide (module notes)."""
        if self.objective != "auto":
            return self.objective
        if U_ts is None or not kind.rows_turn or pinned <= 1:
            return "ns"  # no task terms, or rows that eq. (7) pins
        if self.n_constraints is not None:
            return "ns" if self.n_constraints >= pinned else "combined"
        return None

    def _algorithm_1(self, kind, design, U_ns, U_ts, rule, n_tries, rng, objective):
        """Algorithm 1 of the paper: fit vectors one at a time while eq. (9) says keep.

        ======================================================  ===========================
        Algorithm 1 (paper)                                     here
        ======================================================  ===========================
        2: Ã ← ∅, s ← 1                                         ``previous``: no rows yet
        3: learn α_1 by minimising eq. (7)                      first ``_VectorFit.run``
        4: while adding α_s does not increase eq. (9)           ``rule.stops(change)``
        5:   Ã ← [α_1 … α_s]ᵀ, s ← s + 1                         ``previous`` += α_s
        6:   learn α_s by eq. (7), α_s ⟂ α_j for all j < s       next ``_VectorFit.run``
        8: return Ã                                             ``kept``
        ======================================================  ===========================

        Each vector is fitted on ``objective`` (eq. (7) by default, as in the paper) and
        kept by ``rule`` on the rank objective (eq. (9) by default), with its tolerance
        (:class:`_RankRule`); ``U_ts`` here is the task variation ũ_ts^⊥ of the module
        notes. With a fixed ``n_constraints`` every vector tried is kept.

        Returns
        -------
        kept : list of _Vector
        tried : list of _Vector
            Every vector fitted, the rejected last one included.
        terms : list of dict
            Eqs. (7), (8), (9) with 0, 1, … of the tried vectors (:func:`objective_terms`).
        """
        previous = np.zeros((len(U_ns), 0, U_ns.shape[1]))  # line 2
        rows = np.zeros((0, design.n_task))
        kept, tried, terms = [], [], [objective_terms(previous, U_ns, U_ts)]
        for _ in range(n_tries):
            with single_threaded_blas():  # lines 3 and 6
                fit = _VectorFit(
                    kind, design, previous, rows, U_ns, U_ts, objective, 1e-20 * rule.unit
                )
                vector = fit.run(
                    self.n_restarts, self.screen_iter, self.max_iter, rng, self.n_jobs
                )
            tried.append(vector)
            candidate = np.concatenate([previous, vector.alpha[:, None, :]], axis=1)
            terms.append(objective_terms(candidate, U_ns, U_ts))
            change = terms[-1][rule.objective] - terms[-2][rule.objective]
            if self.n_constraints is None and rule.stops(change):  # line 4
                break
            previous = candidate  # line 5
            kept.append(vector)
            if vector.row is not None:
                rows = np.vstack([rows, vector.row])
        return kept, tried, terms

    def _store_vectors(self, kind: ConstraintKind, design: Design, vectors) -> None:
        """``weights_``, ``frames_``, ``n_constraints_``, ``basis_`` and the kind's own."""
        size = design.n_task
        # vector s has size − s − 1 angles (selection) and a frame of size − s columns;
        # both are stored padded with zeros to a common shape
        n_rows = kind.weight_rows(size)
        self.weights_ = np.zeros((len(vectors), n_rows, design.features.shape[1]))
        self.frames_ = np.zeros((len(vectors), size, size))
        for s, vector in enumerate(vectors):
            self.weights_[s, : vector.weights.shape[0]] = vector.weights
            self.frames_[s, :, : vector.frame.shape[1]] = vector.frame
        self.n_constraints_ = len(vectors)
        self.basis_ = design.basis
        rows = np.array([v.row for v in vectors if v.row is not None]).reshape(-1, design.n_task)
        for name, value in kind.fitted_attributes(rows).items():
            setattr(self, name, value)

    # --------------------------------------------------------------- prediction
    def _rows(self, X: ArrayLike) -> NDArray[np.float64]:
        """Orthonormal constraint vectors α̂_1 … α̂_S at each state, shape (n, S, Q)."""
        check_is_fitted(self, "n_constraints_")
        X = self._check_columns(X, "X")
        if self.n_constraints_ == 0:
            return np.zeros((X.shape[0], 0, self.n_action_))
        kind = make_kind(self)
        design = kind.design_at(X, self.basis_, self.n_action_, self.n_task_)
        selection = getattr(self, "selection_", None)
        return kind.fitted_rows(design, self.weights_, self.frames_, selection)

    # -------------------------------------------------------------- persistence
    def _persist_state(self, prefix: str, arrays: dict) -> dict:
        """Arrays into ``arrays`` (keys under ``prefix``); the JSON-able rest returned."""
        from ._basis_state import basis_state  # here, so that saving stays in one block

        arrays[prefix + "weights"] = self.weights_
        arrays[prefix + "frames"] = self.frames_
        if self.kind == "selection":
            arrays[prefix + "selection"] = self.selection_
        for name, values in self.rank_trace_.items():
            arrays[prefix + "rank_trace/" + name] = values
        if self.task_contrasts_ is not None:
            arrays[prefix + "task_contrasts"] = self.task_contrasts_
        if self.task_span_ is not None:
            arrays[prefix + "task_span"] = self.task_span_
        return {
            "basis": basis_state(self.basis_, prefix + "basis/", arrays),
            "scalars": {
                "n_constraints_": self.n_constraints_,
                "rank_scale_": self.rank_scale_,
                "rank_rule_": self.rank_rule_,
                "identifiability_": self.identifiability_,
                "row_objective_": self.row_objective_,
                "row_counts_": self.row_counts_,
                "n_iter_": self.n_iter_,
                "stop_reason_": self.stop_reason_,
                "n_features_in_": self.n_features_in_,
                "n_action_": self.n_action_,
                "n_task_": self.n_task_,
            },
        }

    def _restore_state(self, meta: dict, prefix: str, arrays: dict, jacobian) -> None:
        """Set the arrays saved by :meth:`_persist_state` back (scalars are already set)."""
        from ._basis_state import basis_from_state

        self.weights_ = arrays[prefix + "weights"]
        self.frames_ = arrays[prefix + "frames"]
        if self.kind == "selection":
            self.selection_ = arrays[prefix + "selection"]
        self.rank_trace_ = {
            name: arrays[prefix + "rank_trace/" + name] for name in ("ns", "ts", "combined")
        }
        # absent from files of versions before it, and where the fit did not weigh rows
        self.task_contrasts_ = arrays.get(prefix + "task_contrasts")
        self.task_span_ = arrays.get(prefix + "task_span")  # absent where none was asked
        if not hasattr(self, "row_objective_"):  # files of versions before it, which had
            # no "auto" (a file from before ``objective`` itself gets the default "auto"
            # here, and its rows were fitted with eq. (7))
            self.row_objective_ = "ns" if self.objective == "auto" else self.objective
        if not hasattr(self, "row_counts_"):  # files of versions before it
            self.row_counts_ = None
        self.basis_ = basis_from_state(meta["basis"], prefix + "basis/", arrays)
