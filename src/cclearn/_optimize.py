"""Levenberg–Marquardt for residuals whose Jacobian rows are outer products.

Every objective in cclearn is a sum of squared residuals r_{n,k} whose derivative with
respect to a weight matrix W (P × M) factors as

    ∂r_{n,k} / ∂W_{p,m} = g_{n,k,p} · f_{n,m},

a small vector g per residual times the feature vector f_n = β(x_n). The Gauss–Newton
matrix is then JᵀJ = Σ_n Σ_k (g_{n,k} g_{n,k}ᵀ) ⊗ (f_n f_nᵀ), which this module forms in
blocks of samples with BLAS (memory linear in the number of samples) and solves by
Cholesky, with Marquardt's diagonal damping and Nielsen's update of the damping factor.

Why not :func:`scipy.optimize.least_squares`: on the three-link-arm problem (2,500
samples × 300 weights) MINPACK's ``method="lm"`` spent 50–150 ms per iteration on its
dense QR, and ``method="trf"`` with a matrix-free LSMR solver took many more, inexact,
steps to reach a worse solution (see ``benchmarks/bench_optimizer.py``). The normal
equations cost a few milliseconds per iteration here. The tests check that this solver
reaches the same minima as ``least_squares(method="lm")`` on problems small enough for
both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import LinAlgError, cho_factor, cho_solve
from threadpoolctl import threadpool_limits

__all__ = ["StructuredResiduals", "minimise", "gauss_newton_system", "single_threaded_blas"]

# Rows of the dense Jacobian block formed at once (rows × parameters doubles).
_BLOCK_ENTRIES = 4_000_000


def single_threaded_blas() -> threadpool_limits:
    """Context in which BLAS uses one thread.

    The systems solved here are small (a few hundred unknowns); on a 2-core machine,
    waking BLAS threads for each of them made a constraint fit 4x slower (13.8 s against
    3.5 s on the three-link-arm benchmark). Parallelism belongs to the trials instead.
    """
    return threadpool_limits(limits=1, user_api="blas")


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
    hessian = np.zeros((n_params, n_params))
    block = max(1, _BLOCK_ENTRIES // max(1, n_residuals * n_params))
    for start in range(0, n_samples, block):  # blocks of samples bound the memory
        stop = min(start + block, n_samples)
        rows = np.einsum("nkp,nm->nkpm", g[start:stop], features[start:stop]).reshape(-1, n_params)
        hessian += rows.T @ rows
    return hessian, gradient


def minimise(
    evaluate: Callable[[NDArray[np.float64]], StructuredResiduals],
    features: NDArray[np.float64],
    start: NDArray[np.float64],
    *,
    max_iter: int = 100,
    ftol: float = 1e-10,
    xtol: float = 1e-10,
    cost_floor: float = 0.0,
    ridge: float | NDArray[np.float64] = 0.0,
) -> tuple[NDArray[np.float64], float]:
    """Minimise ``Σ residuals²`` over a weight matrix by Levenberg–Marquardt.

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
        Stop when the step is smaller than ``xtol`` times the size of the weights.
    cost_floor : float, default=0
        Stop as soon as the cost is at or below this value (a zero-residual problem
        otherwise creeps towards 0 in ever smaller relative steps).
    ridge : float or ndarray of shape (P, M), default=0
        Adds ``Σ ridge * W²`` to the cost, so that weights of basis functions that see
        almost no data stay small instead of growing without bound.

    Returns
    -------
    weights : ndarray of shape (P, M)
    cost : float
        ``Σ residuals²`` at the returned weights.
    """
    shape = start.shape
    weights = start.astype(np.float64, copy=True)
    ridge = np.broadcast_to(np.asarray(ridge, dtype=np.float64), shape)

    def penalty(w: NDArray[np.float64]) -> float:
        return float(np.sum(ridge * w**2))

    current = evaluate(weights)
    cost = float(np.sum(current.residuals**2)) + penalty(weights)
    damping, growth = None, 2.0
    for _ in range(max_iter):
        if cost <= cost_floor:
            break
        hessian, gradient = gauss_newton_system(current, features)
        hessian[np.diag_indices_from(hessian)] += ridge.ravel()
        gradient = gradient + (ridge * weights).ravel()
        diagonal = np.diag(hessian).copy()
        diagonal = np.maximum(diagonal, 1e-12 * max(diagonal.max(), 1e-300))
        if damping is None:
            damping = 1e-3
        accepted = False
        while not accepted:
            system = hessian + damping * np.diag(diagonal)
            try:
                step = -cho_solve(cho_factor(system, check_finite=False), gradient)
            except (LinAlgError, ValueError):
                damping *= growth
                growth *= 2.0
                if damping > 1e16:
                    return weights, cost
                continue
            trial_weights = weights + step.reshape(shape)
            trial = evaluate(trial_weights)
            trial_cost = float(np.sum(trial.residuals**2)) + penalty(trial_weights)
            # reduction predicted by the damped quadratic model of Σ r²
            predicted = -(2.0 * gradient @ step + step @ (hessian @ step))
            actual = cost - trial_cost
            if np.isfinite(trial_cost) and actual > 0 and predicted > 0:
                ratio = actual / predicted
                damping *= max(1.0 / 3.0, 1.0 - (2.0 * ratio - 1.0) ** 3)
                growth = 2.0
                accepted = True
            else:
                damping *= growth
                growth *= 2.0
                small_step = np.linalg.norm(step) <= xtol * (np.linalg.norm(weights) + xtol)
                if damping > 1e16 or small_step:
                    return weights, cost
        small_step = np.linalg.norm(step) <= xtol * (np.linalg.norm(weights) + xtol)
        weights, current = trial_weights, trial
        converged = actual <= ftol * cost
        cost = trial_cost
        if converged or small_step:
            break
    return weights, cost
