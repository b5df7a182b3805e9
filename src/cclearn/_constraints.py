"""Step 2: learn the constraint matrix Ã(x), the projection Ñ(x) and the number of
constraints S from null-space and task-space components (paper §3.2–3.4, Algorithm 1).

Notation (paper → code)
-----------------------
x_n                 ``X[n]``                 state
ũ_ns,n, ũ_ts,n      ``U_ns[n]``, ``U_ts[n]`` null-space / task-space parts of u_n
α̂_s(x)              row s of ``predict_constraint`` (kinds ``state_*``)
θ_s(x) = W_s β(x)   ``weights_[s]``          angles of α̂_s (eq. ``alpha-representation``)
Λ, J(x)             ``selection_``, ``jacobian(X)``   Ã(x) = Λ J(x) (eq. ``learn-lambda``)
Ñ(x) = I − Ã⁺Ã      ``predict_projection``
S                   ``n_constraints_``

Algorithm 1: vectors are fitted one at a time, each orthogonal to those before it, by
Levenberg–Marquardt on the chosen objective (eq. ``learn-n-uns`` by default, as in the
paper); the s-th vector is kept only if it lowers eq. ``learn-n-with-tasks`` by more than
``tol`` × Σ‖ũ_ts^⊥‖², where ũ_ts^⊥ = ũ_ts − Π_β ũ_ts is the part of ũ_ts that is not a
function of the state (it varies between demonstrations through the same states) and
replaces ũ_ts in the task terms. Only that part tells a constraint from null-space motion:
with two or more free directions eq. ``learn-uns`` is solved exactly by every
ũ = P(x) u_ns (P a projection onto part of the null space), and the smooth rest of u_ns
then sits in ũ_ts, where on raw ũ_ts it made the paper's rule add spurious vectors. Kind
``"selection"``, data without ũ_ts (b = 0) and the one-term rank objectives keep the rule
"grows by at most ``tol`` × Σ‖ũ_ns‖² + Σ‖ũ_ts‖²". When the varying part is negligible an
:class:`~cclearn.IdentifiabilityWarning` names the reason.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.utils.validation import check_is_fitted

from ._base import ActionEstimator
from ._basis import RadialBasis
from ._directions import (
    Direction,
    chart_towards,
    complement_basis,
    framed_direction,
    orthogonalise,
    selection_rows,
)
from ._hypersphere import unit_vector, unit_vector_jacobian
from ._null_space import _screening_subset
from ._objectives import OBJECTIVES, objective_terms, vector_residuals
from ._optimize import (
    LMResult,
    StructuredResiduals,
    minimise,
    single_threaded_blas,
    summarise_reasons,
)
from ._step2 import (
    KINDS,
    ConstraintPredictions,
    call_jacobian,
    check_common_params,
    check_components,
    varying_task_part,
    warn_if_unidentifiable,
)
from ._validation import (
    check_choice,
    check_matrix,
    check_nonnegative_int,
    check_positive_int,
    make_rng,
)

__all__ = ["ConstraintModel", "KINDS"]


def _charted_direction(theta, chart, previous, derivative: bool) -> Direction:
    """α_n = normalise(N_prev,n R â(θ_n)) with its derivative (constraint vectors in
    action space). The projection N_prev keeps α orthogonal to the earlier vectors; it is
    singular only where R â(θ_n) falls into their span, which the angles themselves
    control and the fit avoids (a fixed basis of the free directions would instead break
    wherever the earlier vectors swing into it)."""
    raw = unit_vector(theta) @ chart.T
    d_raw = np.einsum("qk,nkd->nqd", chart, unit_vector_jacobian(theta)) if derivative else None
    return orthogonalise(raw, d_raw, previous)


def _free_directions(projection: NDArray[np.float64], k: int) -> NDArray[np.float64]:
    """Orthonormal columns spanning the k leading eigenvectors of a (mean) projection."""
    _, vectors = np.linalg.eigh(projection)
    return vectors[:, ::-1][:, :k]


class ConstraintModel(ConstraintPredictions, ActionEstimator):
    """Learn Ã(x) and Ñ(x) = I − Ã⁺Ã one constraint vector at a time (Algorithm 1).

    Parameters
    ----------
    kind : {"state_dependent", "state_independent", "selection"}, default="state_dependent"
        ``"state_independent"``: a constant Ã with orthonormal rows.
        ``"state_dependent"``: rows α̂_s(x) with angles θ_s(x) = W_s β(x) (paper §3.4).
        ``"selection"``: Ã(x) = Λ J(x) for the given ``jacobian``, Λ with orthonormal rows
        in task space (paper eq. ``learn-lambda``).
    n_basis : int, default=16
        Radial basis functions for ``"state_dependent"`` (ignored otherwise).
    objective : {"ns", "ts", "combined"}, default="ns"
        Objective used to fit each vector: eq. ``learn-n-uns`` (the paper's choice in
        Algorithm 1), eq. ``learn-n-uts``, or their sum eq. ``learn-n-with-tasks``.
    rank_objective : {"ns", "ts", "combined"}, default="combined"
        Objective whose increase stops Algorithm 1 (the paper's: eq. ``learn-n-with-tasks``).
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
        Append x to β(x) for ``"state_dependent"``.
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
        every singularity of eq. ``alpha-representation``.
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
        (``"no task part"`` or ``"task part fixed by the state"``), else None.
    n_iter_ : int
        Levenberg–Marquardt iterations run in the whole fit (every start and vector).
    stop_reason_ : str
        Why the final fits of the vectors tried stopped (see
        :func:`~cclearn._optimize.summarise_reasons`): ``"max_iter"`` if any of them hit
        the cap, else the convergence test that stopped most of them; ``"none"`` when no
        iterative fit was needed.
    basis_ : RadialBasis or None
        Fitted basis (``"state_dependent"`` only).
    n_features_in_ : int
    n_action_ : int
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
        objective: str = "ns",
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

    # ----------------------------------------------------------------- validation
    def _check_params(self) -> None:
        check_common_params(self, KINDS)
        check_choice(self.objective, "objective", OBJECTIVES)
        check_choice(self.rank_objective, "rank_objective", OBJECTIVES)
        check_nonnegative_int(self.n_restarts, "n_restarts")
        check_positive_int(self.screen_iter, "screen_iter")
        check_positive_int(self.max_iter, "max_iter")

    def _jacobians(self, X: NDArray[np.float64], n_action: int, n_task: int | None):
        return call_jacobian(self.jacobian, X, n_action, n_task)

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
        X, U_ns, U_ts, energy_ns, energy_ts = check_components(X, U_ns, U_ts)
        n_action = U_ns.shape[1]
        if U_ts is None:
            for name in ("objective", "rank_objective"):
                if getattr(self, name) == "ts":
                    raise ValueError(f"{name}='ts' needs U_ts; got U_ts=None.")
        n_samples = X.shape[0]
        rng = make_rng(self.random_state)

        if self.kind == "state_dependent":
            if n_samples < self.n_basis:
                raise ValueError(
                    f"need at least as many samples as basis functions: got {n_samples} "
                    f"samples and n_basis={self.n_basis}."
                )
            basis = RadialBasis(
                self.n_basis, width_scale=self.width_scale, linear_features=self.linear_features
            ).fit(X, rng)
            features = basis.transform(X)
            self.basis_ = basis
        else:
            features = np.ones((n_samples, 1))
            self.basis_ = None
        if self.kind == "selection":
            jacobians = self._jacobians(X, n_action, None)
            n_task = jacobians.shape[1]
            max_constraints = min(n_task, n_action)
        else:
            jacobians, n_task, max_constraints = None, n_action, n_action
        if self.n_constraints is not None and self.n_constraints > max_constraints:
            raise ValueError(
                f"n_constraints must be at most {max_constraints} here; got {self.n_constraints}."
            )

        # the task terms use the part of ũ_ts that varies between demonstrations at the
        # same state (see the module notes); without U_ts they are zero
        # (``"selection"`` keeps raw ũ_ts and the tolerance rule: Λ J(x) is not a smooth
        # field that the split could be made in, and the arm's rule is unchanged)
        variation = varying_task_part(self, X, U_ts, features, rng)
        strict = (
            U_ts is not None and self.kind != "selection" and self.rank_objective == "combined"
        )
        if strict:
            unit = float(np.sum(variation**2))
        else:
            unit = energy_ns + energy_ts

        previous = np.zeros((n_samples, 0, n_action))
        rows = np.zeros((0, n_task))
        weights, frames, terms = [], [], [objective_terms(previous, U_ns, variation)]
        n_tries = max_constraints if self.n_constraints is None else self.n_constraints
        self._n_iter, self._reasons = 0, []
        first_row = None
        for _ in range(n_tries):
            with single_threaded_blas():
                theta, frame, row, alpha = self._fit_vector(
                    features, previous, rows, jacobians, U_ns, variation, rng, 1e-20 * unit
                )
            if first_row is None:
                first_row = alpha
            candidate = np.concatenate([previous, alpha[:, None, :]], axis=1)
            terms.append(objective_terms(candidate, U_ns, variation))
            change = terms[-1][self.rank_objective] - terms[-2][self.rank_objective]
            # with a task part: keep a_s only if it lowers eq. learn-n-with-tasks by more
            # than tol × Σ‖ũ_ts^⊥‖²; otherwise (b = 0, or the one-term objectives of
            # Fig. 4): while the objective grows by at most tol × its unit
            stop = change >= -self.tol * unit if strict else change > self.tol * unit
            if self.n_constraints is None and stop:
                break
            previous = candidate
            weights.append(theta)
            frames.append(frame)
            if row is not None:
                rows = np.vstack([rows, row])

        size = n_task if self.kind == "selection" else n_action
        # vector s has size − s − 1 angles and a frame of size − s columns; both are
        # stored padded with zeros to a common shape
        self.weights_ = np.zeros((len(weights), size - 1, features.shape[1]))
        self.frames_ = np.zeros((len(weights), size, size))
        for s, (w, frame) in enumerate(zip(weights, frames, strict=True)):
            self.weights_[s, : w.shape[0]] = w
            self.frames_[s, :, : frame.shape[1]] = frame
        self.n_constraints_ = len(weights)
        if self.kind == "selection":
            self.selection_ = rows
        self.rank_trace_ = {name: np.array([t[name] for t in terms]) for name in OBJECTIVES}
        self.rank_scale_ = unit
        self.rank_rule_ = (
            f"a vector is kept while it lowers {self.rank_objective!r} by more than "
            f"{self.tol * unit:.4g} (tol x the task variation)"
            if strict
            else f"a vector is kept while {self.rank_objective!r} rises by at most "
            f"{self.tol * unit:.4g} (tol x the energy)"
        )
        self.identifiability_ = None
        if self.n_constraints is None and strict:
            self.identifiability_ = warn_if_unidentifiable(
                U_ns + U_ts, float(np.sum(variation**2)), first_row, float(self.tol)
            )
        self.n_iter_ = self._n_iter
        self.stop_reason_ = summarise_reasons(self._reasons)
        del self._n_iter, self._reasons
        self.n_features_in_ = X.shape[1]
        self.n_action_ = n_action
        self.n_task_ = n_task
        return self

    def _fit_vector(self, features, previous, rows, jacobians, U_ns, U_ts, rng, floor):
        """Fit one constraint vector orthogonal to those before it.

        The vector is α_n = normalise(N_prev,n R â(θ_n)), â the unit vector of eq.
        ``alpha-representation`` and R a fixed rotation taking the start direction to
        â(π/2, …, π/2), a quarter turn from every singularity of the angles. For
        ``"selection"`` the new row of Λ is B â(θ) with B a basis of the task-space
        directions left by the earlier rows, and α_n spans the new row of Λ J_n.

        Returns
        -------
        weights : ndarray of shape (k - 1, n_features)
        frame : ndarray of shape (n_action, n_action) or (n_task, k)
            R, or for selection the basis B of the free task-space directions.
        row : ndarray of shape (n_task,) or None
            The new row of Λ (selection kind).
        alpha : ndarray of shape (n_samples, n_action)
        """
        W_ts = None
        if U_ts is not None:
            along = np.einsum("nsq,nq->ns", previous, U_ts)
            W_ts = U_ts - np.einsum("nsq,ns->nq", previous, along)
        if self.kind == "selection":
            free = _free_directions(np.eye(rows.shape[1]) - rows.T @ rows, len(rows.T) - len(rows))
            candidates = self._selection_starts(free, rng)
        else:
            mean_projection = np.eye(U_ns.shape[1]) - np.mean(
                np.einsum("nsq,nsr->nqr", previous, previous), axis=0
            )
            free = _free_directions(mean_projection, U_ns.shape[1] - previous.shape[1])
            candidates = self._unit_starts(free, U_ns, W_ts, rng)
        k = free.shape[1]
        log: list[LMResult] = []  # every Levenberg–Marquardt run, the final one last

        def make_direction(frame, idx=slice(None)):
            """α on the samples ``idx`` for the given frame (all samples by default)."""
            prev = previous[idx]
            if self.kind == "selection":
                row_basis = complement_basis(rows[None], frame)
                jac = jacobians[idx]

                def direction(theta, derivative=True):
                    row_dir = framed_direction(theta[:1], row_basis, derivative=derivative)
                    v = np.einsum("ntq,t->nq", jac, row_dir.alpha[0])
                    dv = None
                    if derivative:
                        dv = np.einsum("ntq,td->nqd", jac, row_dir.d_alpha[0])
                    return orthogonalise(v, dv, prev), row_dir.alpha[0]

            else:

                def direction(theta, derivative=True):
                    return _charted_direction(theta, frame, prev, derivative), None

            return direction

        n_features = features.shape[1]
        n_rbf = self.n_basis if self.kind == "state_dependent" else 1
        n_angles = k - 1 if self.kind == "selection" else U_ns.shape[1] - 1
        start = np.zeros((n_angles, n_features))
        start[:, :n_rbf] = np.pi / 2  # β sums to one: θ(x) = π/2, â = e_k everywhere

        def fit(candidate, max_iter, weights=start, idx=slice(None)):
            if self.kind == "selection":
                frame = free @ chart_towards(free.T @ candidate)
            else:
                frame = chart_towards(candidate)
            if k == 1:  # one direction left: fixed up to sign, nothing to fit
                return weights, 0.0, frame
            direction = make_direction(frame, idx)
            F, target_ns = features[idx], U_ns[idx]
            target_ts = None if W_ts is None else W_ts[idx]

            def evaluate(w: NDArray[np.float64]) -> StructuredResiduals:
                alpha = direction(F @ w.T)[0]
                return StructuredResiduals(
                    *vector_residuals(alpha, target_ns, target_ts, self.objective)
                )

            result = minimise(evaluate, F, weights, max_iter=max_iter, cost_floor=floor)
            log.append(result)
            return result.weights, result.cost, frame

        def rank_value(result, idx=slice(None)):
            """Eq. learn-n-with-tasks for this vector on ``idx`` (constant kind with a task
            part; else the fit's own cost): eq. learn-n-uns has a whole subspace of
            minimisers wherever ũ_ns misses a free direction, and among them the one that
            explains the task variation best is kept. (For state-dependent rows the varying
            part of ũ_ts is not confined to their span, so there the fit's cost decides.)"""
            if W_ts is None or self.kind != "state_independent":
                return result[1]
            weights, _, frame = result
            alpha = make_direction(frame, idx)(features[idx] @ weights.T, derivative=False)[0]
            residuals, _ = vector_residuals(alpha, U_ns[idx], W_ts[idx], "combined")
            return float(np.sum(residuals**2))

        if k == 1:
            best = fit(candidates[0], 0)
        elif self.kind == "state_dependent" and len(candidates) > 1:
            # screen on at most SCREEN_SAMPLES samples, refine the winner on all
            subset = _screening_subset(len(U_ns), rng)
            screened = [(fit(c, self.screen_iter, idx=subset), c) for c in candidates]
            (weights, _, _), candidate = min(screened, key=lambda r: rank_value(r[0], subset))
            best = fit(candidate, self.max_iter, weights)
        else:
            best = min((fit(c, self.max_iter) for c in candidates), key=rank_value)

        weights, _, frame = best
        alpha, row = make_direction(frame)(features @ weights.T, derivative=False)
        self._n_iter += sum(result.n_iter for result in log)
        if log:
            self._reasons.append(log[-1].reason)
        return weights, frame, row, alpha.alpha

    def _unit_starts(self, free, U_ns, W_ts, rng) -> list[NDArray[np.float64]]:
        """Start directions: principal directions of an objective, then random ones.

        A constant α minimises αᵀ C α, C = Σ ũ_ns ũ_nsᵀ − Σ w wᵀ (w the task variation not
        yet explained), terms as in the fitting objective. For ``"state_independent"``
        with a task part both terms are used whatever the fitting objective, i.e. the
        starts are those of eq. ``learn-n-with-tasks``: with eq. ``learn-n-uns`` alone, the
        eigenvectors of a (near-)degenerate null eigenspace of Σ ũ_ns ũ_nsᵀ are arbitrary.
        """
        C = np.zeros((U_ns.shape[1], U_ns.shape[1]))
        by_rank = W_ts is not None and self.kind == "state_independent"
        if self.objective in ("ns", "combined") or by_rank:
            C += U_ns.T @ U_ns
        if (self.objective in ("ts", "combined") or by_rank) and W_ts is not None:
            C -= W_ts.T @ W_ts
        _, sub = np.linalg.eigh(free.T @ C @ free)
        candidates = [free @ sub[:, i] for i in range(sub.shape[1])]
        random = rng.standard_normal((int(self.n_restarts), free.shape[1]))
        return candidates + [free @ r for r in random]

    def _selection_starts(self, free, rng) -> list[NDArray[np.float64]]:
        """Start rows of Λ: the free task-space directions, then random ones."""
        random = rng.standard_normal((int(self.n_restarts), free.shape[1]))
        return [free[:, i] for i in range(free.shape[1])] + [free @ r for r in random]

    # --------------------------------------------------------------- prediction
    def _rows(self, X: ArrayLike) -> NDArray[np.float64]:
        """Orthonormal constraint vectors α̂_1 … α̂_S at each state, shape (n, S, Q)."""
        check_is_fitted(self, "n_constraints_")
        X = check_matrix(X, "X", n_columns=self.n_features_in_)
        n_samples = X.shape[0]
        previous = np.zeros((n_samples, 0, self.n_action_))
        if self.n_constraints_ == 0:
            return previous
        if self.kind == "selection":
            jacobians = self._jacobians(X, self.n_action_, self.n_task_)
            return selection_rows(self.selection_, jacobians)
        features = self.basis_.transform(X) if self.basis_ is not None else np.ones((n_samples, 1))
        for s in range(self.n_constraints_):
            theta = features @ self.weights_[s].T
            alpha = _charted_direction(theta, self.frames_[s], previous, False).alpha
            previous = np.concatenate([previous, alpha[:, None, :]], axis=1)
        return previous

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
        return {
            "basis": basis_state(self.basis_, prefix + "basis/", arrays),
            "scalars": {
                "n_constraints_": self.n_constraints_,
                "rank_scale_": self.rank_scale_,
                "rank_rule_": self.rank_rule_,
                "identifiability_": self.identifiability_,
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
        self.basis_ = basis_from_state(meta["basis"], prefix + "basis/", arrays)
