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

from ._directions import selection_rows
from ._hypersphere import unit_vector, unit_vector_jacobian
from ._kinds import call_jacobian
from ._optimize import StructuredResiduals, minimise, single_threaded_blas
from ._validation import make_rng

__all__ = [
    "REFINABLE_KINDS",
    "REFINE_SAMPLES",
    "Refinement",
    "refine_constraint",
    "refine_with_null_space",
]

#: Constraint kinds :func:`refine_constraint` supports.
REFINABLE_KINDS = ("state_independent", "state_dependent", "selection")
# Caps on evaluations (selection kind) and iterations (angle kinds) of the refinement.
_MAX_NFEV = 100
_MAX_ITER = 20
_GRAM_RIDGE = 1e-10
#: The refinement uses at most this many (randomly chosen) training rows: its Jacobian is
#: held whole, (rows × n_action) × (parameters).
REFINE_SAMPLES = 20_000
# scipy.optimize.least_squares' status codes as STOP_REASONS keys
_LEAST_SQUARES_REASONS = {0: "max_iter", 1: "gtol", 2: "ftol", 3: "xtol", 4: "ftol"}


@dataclass
class Refinement:
    """Outcome of :func:`refine_constraint`.

    Attributes
    ----------
    cost_before, cost_after : float
        E(θ) at the step-2 fit and after refinement, divided by Σ‖u‖².
    n_evaluations : int
        Iterations (angle kinds) or evaluations of E (selection kind).
    reason : str
        Why the fit stopped (a key of :data:`cclearn._optimize.STOP_REASONS`).
    coefficients : ndarray of shape (n_action, k)
        C, the smooth null-space model in the coordinates Z: ũ_ns = Z Cᵀ on the training
        states.
    """

    cost_before: float
    cost_after: float
    n_evaluations: int
    reason: str
    coefficients: NDArray[np.float64]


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
        jacobians = call_jacobian(constraint.jacobian, X, constraint.n_action_, constraint.n_task_)
        shape = np.shape(constraint.selection_)

        def orthonormal(theta):  # Λ with orthonormal rows; their span is what matters
            return np.linalg.qr(np.reshape(theta, shape).T)[0].T

        def unexplained(theta):
            rows = selection_rows(orthonormal(theta), jacobians)
            projected = U - np.einsum("nsq,nsr,nr->nq", rows, rows, U)
            return (projected - smooth @ (smooth.T @ projected)).ravel()

        start = np.ravel(constraint.selection_)
        before = float(np.sum(unexplained(start) ** 2)) / total
        result = least_squares(unexplained, start, method="trf", max_nfev=_MAX_NFEV)
        after, n_evaluations = float(np.sum(result.fun**2)) / total, int(result.nfev)
        reason = _LEAST_SQUARES_REASONS.get(result.status, "no_descent")
        if after <= before:
            constraint.selection_ = orthonormal(result.x)
    else:
        evaluate, system, features, start = _angle_problem(constraint, X, U, smooth)
        before = float(np.sum(evaluate(start).residuals ** 2)) / total
        # our Levenberg–Marquardt with the projected Gauss–Newton system: MINPACK's dense
        # QR took ~1 s per iteration at 400 parameters and 7,500 residuals
        result = minimise(
            evaluate, features, start, max_iter=_MAX_ITER, ftol=1e-10, xtol=1e-10, system=system
        )
        after, n_evaluations, reason = result.cost / total, result.n_iter, result.reason
        if after <= before:
            constraint.weights_ = result.weights.reshape(np.shape(constraint.weights_))
    rows = constraint._rows(X)  # the kept fit: refined, or the step-2 one if no better
    projected = U - np.einsum("nsq,nsr,nr->nq", rows, rows, U)
    return Refinement(before, min(after, before), n_evaluations, reason, (smooth.T @ projected).T)


def refine_with_null_space(
    constraint, null_space, X, U, random_state=None, *, update_null_space: bool = True
) -> Refinement | None:
    """Refine ``constraint`` with the smooth basis of a fitted step 1, in place.

    The smooth functions are ``null_space``'s basis on X in its spectral coordinates, up
    to the rank it chose; with ``update_null_space`` the weights of ``null_space`` become
    the refined ũ_ns (the smooth fit of Ñ u). At most :data:`REFINE_SAMPLES` rows (a
    random subset) are used.

    Parameters
    ----------
    constraint : ConstraintModel
        Fitted, of a kind in :data:`REFINABLE_KINDS`.
    null_space : NullSpaceComponent
        Fitted on the same data.
    X : ndarray of shape (n_samples, n_state)
    U : ndarray of shape (n_samples, n_action)
        Validated training data.
    random_state : int, RandomState instance or None
        Draws the subset, when there are more rows than :data:`REFINE_SAMPLES`.
    update_null_space : bool, default=True
        Replace ``null_space.weights_`` by the refined ũ_ns.

    Returns
    -------
    Refinement or None
        None when there is no constraint to refine (Ñ = I).
    """
    if constraint.n_constraints_ == 0:
        return None
    if len(X) > REFINE_SAMPLES:
        rows = np.sort(make_rng(random_state).choice(len(X), REFINE_SAMPLES, replace=False))
        X, U = X[rows], U[rows]
    # one BLAS thread: the same seed then gives the same model whatever the thread count
    # (the SVD of the smooth basis differed in its last bits between 1 and 2 threads
    # with NumPy 1.24's OpenBLAS)
    with single_threaded_blas():
        spectral, k = null_space._smooth_coordinates(X)
        result = refine_constraint(constraint, X, U, spectral.left[:, :k])
    if update_null_space:
        null_space.weights_ = spectral.to_weights(result.coefficients)
    return result
