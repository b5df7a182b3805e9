"""Refine a learnt constraint with the observations themselves (beyond the paper).

Notation (paper → code)
-----------------------
u_n                 ``U[n]``                       observed action
Ñ(x)                ``constraint.predict_projection``  learnt projection (step 2)
Z                   ``smooth``                      orthonormal smooth functions of x on
                                                    the training states (step 1's basis)

Why it works: N A⁺ = 0, so N(x_n) u_n = N π = u_ns exactly, whatever the task part. For the
true projection, Ñ u is therefore a smooth function of x (the null-space component of one
policy); for a wrong one it also carries part of u_ts, which changes with the target of each
demonstration and so is *not* a smooth function of x. The refinement fits the constraint's
parameters θ to minimise

    E(θ) = min_C Σ_n ‖Ñ_θ(x_n) u_n − C z(x_n)‖² = ‖(I − Z Zᵀ) [Ñ_θ u]‖²,

the part of Ñ_θ u that the smooth model cannot explain (variable projection: C is solved in
closed form for each θ). It starts from the step-2 fit and keeps its number of constraints.
Unlike eq. (5) and eqs. (7)–(9) it uses u directly, not the estimate ũ_ns, so the errors of
step 1 do not carry into Ñ; the refined ũ_ns is then C z(x).

Fitted: for the constant and state-dependent kinds θ are the angle weights W_s of the rows,
by cclearn's Levenberg–Marquardt with the analytic Jacobian (see :func:`_angle_problem`;
checked against finite differences in the tests); for the selection kind θ = Λ (a handful
of entries, orthonormalised), by :func:`scipy.optimize.least_squares` with
finite-difference derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from ._directions import orthogonalise
from ._optimize import StructuredResiduals, minimise
from .hypersphere import unit_vector, unit_vector_jacobian

__all__ = ["REFINABLE_KINDS", "Refinement", "refine_constraint"]

#: Constraint kinds :func:`refine_constraint` supports.
REFINABLE_KINDS = ("state_independent", "state_dependent", "selection")
# Caps on evaluations (selection kind) and iterations (angle kinds) of the refinement.
_MAX_NFEV = 100
_MAX_ITER = 20
_GRAM_RIDGE = 1e-10


@dataclass
class Refinement:
    """Outcome of :func:`refine_constraint`.

    Attributes
    ----------
    cost_before, cost_after : float
        E(θ) at the step-2 fit and after refinement, divided by Σ‖u‖².
    n_evaluations : int
        Iterations (angle kinds) or evaluations of E (selection kind).
    coefficients : ndarray of shape (n_action, k)
        C, the smooth null-space model in the coordinates Z: ũ_ns = Z Cᵀ on the training
        states.
    """

    cost_before: float
    cost_after: float
    n_evaluations: int
    coefficients: NDArray[np.float64]


def _selection_rows(selection, jacobians) -> NDArray[np.float64]:
    """Orthonormal rows of Λ J(x_n), shape (n, S, n_action), as ConstraintModel builds them."""
    raw = np.einsum("ntq,st->nsq", jacobians, selection)
    rows = np.zeros((raw.shape[0], 0, raw.shape[2]))
    for s in range(raw.shape[1]):
        alpha = orthogonalise(raw[:, s], None, rows).alpha
        rows = np.concatenate([rows, alpha[:, None, :]], axis=1)
    return rows


def _angle_problem(constraint, X, U, smooth):
    """E(θ) for the constant and state-dependent kinds, with its Gauss–Newton system.

    Row s at x_n spans the same space as its raw vector a_s,n = R_s â(W_s β(x_n)) together
    with the rows before it (the rows are a_1, a_2, … orthonormalised in turn), so Ñ_n =
    I − P_n with P_n the projector onto span(A_n), A_n = [a_1,n … a_S,n]. With A⁺ its
    pseudo-inverse and v_n = (I − P_n) u_n, a change dA gives
    d v_n = −(I − P_n) dA A⁺u_n − (A⁺)ᵀ dAᵀ v_n, hence for the angles of row s

        ∂v_n / ∂θ_s,n = −[(A⁺u_n)_s (I − P_n) + (A⁺)ᵀ_{:,s} v_nᵀ] R_s ∂â/∂θ  =: g_n,

    and ∂θ_s,n / ∂W_s = β(x_n): J_v has the per-sample product form g_n ⊗ β(x_n). The
    residual r = (I − Z Zᵀ) v projects across samples, so J = (I − Z Zᵀ) J_v and

        JᵀJ = J_vᵀJ_v − (ZᵀJ_v)ᵀ(ZᵀJ_v),    Jᵀr = J_vᵀ r.

    Returns ``evaluate`` (weights of shape (S·(Q−1), M) → StructuredResiduals with r and
    g), ``system`` (→ JᵀJ, Jᵀr), the features β and the start.
    """
    features = (
        constraint.basis_.transform(X) if constraint.basis_ is not None else np.ones((len(X), 1))
    )
    n_rows, n_angles, n_features = np.shape(constraint.weights_)
    frames = constraint.frames_
    start = np.array(constraint.weights_, dtype=np.float64).reshape(n_rows * n_angles, -1)

    def evaluate(weights) -> StructuredResiduals:
        angles = np.einsum("nm,sdm->nsd", features, weights.reshape(n_rows, n_angles, -1))
        raw = np.stack([unit_vector(angles[:, s]) @ frames[s].T for s in range(n_rows)], 2)
        d_raw = np.stack(
            [
                np.einsum("qk,nkd->nqd", frames[s], unit_vector_jacobian(angles[:, s]))
                for s in range(n_rows)
            ],
            axis=2,
        )  # (n, Q, S, D)
        # A⁺ = (AᵀA)⁻¹Aᵀ, (n, S, Q); the raw vectors are unit vectors, and a tiny ridge
        # keeps the solve defined where two of them meet (the span then loses a dimension)
        gram = np.einsum("nqs,nqt->nst", raw, raw) + _GRAM_RIDGE * np.eye(n_rows)
        pinv = np.linalg.solve(gram, np.swapaxes(raw, 1, 2))
        along = np.einsum("nsq,nq->ns", pinv, U)
        v = U - np.einsum("nqs,ns->nq", raw, along)
        complement = np.eye(U.shape[1]) - np.einsum("nqs,nsr->nqr", raw, pinv)
        first = np.einsum("ns,nqr,nrsd->nqsd", along, complement, d_raw)
        second = np.einsum("nsq,nr,nrsd->nqsd", pinv, v, d_raw)
        g = -(first + second).reshape(len(U), U.shape[1], -1)
        return StructuredResiduals(v - smooth @ (smooth.T @ v), g)

    def system(evaluated: StructuredResiduals):
        n, q, p = evaluated.g.shape
        # rows of J_v, (n, Q, P·M); the projection acts on the sample axis, per column
        rows = np.einsum("nqp,nm->nqpm", evaluated.g, features).reshape(n, -1)
        projected = (smooth.T @ rows).reshape(-1, p * features.shape[1])  # (k·Q, P·M)
        rows = rows.reshape(n * q, -1)
        gradient = rows.T @ evaluated.residuals.ravel()
        return rows.T @ rows - projected.T @ projected, gradient

    return evaluate, system, features, start


def refine_constraint(constraint, X, U, smooth) -> Refinement:
    """Refine a fitted :class:`~cclearn.ConstraintModel` in place (see the module notes).

    Parameters
    ----------
    constraint : ConstraintModel
        Fitted, of a kind in :data:`REFINABLE_KINDS`, with at least one constraint.
    X : ndarray of shape (n_samples, n_state)
        Training states (validated).
    U : ndarray of shape (n_samples, n_action)
        Observed actions (validated).
    smooth : ndarray of shape (n_samples, k)
        Orthonormal columns: the smooth functions of x that may explain Ñ u.

    Returns
    -------
    Refinement
    """
    total = float(np.sum(U**2))
    if constraint.kind == "selection":
        jacobians = constraint._jacobians(X, constraint.n_action_, constraint.n_task_)
        start = np.array(constraint.selection_, dtype=np.float64)
        shape = start.shape

        def rows_of(theta):
            # orthonormal rows of Λ; their span is what matters
            selection = np.linalg.qr(theta.reshape(shape).T)[0].T
            return _selection_rows(selection, jacobians), selection

        def unexplained(theta):
            rows, _ = rows_of(theta)
            projected = U - np.einsum("nsq,nsr,nr->nq", rows, rows, U)
            return (projected - smooth @ (smooth.T @ projected)).ravel()

        start = start.ravel()
        before = float(np.sum(unexplained(start) ** 2)) / total
        result = least_squares(unexplained, start, method="trf", max_nfev=_MAX_NFEV)
        after, n_evaluations = float(np.sum(result.fun**2)) / total, int(result.nfev)
        best = result.x if after <= before else start
    else:
        evaluate, system, features, start = _angle_problem(constraint, X, U, smooth)
        shape = np.shape(constraint.weights_)
        before = float(np.sum(evaluate(start).residuals ** 2)) / total
        # our Levenberg–Marquardt with the projected Gauss–Newton system: MINPACK's dense
        # QR took ~1 s per iteration at 400 parameters and 7,500 residuals
        result = minimise(
            evaluate, features, start, max_iter=_MAX_ITER, ftol=1e-10, xtol=1e-10, system=system
        )
        after, n_evaluations = result.cost / total, result.n_iter
        best = result.weights if after <= before else start

        def rows_of(theta):
            weights = np.reshape(theta, shape)
            saved, constraint.weights_ = constraint.weights_, weights
            try:
                rows = constraint._rows(X)
            finally:
                constraint.weights_ = saved
            return rows, weights

    after = min(after, before)  # never worse than the step-2 fit
    rows, parameters = rows_of(best)
    projected = U - np.einsum("nsq,nsr,nr->nq", rows, rows, U)
    if constraint.kind == "selection":
        constraint.selection_ = parameters
    else:
        constraint.weights_ = parameters
    return Refinement(before, after, n_evaluations, (smooth.T @ projected).T)
