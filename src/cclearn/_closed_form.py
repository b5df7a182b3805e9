"""Step 2 in closed form: the constraint estimator of Armesto et al. (IJRR 2018).

The constraint matrix is modelled as linear in its parameters, Ã(x) = W Φ(x), with fixed
regressors Φ(x). Every constraint row w then satisfies a *linear* condition on each sample,
wᵀ z_n = 0 with z_n = Φ(x_n) ũ_ns,n, so the rows are eigenvectors of small matrices built
from the data and no iterative optimisation is needed (compare
:class:`~cclearn.ConstraintModel`, which fits one row at a time by Levenberg–Marquardt).

Notation (paper → code)
-----------------------
x_n                     ``X[n]``                        state
ũ_ns,n, ũ_ts,n          ``U_ns[n]``, ``U_ts[n]``        null-space / task-space parts of u_n
Φ(x)                    regressors, see ``kind``        Ã(x) = W Φ(x)
β(x)                    ``basis_.transform(X)``         RBF features (``"state_dependent"``)
J(x), Λ                 ``jacobian(X)``, ``selection_``  Ã(x) = Λ J(x) (``"selection"``)
z_n = Φ(x_n) ũ_n        lifted samples                  wᵀ z_n = a_w(x_n)ᵀ ũ_n, a_w(x) = Φ(x)ᵀ w
M_ns = Σ z_ns z_nsᵀ     null-space moment               wᵀ M_ns w = Σ_n (a_w(x_n)ᵀ ũ_ns,n)²
M_ts = Σ z_ts z_tsᵀ     task-space moment               wᵀ M_ts w = Σ_n (a_w(x_n)ᵀ ũ_ts,n)²
D = Σ Φ_n Φ_nᵀ          row-size metric                 wᵀ D w = Σ_n ‖a_w(x_n)‖²
w_k                     ``components_[k]``              candidate rows, best first
λ_k                     ``spectrum_``                   their generalised eigenvalues
Ñ(x) = I − Ã⁺Ã          ``predict_projection``
S                       ``n_constraints_``

Regressors (``kind``)
---------------------
* ``"state_independent"``: Φ = I, so Ã = W and z_n = ũ_n.
* ``"selection"``: Φ(x) = J(x), so Ã(x) = Λ J(x), W = Λ and z_n = J(x_n) ũ_n.
* ``"state_dependent"``: Φ(x) = β(x) ⊗ I, i.e. every entry of Ã(x) is an RBF expansion
  a_{sq}(x) = Σ_m W_{s,mq} β_m(x), and z_n = β(x_n) ⊗ ũ_n.

Candidate rows
--------------
*Stationary constraints* (no ``U_ts``, A u = 0; Armesto et al.'s case): the rows with the
smallest null-space error per unit row size, the generalised eigenvectors of
M_ns w = μ (D + δ I) w with the smallest μ; a row is a candidate while its share
μ n / Σ‖ũ_ns‖² of the null-space energy is at most ``tol`` (weight ω = 1 − share / tol).

*With a task part* (``U_ts`` given, A ũ_ts ≠ 0 while A ũ_ns = 0) the task term decides
which rows are constraints: a row w lowers the paper's eq. (9) ``learn-n-with-tasks`` on the
data it touches exactly when its task-space energy exceeds its null-space energy, i.e.
when the task-energy fraction λ(w) = wᵀM_ts w / wᵀ(M_ns + M_ts) w exceeds ½; candidates
get the weight ω = 2λ − 1, the net decrease per unit of energy.

* Constant kinds (``"state_independent"``, ``"selection"``): the rows are still those of
  the stationary eigenproblem above, ordered by μ, and the fraction only filters them.
  They are therefore not pulled towards ũ_ts, which for a learnt ũ_ns carries all of
  step 1's error (ũ_ts = u − ũ_ns); for ``"state_independent"`` the first row is exactly
  the minimiser of eq. (7) ``learn-n-uns`` that Algorithm 1 fits first.
* ``"state_dependent"``: the stationary eigenproblem has hundreds of near-null rows here
  (every scalar field times a true row, plus rows the data barely excite), so the rows
  are instead the stationary points of λ itself, M_ts w = λ (M_ns + M_ts + δ I) w, largest
  λ first. A direction that the data never excite has both energies zero and gets λ = 0
  thanks to the ridge δ, where a plain ratio wᵀM_ns w / wᵀM_ts w would be 0/0. On the
  arm with the true components this keeps ~60 of 300 eigenvectors instead of ~270 and
  gives a 5–30× lower NPPE than filtering the stationary rows.

Every candidate is scaled to a root-mean-square row norm ‖a_w(x_n)‖ of one over the
training states (wᵀ D w = n), so that rows the data barely constrain are not amplified.

Rank
----
For ``"state_dependent"`` any scalar field g(x) times a true row is again a (near-)null
row, so about ``n_basis`` candidates describe each constraint. Their rows at a state all
lie in the same row space, which is read off per state from the SVD of the weighted stack
[ω_k w_kᵀ Φ(x)]_k (vectorised over samples), right singular vectors ordered by singular
value. For the constant kinds the candidates themselves, best first, are orthonormalised.
Either way this gives nested orthonormal bases V_1(x) ⊂ V_2(x) ⊂ …, and S is chosen on the
training data from the paper's objectives evaluated exactly for every S':

* with ``U_ts``: S is the smallest minimiser of eq. (9) ``learn-n-with-tasks``,
  E(S') = Σ ‖V_{S'} ũ_ns‖² + ‖ũ_ts‖² − ‖V_{S'} ũ_ts‖² — no tolerance is needed, since
  the extra or missing row each cost energy (paper §3.3);
* without: eq. (7) ``learn-n-uns`` alone cannot penalise a missing row (paper §3.3.1), so rows
  are added while each raises it by at most ``tol`` × Σ‖ũ_ns‖² (the largest S consistent
  with the data, the paper's "lowest rank of Ñ" heuristic).

``n_constraints`` overrides the choice.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray
from sklearn.utils.validation import check_is_fitted

from ._base import ActionEstimator
from ._directions import orthonormal_rows
from ._kinds import ConstraintKind, make_kind
from ._noise_check import task_contrasts, warn_if_task_variation_within_noise
from ._step2 import (
    KINDS,
    ConstraintPredictions,
    check_common_params,
    check_components,
    varying_task_part,
    warn_if_unidentifiable,
)
from ._threads import single_threaded_blas
from ._validation import (
    check_nonnegative_float,
    make_rng,
)

__all__ = ["ClosedFormConstraint", "CLOSED_FORM_KINDS"]

#: The constraint models of :class:`~cclearn.ConstraintModel` but ``"vector_field"``
#: (the closed form's state-dependent rows, W Φ(x) with Φ = β ⊗ I, are already a field).
CLOSED_FORM_KINDS = tuple(k for k in KINDS if k != "vector_field")

# Energies equal to within this fraction of the total count as ties when S is chosen.
_TIE = 1e-12
# Weight given to candidates taken beyond the rule only to reach a fixed n_constraints.
_FILL_WEIGHT = 1e-3


class ClosedFormConstraint(ConstraintPredictions, ActionEstimator):
    """Learn Ã(x) = W Φ(x) and Ñ(x) = I − Ã⁺Ã by eigen-decompositions (no iterations).

    The closed-form alternative of Armesto et al. (2018) to :class:`ConstraintModel`, with
    the same ``fit`` signature and predictions; see the module docstring for the method.

    Parameters
    ----------
    kind : {"state_dependent", "state_independent", "selection"}, default="state_dependent"
        Regressors Φ(x): RBF expansions β(x) ⊗ I, the identity (constant Ã), or the
        Jacobian J(x) (Ã = Λ J(x), paper eq. (10) ``learn-lambda``).
    n_basis : int, default=16
        Radial basis functions for ``"state_dependent"`` (ignored otherwise).
    n_constraints : int or None, default=None
        Fix S instead of choosing it.
    tol : float, default=1e-2
        Used only without ``U_ts``: a candidate row may carry at most ``tol`` of the
        null-space energy Σ‖ũ_ns‖², and S grows while each added row raises eq.
        (7) ``learn-n-uns`` by at most ``tol`` × Σ‖ũ_ns‖². Set it above the share of noise
        energy along one direction. With ``U_ts`` the choice needs no tolerance.
    ridge : float, default=1e-10
        δ, as a fraction of the mean eigenvalue of the normalising matrix; keeps the
        generalised eigenproblems definite where the data do not excite a direction.
    jacobian : callable or None, default=None
        For ``"selection"``: maps states (n, n_state) to Jacobians (n, n_task, n_action).
    linear_features : bool, default=False
        Append x to β(x) for ``"state_dependent"``.
    width_scale : float, default=1.0
        Kernel width as a multiple of the mean distance between centres.
    random_state : int, RandomState instance or None, default=None
        Seeds the k-means placement of the RBF centres (the only randomness).

    Attributes
    ----------
    n_constraints_ : int
        S.
    components_ : ndarray of shape (K, n_features, n_width)
        Candidate rows w_k, best first, each scaled to a root-mean-square row norm of one
        over the training states; n_width is n_action (n_task for ``"selection"``) and
        n_features is 1 for the constant kinds.
    component_weights_ : ndarray of shape (K,)
        ω_k in (0, 1]: 2λ_k − 1 with a task part, 1 − share_k / tol without.
    spectrum_ : ndarray of shape (n_features * n_width,)
        One value per eigenvector, in the order considered (best first): the task-energy
        fraction λ with a task part, the null-space energy share without.
    selection_ : ndarray of shape (S, n_task)
        Λ with orthonormal rows (``"selection"`` only).
    rank_trace_ : dict of str to ndarray of shape (S_max + 1,)
        Values of ``"ns"``, ``"ts"`` and ``"combined"`` objectives on the training data
        for S' = 0, 1, …, S_max rows.
    rank_scale_ : float
        The unit of ``tol``: Σ‖ũ_ts^⊥‖² under the task-variation rule, else
        Σ‖ũ_ns‖² + Σ‖ũ_ts‖².
    rank_rule_ : str
        The rule that chose S, in words.
    identifiability_ : str or None
        The reason of an :class:`~cclearn.IdentifiabilityWarning` raised by the fit
        (``"no task part"``, ``"task part fixed by the state"`` or ``"rows within the
        noise"``; as for :class:`~cclearn.ConstraintModel`), else None.
    task_contrasts_ : ndarray of shape (S,) or None
        Where the fit chose S under the task-variation rule: each kept row's task
        variation over that left per free direction of Ñ (about 1 for a row of noise;
        empty for S = 0 or S = Q; :func:`cclearn._noise_check.task_contrasts`), else None.
    n_iter_ : int
        Always 0: the fit is a direct (closed-form) solve.
    stop_reason_ : str
        Always ``"closed_form"``.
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
    .. [1] Armesto, Moura, Ivan, Erden, Sala and Vijayakumar, "Constraint-aware learning of
       policies by demonstration", IJRR 37(13-14), 2018, doi:10.1177/0278364918784354.
    .. [2] Lin and Howard, "Learning null space projections in operational space
       formulation", 2016, §3 (objectives and the rank argument used to choose S).
    """

    def __init__(
        self,
        kind: str = "state_dependent",
        n_basis: int = 16,
        *,
        n_constraints: int | None = None,
        tol: float = 1e-2,
        ridge: float = 1e-10,
        jacobian: Callable[[NDArray[np.float64]], ArrayLike] | None = None,
        linear_features: bool = False,
        width_scale: float = 1.0,
        random_state=None,
    ):
        self.kind = kind
        self.n_basis = n_basis
        self.n_constraints = n_constraints
        self.tol = tol
        self.ridge = ridge
        self.jacobian = jacobian
        self.linear_features = linear_features
        self.width_scale = width_scale
        self.random_state = random_state

    # ----------------------------------------------------------------- validation
    def _check_params(self) -> None:
        check_common_params(self, CLOSED_FORM_KINDS)
        check_nonnegative_float(self.ridge, "ridge")
        if not isinstance(self.linear_features, (bool, np.bool_)):
            raise ValueError(
                f"linear_features must be True or False; got {self.linear_features!r}."
            )

    # ------------------------------------------------------------------ fitting
    def fit(
        self, X: ArrayLike, U_ns: ArrayLike, U_ts: ArrayLike | None = None
    ) -> ClosedFormConstraint:
        """Find the candidate rows and choose their number.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)
        U_ns : array-like of shape (n_samples, n_action)
            Null-space components ũ_ns (learnt, or true when known).
        U_ts : array-like of shape (n_samples, n_action), optional
            Task-space components ũ_ts = u − ũ_ns. Without it the constraint is treated as
            stationary (A u = 0) and S is chosen with ``tol``.

        Returns
        -------
        self
        """
        self._check_params()
        self._record_names(X, U_ns=U_ns, U_ts=U_ts)
        X, U_ns, U_ts, energy_ns, energy_ts = check_components(X, U_ns, U_ts)
        n_action = U_ns.shape[1]
        rng = make_rng(self.random_state)
        kind = make_kind(self)
        design = kind.fit_design(X, n_action, rng)
        self.basis_ = design.basis
        self.n_action_ = n_action
        self.n_task_ = design.n_task
        regressors = kind.regressors(design)
        shape = kind.component_shape(regressors, n_action)
        max_constraints = min(design.n_task, n_action)
        if self.n_constraints is not None and self.n_constraints > max_constraints:
            raise ValueError(
                f"n_constraints must be at most {max_constraints} here; got {self.n_constraints}."
            )

        # the task terms use the part of ũ_ts that varies between demonstrations at the
        # same state (see ConstraintModel and cclearn._step2.task_variation)
        variation = varying_task_part(kind, X, U_ts, regressors, rng)
        with single_threaded_blas():  # small dense problems: BLAS threads only cost here
            components, weights, spectrum = self._candidates(
                kind, regressors, U_ns, variation, energy_ns, shape
            )
        self.components_ = components
        self.component_weights_ = weights
        self.spectrum_ = spectrum
        self.n_features_in_ = X.shape[1]

        # nested orthonormal bases V_1 ⊂ V_2 ⊂ … at the training states, all S' at once
        s_max = min(len(components), max_constraints)
        with single_threaded_blas():
            rows = self._nested_rows(kind, regressors, s_max)
        trace = _objective_trace(rows, U_ns, variation)
        n_constraints, scale, self.rank_rule_ = self._choose_rank(
            kind, trace, variation, energy_ns, energy_ts
        )
        self.identifiability_ = None
        self.task_contrasts_ = None
        if self.n_constraints is None and U_ts is not None and kind.splits_task_part:
            self.identifiability_ = warn_if_unidentifiable(
                U_ns + U_ts, scale, rows[:, 0] if rows.shape[1] else None, float(self.tol)
            )
            # the rows kept for their task variation: does any stand out of the noise
            # (cclearn._noise_check), as for ConstraintModel
            self.task_contrasts_ = task_contrasts(rows[:, :n_constraints], variation)
            if self.identifiability_ is None:
                self.identifiability_ = warn_if_task_variation_within_noise(
                    self.task_contrasts_, stacklevel=2
                )
        self.n_constraints_ = n_constraints
        selection = orthonormal_rows(components[:n_constraints, 0, :])
        for name, value in kind.fitted_attributes(selection).items():
            setattr(self, name, value)
        self.rank_trace_ = trace
        self.rank_scale_ = scale
        self.n_iter_, self.stop_reason_ = 0, "closed_form"
        return self

    def _choose_rank(self, kind, trace, U_ts, energy_ns, energy_ts) -> tuple[int, float, str]:
        """S from the objectives of the nested rows (see the module notes), the unit of
        ``tol`` used (``rank_scale_``) and the rule in words (``rank_rule_``).

        ``U_ts`` is the task variation ũ_ts^⊥ (raw ũ_ts for a kind that does not split
        it), None without a task part; ``trace`` holds S' = 0 … S_max.
        """
        scale = energy_ns + energy_ts
        if self.n_constraints is not None:
            return int(self.n_constraints), scale, "S given (n_constraints)"
        if U_ts is not None and not kind.splits_task_part:
            combined = trace["combined"]
            chosen = int(np.flatnonzero(combined <= combined.min() + _TIE * scale)[0])
            return chosen, scale, "S is the smallest minimiser of 'combined'"
        if U_ts is not None:
            # a row is kept while it lowers eq. (9) learn-n-with-tasks by more than tol
            # times the task variation Σ‖ũ_ts^⊥‖² (ConstraintModel's rule)
            variation = float(np.sum(U_ts**2))
            falls = np.diff(trace["combined"]) < -self.tol * variation - _TIE * scale
            rule = (
                "a row is kept while it lowers 'combined' by more than "
                f"{self.tol * variation:.4g} (tol x the task variation)"
            )
            return (int(np.argmin(falls)) if not falls.all() else len(falls)), variation, rule
        growth = np.diff(trace["ns"]) > self.tol * energy_ns
        rule = (
            f"a row is kept while 'ns' rises by at most {self.tol * energy_ns:.4g} "
            "(tol x the null-space energy)"
        )
        return (int(np.argmax(growth)) if growth.any() else len(growth)), scale, rule

    def _candidates(self, kind: ConstraintKind, regressors, U_ns, U_ts, energy_ns, shape):
        """Candidate rows (K, *shape) best first, their weights (K,) and the spectrum."""
        Z_ns = kind.lift(regressors, U_ns)
        M_ns = Z_ns.T @ Z_ns
        D = kind.row_metric(regressors, U_ns.shape[1])
        n_samples, n_parameters = Z_ns.shape
        eye = np.eye(n_parameters)
        if U_ts is not None:
            Z_ts = kind.lift(regressors, U_ts)
        if U_ts is not None and kind.rows_from_task_fraction:
            # task-energy fraction λ: M_ts w = λ (M_ns + M_ts + δ I) w, best (largest) first
            M_ts = Z_ts.T @ Z_ts
            B = M_ns + M_ts
            B += self.ridge * max(np.trace(B), 1e-300) / n_parameters * eye
            values, vectors = scipy.linalg.eigh(M_ts, B)
            order = np.argsort(-values, kind="stable")
            spectrum, vectors = values[order], vectors[:, order]
            return self._keep(vectors, 2.0 * spectrum - 1.0, spectrum, D, n_samples, shape)
        # smallest null-space error per unit row size: M_ns w = μ (D + δ I) w, best first
        B = D + self.ridge * max(np.trace(D), 1e-300) / n_parameters * eye
        values, vectors = scipy.linalg.eigh(M_ns, B)
        order = np.argsort(values, kind="stable")
        values, vectors = values[order], vectors[:, order]
        if U_ts is not None:
            # kept while the task-space energy along the row exceeds its null-space energy
            ns = np.sum((Z_ns @ vectors) ** 2, axis=0)
            ts = np.sum((Z_ts @ vectors) ** 2, axis=0)
            spectrum = np.where(ns + ts > 0, ts / np.maximum(ns + ts, 1e-300), 0.0)
            weights = 2.0 * spectrum - 1.0
        else:
            # wᵀ D w ≈ 1: share of the null-space energy carried by a row of RMS norm one
            spectrum = np.clip(values, 0.0, None) * n_samples / energy_ns
            tol = float(self.tol)
            weights = 1.0 - spectrum / tol if tol > 0 else np.where(spectrum <= 0, 1.0, -1.0)
        return self._keep(vectors, weights, spectrum, D, n_samples, shape)

    def _keep(self, vectors, weights, spectrum, D, n_samples, shape):
        """The candidates with positive weight (at least enough for a fixed S), rescaled."""
        n_parameters = vectors.shape[0]
        chosen = np.flatnonzero(weights > 0)
        if self.n_constraints is not None:
            # enough candidates for S rows: one per constraint, n_features for RBF rows
            needed = min(int(self.n_constraints) * shape[0], n_parameters) - len(chosen)
            if needed > 0:
                chosen = np.sort(np.concatenate([chosen, np.flatnonzero(weights <= 0)[:needed]]))
        n_keep = len(chosen)
        vectors = vectors[:, chosen].T
        weights = np.maximum(weights[chosen], _FILL_WEIGHT)
        # scale every row to an RMS norm of one over the training states
        size = np.sqrt(np.maximum(np.einsum("kp,pq,kq->k", vectors, D, vectors), 1e-300))
        vectors = vectors * (np.sqrt(n_samples) / size)[:, None]
        return vectors.reshape(n_keep, *shape), weights, spectrum

    def _nested_rows(self, kind: ConstraintKind, regressors, n_rows: int) -> NDArray[np.float64]:
        """Orthonormal rows (n, n_rows, n_action) whose first S' span Ã(x) with S' rows."""
        if n_rows == 0:
            return np.zeros((regressors.shape[0], 0, self.n_action_))
        return kind.nested_rows(regressors, self.components_, self.component_weights_, n_rows)

    # --------------------------------------------------------------- prediction
    def _rows(self, X: ArrayLike) -> NDArray[np.float64]:
        check_is_fitted(self, "n_constraints_")
        X = self._check_columns(X, "X")
        if self.n_constraints_ == 0:
            return np.zeros((X.shape[0], 0, self.n_action_))
        kind = make_kind(self)
        design = kind.design_at(X, self.basis_, self.n_action_, self.n_task_)
        with single_threaded_blas():
            return self._nested_rows(kind, kind.regressors(design), self.n_constraints_)

    # -------------------------------------------------------------- persistence
    def _persist_state(self, prefix: str, arrays: dict) -> dict:
        """Arrays into ``arrays`` (keys under ``prefix``); the JSON-able rest returned."""
        from ._basis_state import basis_state  # here, so that saving stays in one block

        arrays[prefix + "components"] = self.components_
        arrays[prefix + "component_weights"] = self.component_weights_
        arrays[prefix + "spectrum"] = self.spectrum_
        for name, values in self.rank_trace_.items():
            arrays[prefix + "rank_trace/" + name] = values
        if self.kind == "selection":
            arrays[prefix + "selection"] = self.selection_
        if self.task_contrasts_ is not None:
            arrays[prefix + "task_contrasts"] = self.task_contrasts_
        return {
            "basis": basis_state(self.basis_, prefix + "basis/", arrays),
            "scalars": {
                "n_constraints_": int(self.n_constraints_),
                "rank_scale_": float(self.rank_scale_),
                "rank_rule_": self.rank_rule_,
                "identifiability_": self.identifiability_,
                "n_features_in_": int(self.n_features_in_),
                "n_action_": int(self.n_action_),
                "n_task_": int(self.n_task_),
            },
        }

    def _restore_state(self, meta: dict, prefix: str, arrays: dict, jacobian) -> None:
        """Set the arrays saved by :meth:`_persist_state` back (scalars are already set)."""
        from ._basis_state import basis_from_state

        self.components_ = arrays[prefix + "components"]
        self.component_weights_ = arrays[prefix + "component_weights"]
        self.n_iter_, self.stop_reason_ = 0, "closed_form"
        self.spectrum_ = arrays[prefix + "spectrum"]
        if not hasattr(self, "rank_rule_"):  # files written before it was recorded
            self.rank_rule_ = "not recorded in this file"
        self.rank_trace_ = {
            name: arrays[prefix + "rank_trace/" + name] for name in ("ns", "ts", "combined")
        }
        if self.kind == "selection":
            self.selection_ = arrays[prefix + "selection"]
        # absent from files of versions before it, and where the fit did not weigh rows
        self.task_contrasts_ = arrays.get(prefix + "task_contrasts")
        self.basis_ = basis_from_state(meta.get("basis"), prefix + "basis/", arrays)


def _objective_trace(rows, U_ns, U_ts) -> dict[str, NDArray[np.float64]]:
    """Eqs. (7) ``learn-n-uns``, (8) ``learn-n-uts`` and their sum for S' = 0 … S_max nested rows.

    With orthonormal rows ‖ũ − Ñũ‖² = ‖V ũ‖², so every S' follows from one cumulative sum.
    """
    ns = np.concatenate([[0.0], np.cumsum(np.sum(np.einsum("nsq,nq->ns", rows, U_ns) ** 2, 0))])
    if U_ts is None:
        ts = np.zeros_like(ns)
    else:
        along = np.sum(np.einsum("nsq,nq->ns", rows, U_ts) ** 2, axis=0)
        ts = float(np.sum(U_ts**2)) - np.concatenate([[0.0], np.cumsum(along)])
        ts = np.maximum(ts, 0.0)
    return {"ns": ns, "ts": ts, "combined": ns + ts}
