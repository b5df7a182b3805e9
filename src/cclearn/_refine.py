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

Which smooth functions: when step 1 searched several bases, it kept the one with the lowest
held-out cost of eq. (5), a noisy criterion (eq. (5) has many near-zero-cost solutions).
The refinement asks its own question instead: which basis predicts Ñu on rows it was not
fitted to. This matters because E(θ) is biased by whatever part of the true Nu the basis
cannot represent: with r_ns that unexplained part at the true θ and r_ts that of the
task-space component turned into the null space by a small tilt δ, E ≈ ‖r_ns + δ r_ts‖²
is least at δ ≈ −⟨r_ns, r_ts⟩ / ‖r_ts‖², a tilt set by the chance correlation of the two,
growing with ‖r_ns‖ (measured on the 2-D toy with the sinusoidal policy: a basis leaving
0.3% of Σ‖u‖² unexplained at the true angle put the minimum 2.8° off, one leaving 0.005%
put it 0.1° off). Each candidate is therefore scored by the cross-validated error of the
least-squares fit of Ñu (Ñ from step 2) on its smooth functions, on the same contiguous
blocks of rows as step 1, and the refinement uses the best (see
:func:`smooth_basis_costs`).

Fitted: for the constant and state-dependent kinds θ are the angle weights W_s of the rows,
by cclearn's Levenberg–Marquardt with the analytic Jacobian (see :func:`_angle_problem`;
checked against finite differences in the tests); for the selection kind θ = Λ (a handful
of entries, orthonormalised), by :func:`scipy.optimize.least_squares` with
finite-difference derivatives.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.blas import dsyrk
from scipy.optimize import least_squares

from ._basis import RadialBasis
from ._directions import selection_rows
from ._hypersphere import unit_vector, unit_vector_jacobian
from ._kinds import call_jacobian
from ._linalg import column_space
from ._optimize import (
    StructuredResiduals,
    kronecker_gram,
    minimise,
    mirror_upper,
)
from ._threads import single_threaded_blas
from ._validation import make_rng

__all__ = [
    "RANK_DOUBT",
    "RANK_SHARE",
    "RANK_TOL",
    "REFINABLE_KINDS",
    "REFINE_SAMPLES",
    "SMOOTH_WIDTHS",
    "Refinement",
    "first_rows",
    "doubtful_rejection",
    "non_smooth_energy",
    "non_smooth_shares",
    "rank_by_refinement",
    "rank_trace_text",
    "rbf_smooth_functions",
    "refinement_smooth_functions",
    "refine_constraint",
    "refine_rank",
    "held_out_error",
    "refine_with_null_space",
    "smooth_basis_costs",
]

#: Constraint kinds :func:`refine_constraint` supports.
REFINABLE_KINDS = ("state_independent", "state_dependent", "selection", "vector_field")
# Caps on evaluations (selection kind) and iterations (angle kinds) of the refinement.
_MAX_NFEV = 100
_MAX_ITER = 20
_GRAM_RIDGE = 1e-10
#: :func:`refine_rank` keeps a further constraint row only if the motion it takes out of
#: Ñ u is at least this share not smooth: E falls by more than this times Σ‖Ñ u‖².
#: Measured (refined rows; points on planes in R³ to R⁷ and the 7-joint arm,
#: ``benchmarks/refine_rank_margins.py``): a true row's motion was 0.13–0.88 not smooth,
#: a row too many's at most 0.009 (where step 1's basis is fitted at a rank that leaves
#: little of N u unexplained: ``benchmarks/refine_rank_basis.py``).
RANK_SHARE = 0.05
#: ... and only if it lowers E by more than this share of E(0), the part of u itself that
#: is not a smooth function of x (rows that take out almost nothing are not weighed).
RANK_TOL = 1e-3
#: A row :func:`refine_rank` rejects on its share although it lowered E by at least this
#: share of E(0) (the non-smooth motion of u itself) is not clearly a row too many:
#: :func:`doubtful_rejection` reports it, and ``ProjectionLearner`` warns. On points on
#: planes (Q = 3 to 7, 30 and 150 trajectories, 5 seeds) a row too many lowered E by at
#: most 0.02 E(0) and a true row by at least 0.11 E(0); on a sphere in R⁵ from 30
#: trajectories, where the refinement's 200 functions absorb most of the task motion, the
#: true rows rejected lowered it by 0.90–0.94 E(0) at 3.3–3.7 % not smooth
#: (``benchmarks/rank_identification.py --refine rank --task-weight auto --shares``,
#: ``benchmarks/sphere_kinds.py --n-action 5 --trajectories 30 --shares``).
RANK_DOUBT = 0.05
#: The refinement uses at most this many (randomly chosen) training rows: its Jacobian is
#: held whole, (rows × n_action) × (parameters).
REFINE_SAMPLES = 20_000
# Candidate bases whose held-out costs (shares of Σ‖u‖²) differ by less than this are
# equally good, and step 1's choice is kept: such differences are rounding (the costs of
# exactly representable null-space components are ~1e-28).
_COST_TIE = 1e-12
# Least-squares fits on the training blocks drop directions whose squared singular value
# there is below this (directions that live almost only on the held-out block).
_CV_RCOND = 1e-10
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
    basis_costs : ndarray of shape (n_candidates,) or None
        Held-out cost of each of step 1's candidate bases (:func:`smooth_basis_costs`);
        None when there was no choice (set by :func:`refine_with_null_space`).
    basis : int or None
        The index of the candidate whose basis gave Z (None: step 1's fitted basis).
    rank_costs : ndarray of shape (n_tried + 1,) or None
        E with 0, 1, … rows, each refined, as :func:`refine_rank` tried them (the last
        one the row it rejected, unless it ran out of rows); None when S was not chosen.
    rank_energies : ndarray of shape (n_tried + 1,) or None
        Σ‖Ñ u‖² / Σ‖u‖² of the same fits.
    """

    cost_before: float
    cost_after: float
    n_evaluations: int
    reason: str
    coefficients: NDArray[np.float64]
    basis_costs: NDArray[np.float64] | None = None
    basis: int | None = None
    rank_costs: NDArray[np.float64] | None = None
    rank_energies: NDArray[np.float64] | None = None


def _angle_problem(constraint, X, U, smooth, removal: float = 0.0):
    """E(θ) for the constant and state-dependent kinds, with its Gauss–Newton system.

    Row s at x_n spans the same space as its raw vector a_s,n = R_s â(W_s β(x_n)) together
    with the rows before it (the rows are a_1, a_2, … orthonormalised in turn), so Ñ_n =
    I − P_n with P_n the projector onto span(A_n), A_n = [a_1,n … a_S,n]. With A⁺ its
    pseudo-inverse and v_n = (I − P_n) u_n, a change dA gives
    d v_n = −(I − P_n) dA A⁺u_n − (A⁺)ᵀ dAᵀ v_n, hence for the angles of row s

        ∂v_n / ∂θ_s,n = −[(A⁺u_n)_s (I − P_n) + (A⁺)ᵀ_{:,s} v_nᵀ] R_s ∂â/∂θ  =: g_n,

    and ∂θ_s,n / ∂W_s = β(x_n): J_v has the per-sample product form g_n ⊗ β(x_n). For a
    field (kind ``"vector_field"``) a_s,n = R_s W_s β(x_n), and R_s replaces R_s ∂â/∂θ. The
    residual r = (I − Z Zᵀ) v projects across samples, so J = (I − Z Zᵀ) J_v and

        JᵀJ = J_vᵀJ_v − (ZᵀJ_v)ᵀ(ZᵀJ_v),    Jᵀr = J_vᵀ r.

    With ``removal`` = μ > 0 the residuals gain a block √μ (u_n − v_n), the motion the rows
    take out (:func:`refine_constraint`); its Jacobian is −√μ J_v, so JᵀJ gains μ J_vᵀJ_v
    and Jᵀr becomes J_vᵀ(r − √μ r₂), r₂ the new block.

    Returns ``evaluate`` (weights of shape (S·D, M), D = Q − 1 angles or Q field entries,
    → StructuredResiduals with r and g), ``system`` (→ JᵀJ, Jᵀr), the features β and the
    start.
    """
    features = (
        constraint.basis_.transform(X) if constraint.basis_ is not None else np.ones((len(X), 1))
    )
    n_rows, n_angles, n_features = np.shape(constraint.weights_)
    frames = constraint.frames_
    field = constraint.kind == "vector_field"
    start = np.array(constraint.weights_, dtype=np.float64).reshape(n_rows * n_angles, -1)
    root = float(np.sqrt(removal))

    def evaluate(weights) -> StructuredResiduals:
        n, q = U.shape
        # θ_s,d(x_n) of every row at once: one product with the stacked weights
        angles = (features @ weights.T).reshape(n, n_rows, n_angles)
        # the kind's own maps (cclearn._kinds) use other products for the angles; these
        # are kept so that refined angle rows stay bit for bit what they were
        if field:  # a_s = R_s v_s(x), v_s = W_s β(x): ∂a_s/∂v_s = R_s
            raw = np.stack([angles[:, s] @ frames[s].T for s in range(n_rows)], 2)
            d_raw = np.broadcast_to(frames[:, None], (n_rows, n, q, n_angles))
            d_raw = np.moveaxis(d_raw, 0, 2)
        else:
            raw = np.stack([unit_vector(angles[:, s]) @ frames[s].T for s in range(n_rows)], 2)
            d_raw = np.stack(
                [np.matmul(frames[s], unit_vector_jacobian(angles[:, s])) for s in range(n_rows)],
                axis=2,
            )  # (n, Q, S, D)
        # A⁺ = (AᵀA)⁻¹Aᵀ, (n, S, Q); the raw vectors are unit vectors (of norm about 1
        # for a field, whose start is a unit field), and a tiny ridge keeps the solve
        # defined where two of them meet (the span then loses a dimension)
        gram = np.einsum("nqs,nqt->nst", raw, raw) + _GRAM_RIDGE * np.eye(n_rows)
        pinv = np.linalg.solve(gram, np.swapaxes(raw, 1, 2))
        along = np.einsum("nsq,nq->ns", pinv, U)
        v = U - np.einsum("nqs,ns->nq", raw, along)
        complement = np.eye(q) - np.einsum("nqs,nsr->nqr", raw, pinv)
        # g = −[(A⁺u)_s (I − P) dA_s + (A⁺)ᵀ_{:,s} (vᵀ dA_s)], each factor contracted on
        # its own (two-operand products; a three-operand einsum loops over every index)
        d_flat = d_raw.reshape(n, q, -1)  # (n, Q, S·D)
        first = np.einsum("nqr,nrk->nqk", complement, d_flat).reshape(d_raw.shape)
        first *= along[:, None, :, None]
        v_d = np.einsum("nr,nrk->nk", v, d_flat).reshape(n, n_rows, n_angles)
        second = np.swapaxes(pinv, 1, 2)[:, :, :, None] * v_d[:, None, :, :]
        g = -(first + second).reshape(n, q, -1)
        residuals = v - smooth @ (smooth.T @ v)
        if removal > 0:  # the motion taken out, u − v, weighted by √μ
            return StructuredResiduals(
                np.concatenate([residuals, root * (U - v)], axis=1),
                np.concatenate([g, -root * g], axis=1),
            )
        return StructuredResiduals(residuals, g)

    def system(evaluated: StructuredResiduals):
        g, residuals = evaluated.g, evaluated.residuals
        if removal > 0:  # J_v from the first block; Jᵀr = J_vᵀ(r − √μ r₂)
            q = U.shape[1]
            g, residuals = g[:, :q], residuals[:, :q] - root * residuals[:, q:]
        n, q, p = g.shape
        # J_vᵀJ_v from its Kronecker structure (Σ_n g_nᵀg_n ⊗ β_nβ_nᵀ, blockwise): a
        # fifth of the products of the dense rowsᵀrows it replaces, in 40 % less time
        hessian = kronecker_gram(g, features)
        if removal > 0:
            hessian *= 1.0 + removal
        # ZᵀJ_v needs the rows of J_v, (n, Q·P·M); the projection acts on the sample
        # axis, per column
        rows = np.einsum("nqp,nm->nqpm", g, features).reshape(n, -1)
        projected = (smooth.T @ rows).reshape(-1, p * features.shape[1])  # (k·Q, P·M)
        # − (ZᵀJ_v)ᵀ(ZᵀJ_v): its upper triangle by syrk (projected.T is Fortran-ordered)
        size = projected.shape[1]
        upper = dsyrk(1.0, projected.T, c=np.zeros((size, size), order="F"), overwrite_c=1)
        hessian -= mirror_upper(upper)
        # Jᵀr = J_vᵀr (r is already projected): Σ_n (Σ_q r_nq g_nq) ⊗ β_n
        gradient = (np.einsum("nqp,nq->pn", g, residuals) @ features).ravel()
        return hessian, gradient

    return evaluate, system, features, start


def refine_constraint(constraint, X, U, smooth, removal: float = 0.0) -> Refinement:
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
    removal : float, default=0
        μ ≥ 0: minimise E(θ) + μ Σ‖u − Ñ_θ u‖², the non-smooth motion left plus μ times
        the motion the rows take out. E alone is flat along rows that also take out
        null-space motion (smooth, so E does not see it go); the term keeps, among rows
        that leave equally little non-smooth motion, the one that takes out the least,
        as a constraint does (used by :func:`rank_by_refinement` to choose S). With
        μ > 0 the costs returned are still E, before and after (after may then be the
        higher).

    Returns
    -------
    Refinement
    """
    total = float(np.sum(U**2))
    root = float(np.sqrt(removal))
    if removal > 0:
        E_before = _unexplained_share(_projected_actions(constraint, X, U), smooth, total)
    if constraint.kind == "selection":
        jacobians = call_jacobian(constraint.jacobian, X, constraint.n_action_, constraint.n_task_)
        shape = np.shape(constraint.selection_)

        def orthonormal(theta):  # Λ with orthonormal rows; their span is what matters
            return np.linalg.qr(np.reshape(theta, shape).T)[0].T

        def unexplained(theta):
            rows = selection_rows(orthonormal(theta), jacobians)
            projected = U - np.einsum("nsq,nsr,nr->nq", rows, rows, U)
            residuals = (projected - smooth @ (smooth.T @ projected)).ravel()
            if removal > 0:
                return np.concatenate([residuals, root * (U - projected).ravel()])
            return residuals

        start = np.ravel(constraint.selection_)
        before = float(np.sum(unexplained(start) ** 2)) / total
        result = least_squares(unexplained, start, method="trf", max_nfev=_MAX_NFEV)
        after, n_evaluations = float(np.sum(result.fun**2)) / total, int(result.nfev)
        reason = _LEAST_SQUARES_REASONS.get(result.status, "no_descent")
        if after <= before:
            constraint.selection_ = orthonormal(result.x)
    else:
        evaluate, system, features, start = _angle_problem(constraint, X, U, smooth, removal)
        before = float(np.sum(evaluate(start).residuals ** 2)) / total
        # our Levenberg–Marquardt with the projected Gauss–Newton system: MINPACK's dense
        # QR took ~1 s per iteration at 400 parameters and 7,500 residuals
        result = minimise(
            evaluate, features, start, max_iter=_MAX_ITER, ftol=1e-10, xtol=1e-10, system=system
        )
        after, n_evaluations, reason = result.cost / total, result.n_iter, result.reason
        if after <= before:
            constraint.weights_ = result.weights.reshape(np.shape(constraint.weights_))
    projected = _projected_actions(constraint, X, U)  # the kept fit: refined, or step 2's
    coefficients = (smooth.T @ projected).T
    if removal > 0:
        E_after = _unexplained_share(projected, smooth, total)
        return Refinement(E_before, E_after, n_evaluations, reason, coefficients)
    return Refinement(before, min(after, before), n_evaluations, reason, coefficients)


def _projected_actions(constraint, X, U) -> NDArray[np.float64]:
    """Ñ(x_n) u_n for the fitted ``constraint``, shape (n_samples, n_action)."""
    rows = constraint._rows(X)
    return U - np.einsum("nsq,nsr,nr->nq", rows, rows, U)


def non_smooth_energy(smooth: NDArray[np.float64], V: NDArray[np.float64]) -> float:
    """Σ_n ‖v_n − (Π_β v)_n‖², Π_β the least-squares projection onto the span of the
    orthonormal columns ``smooth`` over the samples (per action column): the motion of
    ``V`` (n_samples, n_action) that is not a smooth function of x."""
    return float(np.sum((V - smooth @ (smooth.T @ V)) ** 2))


def _unexplained_share(projected, smooth, total: float) -> float:
    """E: the share of ``total`` (Σ‖u‖²) in Ñ u (``projected``) outside the span of the
    orthonormal columns ``smooth``."""
    return non_smooth_energy(smooth, projected) / total


def held_out_error(smooth, Y, n_folds: int) -> float:
    """Cross-validated error of the least-squares fit of Y on the columns of ``smooth``.

    The rows are cut into ``n_folds`` contiguous blocks; each block is predicted from the
    fit on the others. Because the columns of ``smooth`` are orthonormal on all rows, the
    Gram matrix of the other blocks is I − Z_hᵀZ_h (Z_h the block's rows), so each fold
    costs one small solve.

    Parameters
    ----------
    smooth : ndarray of shape (n_samples, k)
        Orthonormal columns.
    Y : ndarray of shape (n_samples, n_action)
    n_folds : int
        At least 2, at most ``n_samples``.

    Returns
    -------
    float
        Σ over blocks of ‖Y_h − Z_h C_h‖², C_h fitted without block h.
    """
    n_samples, k = smooth.shape
    total = smooth.T @ Y
    edges = np.linspace(0, n_samples, n_folds + 1).astype(int)
    error = 0.0
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        block, targets = smooth[lo:hi], Y[lo:hi]
        gram = np.eye(k) - block.T @ block
        coefficients = np.linalg.lstsq(gram, total - block.T @ targets, rcond=_CV_RCOND)[0]
        error += float(np.sum((targets - block @ coefficients) ** 2))
    return error


def smooth_basis_costs(constraint, null_space, X, U) -> NDArray[np.float64]:
    """Held-out cost of explaining Ñu by each of step 1's candidate bases.

    For each candidate of a basis search in ``null_space`` (``n_basis`` or
    ``width_scale`` given as sequences), the smooth functions are that candidate's basis
    on X in its spectral coordinates, up to the rank its fit chose, and the cost is
    :func:`held_out_error` of Ñu on them, over ``null_space.n_folds`` blocks, divided by
    Σ‖u‖².

    Parameters
    ----------
    constraint : ConstraintModel
        Fitted; gives Ñ.
    null_space : NullSpaceComponent
        Fitted with several candidate bases, in this session (the candidates' fits are
        not saved with a model).
    X, U : ndarray
        Validated training data.

    Returns
    -------
    ndarray of shape (n_candidates,)
        In the order of ``null_space.candidates_``.
    """
    projected = _projected_actions(constraint, X, U)
    n_folds = min(int(null_space.n_folds), len(X))
    total = max(float(np.sum(U**2)), 1e-300)
    costs = []
    for index in range(null_space._candidate_count()):
        spectral, k = null_space._smooth_coordinates(X, index)
        costs.append(held_out_error(spectral.left[:, :k], projected, n_folds) / total)
    return np.array(costs)


def _choose_basis(null_space, costs) -> int:
    """The candidate with the lowest cost, unless step 1's own choice ties with it."""
    fitted = null_space.candidates_.index((null_space.n_basis_, null_space.width_scale_))
    best = int(np.argmin(costs))
    return best if costs[best] < costs[fitted] - _COST_TIE else fitted


def refine_with_null_space(
    constraint,
    null_space,
    X,
    U,
    random_state=None,
    *,
    update_null_space: bool = True,
    smooth_basis: int | None = None,
    linear_features: bool = False,
) -> Refinement | None:
    """Refine ``constraint`` with the smooth basis of a fitted step 1, in place.

    The smooth functions are ``null_space``'s basis on X in its spectral coordinates, up
    to the rank it chose. When step 1 searched several bases (and was fitted in this
    session), the basis is instead the candidate's with the lowest
    :func:`smooth_basis_costs` at step 2's Ñ (step 1's choice when they tie). With
    ``update_null_space`` the fit of ``null_space`` becomes that candidate's, with the
    refined ũ_ns (the smooth fit of Ñ u) as its weights. At most :data:`REFINE_SAMPLES`
    rows (a random subset) are used.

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
    smooth_basis : int or None, default=None
        Instead of step 1's basis, measure Ñ u against this many RBFs of their own
        (:func:`rbf_smooth_functions`, with x appended when ``linear_features``); step 1
        is then left as it is (``update_null_space`` has no effect).
    linear_features : bool, default=False
        With ``smooth_basis``: append x to those RBFs.

    Returns
    -------
    Refinement or None
        None when there is no constraint to refine (Ñ = I).
    """
    if constraint.n_constraints_ == 0:
        return None
    X, U = _refinement_rows(X, U, random_state)
    # one BLAS thread: the same seed then gives the same model whatever the thread count
    # (the SVD of the smooth basis differed in its last bits between 1 and 2 threads
    # with NumPy 1.24's OpenBLAS)
    with single_threaded_blas():
        if smooth_basis is not None:
            smooth = rbf_smooth_functions(X, smooth_basis, linear_features, random_state)
            return refine_constraint(constraint, X, U, smooth)
        spectral, k, costs, choice = _smooth_functions(null_space, constraint, X, U)
        result = refine_constraint(constraint, X, U, spectral.left[:, :k])
    _finish(result, null_space, spectral, costs, choice, update_null_space)
    return result


def refinement_smooth_functions(null_space, X, U, smooth_basis, linear_features, random_state):
    """The rows and the smooth functions a refinement weighs Ñ u on: step 1's spectral
    coordinates (after :func:`refine_with_null_space` or :func:`refine_rank` updated
    ``null_space`` to the basis they chose), or with ``smooth_basis`` the RBFs of
    :func:`rbf_smooth_functions`, on the rows of :func:`_refinement_rows`.

    Returns
    -------
    X : ndarray of shape (m, n_state)
    U : ndarray of shape (m, n_action)
    smooth : ndarray of shape (m, k)
        Orthonormal columns.
    """
    X, U = _refinement_rows(X, U, random_state)
    with single_threaded_blas():
        if smooth_basis is not None:
            return X, U, rbf_smooth_functions(X, smooth_basis, linear_features, random_state)
        spectral, k = null_space._smooth_coordinates(X)
    return X, U, spectral.left[:, :k]


def _refinement_rows(X, U, random_state):
    """X and U, or a random :data:`REFINE_SAMPLES` of their rows when there are more."""
    if len(X) <= REFINE_SAMPLES:
        return X, U
    rows = np.sort(make_rng(random_state).choice(len(X), REFINE_SAMPLES, replace=False))
    return X[rows], U[rows]


#: Kernel widths tried by :func:`rbf_smooth_functions`, widest first (multiples of the
#: mean distance between centres).
SMOOTH_WIDTHS = (1.0, 0.5**0.5, 0.5, 0.5**1.5, 0.25)


def rbf_smooth_functions(X, n_basis: int, linear_features: bool, random_state):
    """Orthonormal columns spanning ``n_basis`` normalised RBFs on X (k-means centres,
    with x appended when ``linear_features``): smooth functions of the refinement chosen
    by their number instead of taken from step 1 (``ProjectionLearner(refine_basis=…)``).

    The kernels are the widest of :data:`SMOOTH_WIDTHS` whose features keep every
    direction (singular values above 1e-10 times the largest): at the usual width many
    RBFs are nearly collinear (on a whole sphere, 200 of them with x span only 124
    directions, against all 203 at half the width: ``python
    benchmarks/sphere_refine_basis.py --directions``), and a direction lost is a function
    the criterion cannot use (``benchmarks/sphere_kinds.py``).

    Returns
    -------
    ndarray of shape (n_samples, k)
        :func:`cclearn._linalg.column_space` of the chosen features.
    """
    n_basis = min(n_basis, len(X))
    centres = RadialBasis(n_basis).fit(X, make_rng(random_state)).centres
    best = None
    for width in SMOOTH_WIDTHS:
        basis = RadialBasis(n_basis, width_scale=width, linear_features=linear_features)
        basis.set_params(centres, None, X)
        features = basis.transform(X)
        smooth = column_space(features)
        if best is None or smooth.shape[1] > best.shape[1]:
            best = smooth
        if smooth.shape[1] == min(features.shape):
            break
    return best


def _smooth_functions(null_space, basis_from, X, U):
    """Step 1's spectral coordinates on X and their rank, with the candidate basis chosen
    by :func:`smooth_basis_costs` at ``basis_from``'s Ñ when step 1 searched several (and
    ``basis_from`` is given); also those costs and the choice (None: step 1's own)."""
    costs, choice = None, None
    if basis_from is not None and null_space._candidate_count() > 1:
        costs = smooth_basis_costs(basis_from, null_space, X, U)
        choice = _choose_basis(null_space, costs)
    spectral, k = null_space._smooth_coordinates(X, choice)
    return spectral, k, costs, choice


def _finish(result, null_space, spectral, costs, choice, update_null_space) -> None:
    """Record the basis choice on ``result``; with ``update_null_space`` make step 1 that
    candidate's fit, with the refined ũ_ns as its weights."""
    result.basis_costs, result.basis = costs, choice
    if update_null_space:
        if choice is not None:
            null_space._adopt_candidate(choice)
        null_space.weights_ = spectral.to_weights(result.coefficients)


def first_rows(constraint, n_rows: int):
    """A copy of the fitted ``constraint`` with only its first ``n_rows`` vectors.

    Algorithm 1 fits the vectors one at a time, each given those before it, so the first
    ``n_rows`` are the fit it would have returned had it stopped there.
    """
    if not 0 <= n_rows <= constraint.n_constraints_:
        raise ValueError(f"n_rows must be from 0 to {constraint.n_constraints_}; got {n_rows!r}.")
    part = copy.deepcopy(constraint)
    part.weights_ = constraint.weights_[:n_rows].copy()
    part.frames_ = constraint.frames_[:n_rows].copy()
    part.n_constraints_ = n_rows
    if constraint.kind == "selection":
        part.selection_ = constraint.selection_[:n_rows].copy()
    # Algorithm 1 did not choose this S: its rows' task contrasts are not this fit's
    part.task_contrasts_ = None
    return part


def refine_rank(
    full,
    null_space,
    X,
    U,
    *,
    share: float = RANK_SHARE,
    tol: float = RANK_TOL,
    random_state=None,
    basis_from=None,
    update_null_space: bool = True,
    smooth_basis: int | None = None,
    linear_features: bool = False,
    removal: float = 0.0,
):
    """Choose S with the refinement's criterion (beyond the paper; see the module notes).

    For S = 1, 2, … the first S vectors of ``full`` are refined (:func:`refine_constraint`)
    and give E(S), the share of Σ‖u‖² in Ñ u that no smooth function of x explains, and
    P(S) = Σ‖Ñ u‖² / Σ‖u‖². The S-th row is kept if the motion it takes out of Ñ u is not
    smooth: E(S − 1) − E(S) > ``share`` × (P(S − 1) − P(S)), and more than ``tol`` × E(0);
    the first row that fails ends the search. Why this identifies S where eq. (9) on step
    1's ũ_ns does not: a missing constraint row leaves its task motion, which varies
    between demonstrations and so is not a function of x, in Ñ u; a row too many takes
    out null-space motion only (N_S+1 A⁺ = 0, so N_S+1 u = N_S+1 π), which is smooth,
    and lowers E by no more than the basis misfit of that motion. Neither depends on
    ũ_ns: where step 1 shrinks ũ_ns (two or more free directions), eq. (9) takes the
    motion it missed for a constraint, E does not.

    Parameters
    ----------
    full : ConstraintModel
        Fitted with as many vectors as S may need (``n_constraints`` at its maximum), of a
        kind in :data:`REFINABLE_KINDS`. Not modified.
    null_space : NullSpaceComponent
        Fitted step 1: its basis gives the smooth functions.
    X : ndarray of shape (n_samples, n_state)
    U : ndarray of shape (n_samples, n_action)
        Validated training data.
    share : float, default=RANK_SHARE
        The least share of the motion a row takes out of Ñ u that must not be smooth.
    tol : float, default=RANK_TOL
        The least fall of E a row must bring, as a share of E(0).
    random_state : int, RandomState instance or None
        Draws the subset, when there are more rows than :data:`REFINE_SAMPLES`.
    basis_from : ConstraintModel or None
        When step 1 searched several bases, the fit whose Ñ chooses among them (as in
        :func:`refine_with_null_space`); None keeps step 1's basis.
    update_null_space : bool, default=True
        Replace ``null_space.weights_`` by the refined ũ_ns of the S chosen.
    smooth_basis, linear_features
        As in :func:`refine_with_null_space`: RBFs of their own instead of step 1's
        basis (step 1 is then left as it is).
    removal : float, default=0
        μ ≥ 0: the rows tried are refined with μ times the motion they take out
        (:func:`refine_constraint`), which keeps a row from tilting into null-space
        motion that E cannot see it take, and the rows kept are then refined on E alone
        (:func:`rank_by_refinement`). 0 is the plain rule.

    Returns
    -------
    constraint : ConstraintModel
        The first S vectors of ``full``, refined.
    refinement : Refinement
        Of that fit, with ``rank_costs`` and ``rank_energies``; for S = 0,
        ``cost_before`` = ``cost_after`` = E(0).
    """
    for name, value in (("share", share), ("tol", tol), ("removal", removal)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
            raise ValueError(f"{name} must be a finite number >= 0; got {value!r}.")
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a finite number >= 0; got {value!r}.")
    X, U = _refinement_rows(X, U, random_state)
    with single_threaded_blas():
        if smooth_basis is not None:
            smooth = rbf_smooth_functions(X, smooth_basis, linear_features, random_state)
            return rank_by_refinement(full, X, U, smooth, share, tol, removal=removal)
        spectral, k, costs, choice = _smooth_functions(null_space, basis_from, X, U)
        kept, result = rank_by_refinement(
            full, X, U, spectral.left[:, :k], share, tol, removal=removal
        )
    _finish(result, null_space, spectral, costs, choice, update_null_space)
    return kept, result


def rank_by_refinement(
    full, X, U, smooth, share=RANK_SHARE, tol=RANK_TOL, stop=True, removal: float = 0.0
):
    """The rule of :func:`refine_rank` on given smooth functions (its parameters).

    With ``stop=False`` every row of ``full`` is refined and recorded, and the rule only
    chooses which are kept (for measuring its margins: ``benchmarks/``). With
    ``removal`` = μ > 0 each trial is refined with μ times the motion its rows take out
    (:func:`refine_constraint`), and the rows kept are then refined on E alone.

    Returns
    -------
    constraint : ConstraintModel
        The first S vectors of ``full``, refined.
    refinement : Refinement
        Of that fit, with ``rank_costs`` and ``rank_energies`` of every row tried.
    """
    total = max(float(np.sum(U**2)), 1e-300)
    unexplained = _unexplained_share(U, smooth, total)
    kept = first_rows(full, 0)
    result = Refinement(unexplained, unexplained, 0, "no_constraint", (smooth.T @ U).T)
    rank_costs, rank_energies, searching = [unexplained], [1.0], True
    for n_rows in range(1, full.n_constraints_ + 1):
        part = first_rows(full, n_rows)
        trial = refine_constraint(part, X, U, smooth, removal)
        energy = float(np.sum(_projected_actions(part, X, U) ** 2)) / total
        rank_costs.append(trial.cost_after)
        rank_energies.append(energy)
        if _rejection(rank_costs, rank_energies, n_rows, share, tol) is not None:
            searching = False
            if stop:
                break
        if searching:
            kept, result = part, trial
    if removal > 0 and kept.n_constraints_ > 0:
        # μ chose S; the rows kept go to E's own minimum from where μ left them
        result = refine_constraint(kept, X, U, smooth)
    result.rank_costs, result.rank_energies = np.array(rank_costs), np.array(rank_energies)
    return kept, result


def _rejection(rank_costs, rank_energies, row: int, share: float, tol: float) -> str | None:
    """Why the rule of :func:`rank_by_refinement` rejects row ``row`` (1, 2, …) of a trace:
    ``"too little"`` if it lowered E by at most ``tol`` × E(0), ``"smooth"`` if the motion
    it took out was at most ``share`` not smooth; None if the row is kept."""
    fall = rank_costs[row - 1] - rank_costs[row]
    if fall <= tol * rank_costs[0]:
        return "too little"
    if fall <= share * (rank_energies[row - 1] - rank_energies[row]):
        return "smooth"
    return None


def doubtful_rejection(
    rank_costs, rank_energies, n_kept: int, share: float = RANK_SHARE, tol: float = RANK_TOL
) -> tuple[float, float] | None:
    """Whether the row :func:`rank_by_refinement` rejected after keeping ``n_kept`` looks
    like a constraint row all the same.

    Returns
    -------
    (share_not_smooth, fall) or None
        For a row the rule rejected as smooth (:func:`_rejection`) that lowered E by at
        least :data:`RANK_DOUBT` × E(0): the share of the motion it took out that was not
        smooth, and its fall of E as a share of E(0). None if every row was kept, the row
        was rejected for lowering E by almost nothing, or it lowered E as little as a row
        too many does.
    """
    row = n_kept + 1
    if len(rank_costs) <= row:  # every row was kept
        return None
    if _rejection(rank_costs, rank_energies, row, share, tol) != "smooth":
        return None
    fall = (rank_costs[n_kept] - rank_costs[row]) / rank_costs[0]
    if fall < RANK_DOUBT:
        return None
    return float(non_smooth_shares(rank_costs, rank_energies)[n_kept]), fall


def rank_trace_text(rank_costs, rank_energies) -> str:
    """The rows :func:`rank_by_refinement` tried, in words: each one's fall of E as a share
    of E(0) and the share of the motion it took out that was not smooth (what
    :data:`RANK_DOUBT` and :data:`RANK_SHARE` are held against; ``benchmarks/``)."""
    costs = np.asarray(rank_costs, dtype=float)
    falls = np.round(-np.diff(costs) / max(costs[0], 1e-300), 4)
    shares = np.round(non_smooth_shares(costs, rank_energies), 4)
    return f"rows tried: fall of E / E(0) {falls}, not smooth {shares}"


def non_smooth_shares(rank_costs, rank_energies) -> NDArray[np.float64]:
    """Per row tried: the share of the motion it took out of Ñ u that was not smooth,
    (E(S − 1) − E(S)) / (P(S − 1) − P(S)), from a refinement's ``rank_costs`` and
    ``rank_energies``."""
    falls = -np.diff(np.asarray(rank_costs, dtype=float))
    taken = -np.diff(np.asarray(rank_energies, dtype=float))
    return falls / np.maximum(taken, 1e-300)
