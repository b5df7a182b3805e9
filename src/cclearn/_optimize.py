"""Levenberg–Marquardt for residuals whose Jacobian rows are outer products.

Every objective in cclearn is a sum of squared residuals r_{n,k} whose derivative with
respect to a weight matrix W (P × M) factors as

    ∂r_{n,k} / ∂W_{p,m} = g_{n,k,p} · f_{n,m},

a small vector g per residual times the feature vector f_n = β(x_n). The Gauss–Newton
matrix is then JᵀJ = Σ_n Σ_k (g_{n,k} g_{n,k}ᵀ) ⊗ (f_n f_nᵀ), which this module forms in
blocks of samples with BLAS (memory linear in the number of samples); the damped systems
are solved by Cholesky inside a trust region, as in MINPACK (see :func:`minimise`).

Why not :func:`scipy.optimize.least_squares`: on the three-link-arm problem (2,500
samples × 300 weights) MINPACK's ``method="lm"`` spent 50–150 ms per iteration on its
dense QR, and ``method="trf"`` with a matrix-free LSMR solver took many more, inexact,
steps to reach a worse solution. The normal
equations cost a few milliseconds per iteration here (``benchmarks/step1_solvers.py`` holds
the two side by side on the arm). The tests check that this solver
reaches the same minima as ``least_squares(method="lm")`` on problems small enough for
both.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._lapack import (
    cholesky_lower,
    cholesky_solve_lower,
    syrk_upper,
    triangular_solve_transposed,
)
from ._threads import thread_map

__all__ = [
    "LMResult",
    "SCREEN_SAMPLES",
    "STOP_REASONS",
    "Screened",
    "StructuredResiduals",
    "gauss_newton_system",
    "kronecker_gram",
    "lowest_cost",
    "minimise",
    "mirror_upper",
    "screen_and_refine",
    "screening_subset",
    "summarise_reasons",
]


def _norm(vector: NDArray[np.float64]) -> float:
    """‖vector‖₂ of a 1-D array: what ``np.linalg.norm`` computes (√(v·v)), without its
    dispatch, which cost more than the product on these small vectors."""
    return math.sqrt(float(vector.dot(vector)))


# Rows of the dense Jacobian block formed at once (rows × parameters doubles).
_BLOCK_ENTRIES = 4_000_000
# Doubles in each temporary of :func:`kronecker_gram`'s blocks of samples: small enough to
# stay in the cache (on the refinement's system, 2,500 samples × 1,000 entries at once took
# 15–28 ms against 11.5 ms in blocks of 512 samples)
_CACHE_ENTRIES = 2**19
#: Starts are screened (:func:`screen_and_refine`) on a random subset of at most this many
#: rows: step 1's first stage and the state-dependent vectors of step 2.
SCREEN_SAMPLES = 5_000


#: Why :func:`minimise` stopped, as reported by ``LMResult.reason`` and the estimators'
#: ``stop_reason_``.
STOP_REASONS = {
    "ftol": "an accepted step lowered the cost by less than ftol times the cost",
    "xtol": "the step became smaller than xtol times the size of the weights",
    "cost_floor": "the cost reached the floor (a zero-residual fit)",
    "max_iter": "the iteration cap was reached before a convergence test passed",
    "gtol": "the gradient became negligible (scipy.optimize.least_squares, in cclearn._refine)",
    "no_descent": "no damped step lowered the cost (a minimum to machine precision)",
    "no_constraint": "S = 0 was chosen: there is no constraint to refine (cclearn._refine)",
}


@dataclass
class LMResult:
    """Outcome of :func:`minimise`.

    Attributes
    ----------
    weights : ndarray of shape (P, M)
    cost : float
        ``Σ residuals²`` at ``weights``.
    n_iter : int
        Iterations run (each one Jacobian evaluation).
    reason : str
        A key of :data:`STOP_REASONS`.
    """

    weights: NDArray[np.float64]
    cost: float
    n_iter: int
    reason: str


def summarise_reasons(reasons: list[str]) -> str:
    """One stopping reason for a fit made of several Levenberg–Marquardt runs.

    ``"max_iter"`` if any run hit its cap (the fit may not have converged), else the most
    frequent reason (ties: the first seen); ``"none"`` if there were no runs.
    """
    if not reasons:
        return "none"
    if "max_iter" in reasons:
        return "max_iter"
    return max(dict.fromkeys(reasons), key=reasons.count)


@dataclass
class StructuredResiduals:
    """Residuals r (n_samples, n_residuals) and the factors g (n_samples, n_residuals, P).

    ``∂ residuals[n, k] / ∂ W[p, m] = g[n, k, p] * features[n, m]``.
    """

    residuals: NDArray[np.float64]
    g: NDArray[np.float64]


def gauss_newton_system(
    evaluated: StructuredResiduals, features: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Form JᵀJ (P·M × P·M) and Jᵀr (P·M,) without holding the whole Jacobian.

    Parameters
    ----------
    evaluated : StructuredResiduals
    features : ndarray of shape (n_samples, M)

    Returns
    -------
    hessian : ndarray of shape (P*M, P*M)
    gradient : ndarray of shape (P*M,)
        Jᵀr, half the gradient of the cost Σ r².
    """
    g, r = evaluated.g, evaluated.residuals
    n_samples, n_residuals, n_outputs = g.shape
    n_params = n_outputs * features.shape[1]
    gradient = (np.einsum("nkp,nk->pn", g, r) @ features).ravel()
    hessian = None
    block = max(1, _BLOCK_ENTRIES // max(1, n_residuals * n_params))
    for start in range(0, n_samples, block):  # blocks of samples bound the memory
        stop = min(start + block, n_samples)
        rows = np.einsum("nkp,nm->nkpm", g[start:stop], features[start:stop]).reshape(-1, n_params)
        # the upper triangle of rowsᵀrows by BLAS syrk, written into zeros so that the
        # lower triangle is known to be 0 (without the GIL: fold paths run in threads)
        upper = syrk_upper(rows)
        if hessian is None:
            hessian = upper
        else:
            hessian += upper
    return mirror_upper(hessian), gradient


def mirror_upper(upper: NDArray[np.float64]) -> NDArray[np.float64]:
    """The symmetric matrix with the upper triangle of ``upper``.

    U + Uᵀ with U's diagonal put back: cheaper than masking with ``np.triu``, and the
    same numbers, every entry being one value plus an exact 0.

    Parameters
    ----------
    upper : ndarray of shape (P, P)
        Zero below the diagonal (a ``syrk`` result written into zeros).

    Returns
    -------
    ndarray of shape (P, P)
    """
    diagonal = upper.diagonal().copy()
    symmetric = upper + upper.T
    np.fill_diagonal(symmetric, diagonal)
    return symmetric


def kronecker_gram(g: NDArray[np.float64], features: NDArray[np.float64]) -> NDArray[np.float64]:
    """JᵀJ for Jacobian rows g_{n,k} ⊗ f_n, from its Kronecker structure.

    JᵀJ = Σ_n G_n ⊗ f_n f_nᵀ with G_n = Σ_k g_{n,k} g_{n,k}ᵀ (P × P), so block (a, b) is
    Fᵀ diag(G_{:,a,b}) F. That is P(P+1)/2 · N · M² products (one GEMM for all blocks),
    against K · N · (P·M)² for the product of the rows of J (half that by ``syrk``, which
    OpenBLAS here runs no faster than the full GEMM at these sizes): for the refinement
    (K = n_action = 3, P = 4, M = 100, N = 2,500) 4.8× fewer, measured 2.6× faster. With
    K = 1 (steps 1 and 2) :func:`gauss_newton_system`'s ``syrk`` on the rows is the
    cheaper, and those fits keep it.

    Parameters
    ----------
    g : ndarray of shape (n_samples, K, P)
    features : ndarray of shape (n_samples, M)

    Returns
    -------
    ndarray of shape (P*M, P*M)
        Symmetric (the upper triangle, mirrored), parameters ordered (p, m) as in
        :func:`gauss_newton_system`.
    """
    n_samples, _, n_outputs = g.shape
    n_features = features.shape[1]
    first, second = np.triu_indices(n_outputs)  # the blocks (a, b), a ≤ b
    n_pairs = len(first)
    pairs = np.einsum("nka,nkb->nab", g, g)[:, first, second]  # G_n[a, b], (n, pairs)
    blocks = np.zeros((n_features, n_pairs * n_features))
    chunk = max(1, _CACHE_ENTRIES // (n_pairs * n_features))
    for start in range(0, n_samples, chunk):
        f = features[start : start + chunk]
        # [G_n,ab f_n] for every pair side by side: one GEMM gives every block at once
        weighted = np.einsum("nc,nm->ncm", pairs[start : start + chunk], f)
        blocks += f.T @ weighted.reshape(len(f), -1)
    blocks = blocks.reshape(n_features, n_pairs, n_features).transpose(1, 0, 2)
    gram = np.zeros((n_outputs, n_features, n_outputs, n_features))
    gram[first, :, second, :] = blocks
    gram = gram.reshape(n_outputs * n_features, -1)
    # only the blocks a ≤ b were filled: mirror the upper triangle (whose diagonal blocks
    # are each one GEMM's, symmetric up to rounding) into the lower one
    return mirror_upper(np.triu(gram))


class _DampedSystem:
    """The scaled Gauss–Newton system of one iteration, and its Levenberg–Marquardt steps.

    With H̃ = D⁻¹ H D⁻¹ and g̃ = D⁻¹ g (``scaled_hessian`` and ``scaled_gradient``), the
    step is p(λ) = −(H̃ + λI)⁻¹ g̃. :func:`minimise` asks for one step per trust radius
    tried in the iteration, each a search over λ that starts with the Gauss–Newton step
    p(0). Every p(λ) is computed once and kept: on the three-link arm a third of the
    factorisations were repeats, of λ = 0 for every radius, and of the same λ again and
    again where the search cannot move (at the floor on λ, with a singular H̃).
    """

    def __init__(self, scaled_hessian: NDArray[np.float64], scaled_gradient: NDArray[np.float64]):
        self.hessian, self.gradient = scaled_hessian, scaled_gradient
        self.diagonal = scaled_hessian.diagonal()  # a read-only view
        self._shifted = np.empty_like(scaled_hessian, order="F")
        self._trials: dict[float, tuple[NDArray[np.float64], float] | None] = {}

    def _solve(self, lam: float) -> tuple[NDArray[np.float64], float] | None:
        """p(λ) and ‖L⁻¹p(λ)‖ (L the Cholesky factor of H̃ + λI), or None if H̃ + λI is
        not positive definite.

        H̃ + λI is formed without λI: the diagonal is shifted in a copy (the same values
        as adding λ times the identity). LAPACK is called directly: these systems are
        small and solved thousands of times a fit, where SciPy's checking wrappers cost
        more than the factorisation (the same routines, so the same numbers), and
        through :mod:`cclearn._lapack`, which releases the GIL.
        """
        if lam in self._trials:
            return self._trials[lam]
        shifted = self._shifted
        shifted[...] = self.hessian
        shifted.flat[:: len(self.diagonal) + 1] = self.diagonal + lam
        info = cholesky_lower(shifted)  # L in the lower triangle of ``shifted``
        trial = None
        if info == 0:  # else not positive definite (info > 0)
            step = -cholesky_solve_lower(shifted, self.gradient)
            # q = L⁻¹p for Moré's update of λ, solved as the transposed system of the
            # upper triangular Lᵀ, copied to Fortran order: the call that
            # scipy.linalg.solve_triangular makes for a C-ordered L, whose rounding the
            # fits were tuned with, without its checks, which cost more than the solve
            q = triangular_solve_transposed(np.asfortranarray(shifted.T), step)
            trial = (step, _norm(q))
        self._trials[lam] = trial
        return trial

    def step(self, radius: float, damping: float) -> tuple[NDArray[np.float64] | None, float]:
        """The Levenberg–Marquardt step of length about ``radius`` in scaled coordinates.

        The Gauss–Newton step (λ = 0) if it lies inside the trust region, else the λ with
        ‖p(λ)‖ = radius (within 10 %), found by Moré's safeguarded Newton iteration on
        1/‖p(λ)‖, starting from the previous λ (``damping``). Each new trial λ costs one
        Cholesky factorisation. If the last λ tried does not factorise, the step of the
        last one that did is returned with its λ.

        Returns
        -------
        p : ndarray of shape (P,) or None
            The scaled step (the weights move by p / D), or None if no λ tried gave a
            factorisation.
        damping : float
            The λ used.
        """
        trial = self._solve(0.0)
        if trial is not None:
            step = trial[0]
            if np.isfinite(step).all() and _norm(step) <= 1.1 * radius:
                return step, 0.0
        gradient_norm = _norm(self.gradient)
        lower, upper = 0.0, gradient_norm / radius
        floor = 1e-12 * (1.0 + float(np.max(self.diagonal)))
        lam = min(max(damping, floor), upper) if damping > 0 else max(floor, 1e-3 * upper)
        step, factorised = None, None
        for _ in range(12):
            trial = self._solve(lam)
            if trial is None:  # not positive definite at this λ: move up
                step = None
                lower, lam = lam, max(2.0 * lam, floor)
                continue
            step, q_norm = trial
            factorised = step, lam
            length = _norm(step)
            if abs(length - radius) <= 0.1 * radius:
                break
            if length > radius:
                lower = max(lower, lam)
            else:
                upper = min(upper, lam)
            candidate = lam + (length / q_norm) ** 2 * (length - radius) / radius
            lam = candidate if lower < candidate < upper else 0.5 * (lower + upper)
            lam = max(lam, floor)
        if step is None and factorised is not None:
            # the last λ tried did not factorise but an earlier one did: the search ended
            # at the edge of positive definiteness (rounding leaves a rank-deficient JᵀJ
            # slightly indefinite, and a step longer than the radius needs λ → 0). Take
            # the last step that exists rather than none, which would end the fit
            return factorised
        return step, lam


def minimise(
    evaluate: Callable[[NDArray[np.float64]], StructuredResiduals],
    features: NDArray[np.float64],
    start: NDArray[np.float64],
    *,
    max_iter: int = 100,
    ftol: float = 1e-10,
    xtol: float = 1e-10,
    cost_floor: float = 0.0,
    system: Callable[[StructuredResiduals], tuple[NDArray, NDArray]] | None = None,
) -> LMResult:
    """Minimise ``Σ residuals²`` over a weight matrix by Levenberg–Marquardt.

    The trust-region form of MINPACK's ``lmder`` (Moré 1978): steps are taken in the
    coordinates scaled by D = √diag(JᵀJ) (its running maximum over iterations), their
    length bounded by a radius that grows after good steps and shrinks after poor ones;
    the damping λ that meets the radius is found by :meth:`_DampedSystem.step`. JᵀJ and Jᵀr
    come from :func:`gauss_newton_system` (never the whole Jacobian).

    Parameters
    ----------
    evaluate : callable
        Maps weights of shape (P, M) to :class:`StructuredResiduals`.
    features : ndarray of shape (n_samples, M)
    start : ndarray of shape (P, M)
    max_iter : int, default=100
        Cap on iterations (each one Jacobian and one or more residual evaluations).
    ftol : float
        Stop when an accepted step lowers the cost by less than ``ftol`` times the cost.
    xtol : float
        Stop when the step (or the trust region) is smaller than ``xtol`` times the size
        of the scaled weights.
    cost_floor : float, default=0
        Stop as soon as the cost is at or below this value (a zero-residual problem
        otherwise creeps towards 0 in ever smaller relative steps).
    system : callable, optional
        Maps the evaluated residuals to (JᵀJ, Jᵀr) when the Jacobian is not the plain
        per-sample product that :func:`gauss_newton_system` assumes (used by
        :mod:`cclearn._refine`, whose residuals are projected across samples).

    Returns
    -------
    LMResult
        The weights, their cost, the iterations run and why the loop stopped.
    """
    shape = start.shape
    weights = start.astype(np.float64, copy=True)
    current = evaluate(weights)
    cost = float(np.sum(current.residuals**2))
    running_diagonal = None
    radius = None
    damping = 0.0
    for iteration in range(max_iter):
        if cost <= cost_floor:
            return LMResult(weights, cost, iteration, "cost_floor")
        if system is None:
            hessian, gradient = gauss_newton_system(current, features)
        else:
            hessian, gradient = system(current)
        diagonal = hessian.diagonal()
        running_diagonal = (
            diagonal.copy() if running_diagonal is None else np.maximum(running_diagonal, diagonal)
        )
        scale = np.sqrt(np.maximum(running_diagonal, 1e-12 * max(running_diagonal.max(), 1e-300)))
        size = _norm(scale * weights.ravel())
        if radius is None:
            radius = 100.0 * size if size > 0 else 100.0
        # the scaled system is the same for every radius tried in this iteration
        damped = _DampedSystem(hessian / np.outer(scale, scale), gradient / scale)
        while True:
            step, damping = damped.step(radius, damping)
            if step is None or not np.isfinite(step).all():
                return LMResult(weights, cost, iteration + 1, "no_descent")
            change = step / scale
            trial_weights = weights + change.reshape(shape)
            trial = evaluate(trial_weights)
            trial_cost = float(np.sum(trial.residuals**2))
            # reduction predicted by the quadratic model of Σ r²
            predicted = -(2.0 * gradient @ change + change @ (hessian @ change))
            actual = cost - trial_cost
            ratio = actual / predicted if predicted > 0 and np.isfinite(trial_cost) else -1.0
            length = _norm(step)
            if ratio < 0.25:
                radius = 0.5 * min(radius, length)
            elif ratio > 0.75 or damping == 0.0:
                radius = max(radius, 2.0 * length)
            if ratio > 1e-4 and actual > 0:
                break
            if radius <= xtol * size or radius == 0.0:
                return LMResult(weights, cost, iteration + 1, "xtol")
        small_step = length <= xtol * (size + xtol)
        weights, current = trial_weights, trial
        converged = actual <= ftol * cost
        cost = trial_cost
        if converged:
            return LMResult(weights, cost, iteration + 1, "ftol")
        if small_step:
            return LMResult(weights, cost, iteration + 1, "xtol")
    if cost <= cost_floor:
        return LMResult(weights, cost, max_iter, "cost_floor")
    return LMResult(weights, cost, max_iter, "max_iter")


def screening_subset(
    n_rows: int, rng: np.random.Generator, size: int = SCREEN_SAMPLES
) -> NDArray[np.intp]:
    """Sorted indices of at most ``size`` rows drawn without replacement (all rows, and no
    draw, when there are no more than ``size``)."""
    if n_rows <= size:
        return np.arange(n_rows)
    return np.sort(rng.choice(n_rows, size, replace=False))


#: A residual problem of one start on some rows: ``problem(start, rows)`` gives the
#: ``evaluate`` and ``features`` of :func:`minimise` on those rows and the weights to start
#: the screening from.
Problem = Callable[[Any, Any], tuple[Callable, NDArray[np.float64], NDArray[np.float64]]]


@dataclass
class Screened:
    """Outcome of :func:`screen_and_refine`.

    Attributes
    ----------
    index : int
        The chosen start.
    result : LMResult
        Its refinement on all rows.
    n_iter : int
        Iterations of every screening run and of the refinement.
    """

    index: int
    result: LMResult
    n_iter: int


def lowest_cost(results: Sequence[LMResult]) -> int:
    """The default choice of :func:`screen_and_refine`: the first lowest cost."""
    return min(range(len(results)), key=lambda i: results[i].cost)


def screen_and_refine(
    starts: Sequence[Any],
    problem: Problem,
    n_rows: int,
    rng: np.random.Generator | None,
    *,
    screen_iter: int,
    refine_iter: int,
    subset_size: int | None = SCREEN_SAMPLES,
    choose: Callable[[Sequence[LMResult]], int] = lowest_cost,
    n_jobs: int | None = None,
    **options,
) -> Screened:
    """Fit every start briefly on a random subset of rows, refine the chosen one on all.

    A nonlinear least-squares fit from several starts is mostly spent in the basins that
    lose; ``screen_iter`` Levenberg–Marquardt iterations on at most ``subset_size`` rows
    tell the basins apart, and only the chosen start gets ``refine_iter`` more on every
    row, from its screened weights.

    Parameters
    ----------
    starts : sequence
        Whatever identifies a start to ``problem`` (weights, or a direction that fixes a
        frame).
    problem : callable
        ``problem(start, rows) -> (evaluate, features, weights)`` (see :func:`minimise`);
        ``rows`` is an index array or ``slice(None)`` for all rows.
    n_rows : int
        Rows of the problem.
    rng : numpy.random.Generator or None
        Draws the subset (see :func:`screening_subset`); unused when no subset is drawn.
    screen_iter, refine_iter : int
        Iterations of each screening run and of the refinement.
    subset_size : int or None, default=SCREEN_SAMPLES
        Rows of the screening subset; None screens on all rows (for a caller whose
        starts are already built on a subset it drew itself).
    choose : callable, default=lowest_cost
        Maps the screening results (in the order of ``starts``) to the chosen index.
    n_jobs : int or None, default=None
        Threads for the screening runs (:func:`cclearn._threads.thread_map`): the same
        results for every value. ``problem`` must be safe to call from several threads.
    **options
        Passed to :func:`minimise` (``cost_floor``, ``ftol``, ``xtol``).

    Returns
    -------
    Screened
    """
    rows = slice(None) if subset_size is None else screening_subset(n_rows, rng, subset_size)

    def screen(start) -> LMResult:
        evaluate, features, weights = problem(start, rows)
        return minimise(evaluate, features, weights, max_iter=screen_iter, **options)

    screened = thread_map(screen, starts, n_jobs)
    index = choose(screened)
    evaluate, features, _ = problem(starts[index], slice(None))
    refined = minimise(
        evaluate, features, screened[index].weights, max_iter=refine_iter, **options
    )
    return Screened(index, refined, sum(r.n_iter for r in screened) + refined.n_iter)
