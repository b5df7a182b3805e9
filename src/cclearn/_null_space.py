"""Step 1: learn the null-space component ũ_ns(x) from raw observations (paper §3.1).

Notation (paper → code)
-----------------------
x_n, u_n            ``X[n]``, ``U[n]``                 states and observed actions
β(x)                ``RadialBasis.transform(X)``        normalised Gaussian RBF features
W                   ``weights_``                        ũ_ns(x) = W β(x)
ũ_ns, ũ_ts          ``predict(X)``, ``U − predict(X)``  learnt null-space / task-space parts
P̃_n                 ũ_n ũ_nᵀ / ‖ũ_n‖²                   projection onto ũ_n

Eq. (5) of the paper, ``learn-uns`` (Towell et al. 2010), minimises
E[ũ] = Σ_n ‖P̃_n u_n − ũ_n‖². Because P̃_n u_n − ũ_n = ũ_n (ũ_nᵀu_n/‖ũ_n‖² − 1), its norm
is |ũ_nᵀu_n/‖ũ_n‖ − ‖ũ_n‖|, so each sample contributes the single residual

    r_n = û_nᵀ u_n − ‖ũ_n‖,      û_n = ũ_n / ‖ũ_n‖,

whose gradient with respect to ũ_n is g_n = (I − û_n û_nᵀ) u_n / ‖ũ_n‖ − û_n, and with
respect to W is g_n ⊗ β(x_n). No ε is added under the norm: an ε there makes ũ ≡ 0 a
spurious zero-cost solution.

How the fit works, and why
--------------------------
r_n = 0 holds for every ũ_n on the sphere whose diameter runs from 0 to u_n, so eq. (5) has
many near-zero-cost solutions besides the true u_ns: ũ = u itself, and smooth fields that
follow u where no other demonstration passes close by. Which one a fit lands in is decided
by the flexibility of the model, not by the last digits of the training cost. Three
measured facts shape the estimator (``benchmarks/step1_solvers.py``):

* Normalised RBFs on trajectory data are almost collinear (feature matrices of the arm of
  §4.3 have condition numbers 1e10–1e13), so the good solutions have large, cancelling
  weights, and a Gauss–Newton step formed from βᵀβ loses them to rounding. The fit is
  therefore made in the *spectral coordinates* of the feature matrix, F = U_F S Vᵀ:
  ũ = U_F[:, :k] V_kᵀ, whose columns are orthonormal.
* The k leading spectral directions are the smoothest functions the basis offers on the
  data. The fit is a *continuation* over k: first the directions whose singular value is
  at least ``first_rcond`` times the largest, fitted from several starts (screened once,
  on every row: the coarse problem has few parameters and few minima), then ×``growth``
  more directions per stage, each warm-started from the last, up to the numerical rank.
* Which stage generalises is decided on data the stage was not fitted to: the rows are cut
  into ``n_folds`` contiguous blocks (whole stretches of trajectories, when rows are in
  recording order); for each block, the path is fitted on the other blocks, the stage with
  the lowest held-out cost of eq. (5) is kept and refined at its rank. W is the mean of
  the fold models (those whose held-out cost is within 100× of the best fold's), which is
  again one linear model W β(x).

This replaces the ridge penalty of earlier versions, which held the weights away from the
good solutions (measured on arm xθ: training cost 0.85 with it against 6e-4 without).

Null spaces of two or more dimensions (beyond the paper)
--------------------------------------------------------
With one free direction, ũ_n ⟂ every task direction seen near x_n leaves only ũ = u_ns or
ũ = 0. With two or more, eq. (5) is zero on the whole sphere of diameter u_ns *inside* the
null space: every ũ = P u_ns, P the projection onto a line of the null space, is a
zero-cost solution, and a fit that lands on one of them loses null-space motion that step 2
then explains with extra constraints. Among those solutions the true one has the largest
norm, which on the zero-cost set (ũᵀ(u − ũ) = 0) is the least task-space energy
Σ‖u − ũ‖² = Σ‖u‖² − Σ‖ũ‖². ``task_weight`` = τ adds τ Σ_n ‖u_n − ũ_n‖² to eq. (5) in
every fit of the continuation (not in the held-out costs that choose the rank; the final
iterations at the chosen rank are without it, and kept only where they lower the held-out
cost). A small τ picks the largest solution; its price is a tilt of ũ_ns out of the null
space towards u, which step 2 inherits as a tilted constraint. The same degeneracy
contains the collapse ũ → 0 along a field orthogonal to u, and the more rows there are,
the more the misfit of a fixed basis makes that collapse the cheapest fit (20,000 rows of
the 7-joint arm: τ = 0 keeps none of the null-space energy, τ = 1e-5 a tenth, τ = 1e-3
96 %; ``benchmarks/large_n_step1.py``). ``task_weight="auto"`` therefore fits each of
``AUTO_TASK_WEIGHTS`` and keeps the smallest whose ũ_ns has not shrunk
(:func:`choose_task_weight`). τ = 0 is the default: the paper's problems have one free
direction, where the term only biases ũ_ns (``benchmarks/arm_task_weight.py``).
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.utils.validation import check_is_fitted

from ._base import ActionEstimator
from ._basis import RadialBasis
from ._optimize import (
    LMResult,
    StructuredResiduals,
    minimise,
    screen_and_refine,
    screening_subset,
)
from ._threads import single_threaded_blas, thread_map
from ._validation import (
    check_actions,
    check_matrix,
    check_n_jobs,
    check_nonnegative_float,
    check_nonnegative_int,
    check_positive_int,
    check_same_rows,
    make_rng,
)
from .metrics import total_variance

__all__ = [
    "NullSpaceComponent",
    "choose_task_weight",
    "null_space_residuals",
    "spectral_stages",
]

# Each fold's continuation path is fitted on at most this many rows (a random subset of
# its training blocks) and scored on at most VALIDATION_SAMPLES held-out rows; only the
# final polish then sees every row. Below these sizes nothing is subsampled.
PATH_SAMPLES = 20_000
VALIDATION_SAMPLES = 10_000
# A fold model whose held-out cost exceeds this multiple of the best fold's is left out.
_OUTLIER_FACTOR = 100.0
# Iterations of the refinement of each fold's chosen stage.
_REFINE_ITER = 30
# A fold's path stops once its held-out cost has not improved for this many stages.
_PATIENCE = 2
# Iterations of the final polish on all rows, used only when paths were subsampled.
_POLISH_ITER = 20
#: The task weights ``task_weight="auto"`` fits, in increasing order. Among the fits whose
#: held-out cost per unit of ũ_ns energy is within ENERGY_COST_FACTOR× the lowest, it
#: keeps the one with the smallest weight whose ũ_ns energy is within ENERGY_TOLERANCE of
#: the largest (see :func:`choose_task_weight`).
AUTO_TASK_WEIGHTS = (0.0, 1e-5, 1e-3)
ENERGY_COST_FACTOR = 10.0
ENERGY_TOLERANCE = 0.1


def _candidates(value) -> tuple:
    """A parameter that may be one value or a sequence of candidates, as a tuple."""
    if isinstance(value, (list, tuple, np.ndarray)):
        if len(value) == 0:
            raise ValueError("a sequence of candidate values must not be empty.")
        return tuple(value.tolist() if isinstance(value, np.ndarray) else value)
    return (value,)


def _fitted_attributes(estimator) -> dict:
    """The attributes a fit of ``estimator`` set (public names ending in ``_``), except
    the records of a basis search, which belong to the estimator that ran it."""
    return {
        name: value
        for name, value in vars(estimator).items()
        if name.endswith("_")
        and not name.startswith("_")
        and name not in ("candidates_", "selection_costs_")
    }


def null_space_residuals(
    weights: NDArray[np.float64], features: NDArray[np.float64], U: NDArray[np.float64]
) -> StructuredResiduals:
    """Residuals of eq. (5) ``learn-uns`` and their factored Jacobian.

    Parameters
    ----------
    weights : ndarray of shape (n_action, n_features)
    features : ndarray of shape (n_samples, n_features)
    U : ndarray of shape (n_samples, n_action)

    Returns
    -------
    StructuredResiduals
        ``residuals`` of shape (n_samples, 1) and ``g`` of shape (n_samples, 1, n_action).
    """
    estimate = features @ weights.T
    # √(Σ ũ²) per row, the operations of np.linalg.norm(axis=1) without its dispatch
    norm = np.sqrt(np.add.reduce(estimate * estimate, axis=1))
    # guards only the division; at ũ = 0 exactly the residual is 0 but the point is a
    # kink, never a minimiser that the optimiser can settle in
    safe = np.maximum(norm, 1e-300)
    direction = estimate / safe[:, None]
    along = np.einsum("nq,nq->n", direction, U)
    residuals = along - norm
    g = (U - along[:, None] * direction) / safe[:, None] - direction
    return StructuredResiduals(residuals[:, None], g[:, None, :])


def _cost(weights, features, U) -> float:
    return float(np.sum(null_space_residuals(weights, features, U).residuals ** 2))


class _TaskEnergy:
    """τ Σ_n ‖u_n − C z_n‖² as extra residual rows of the structured form of eq. (5).

    With Z = Q R (thin QR), Σ_n ‖u_n − C z_n‖² = ‖Qᵀ U − R Cᵀ‖² + const, so k · P extra
    rows suffice (k columns of Z, P action dimensions), however many samples there are:
    row (j, p) has the residual √τ ((QᵀU)_{jp} − C_p · R_j), features R_j and
    g = −√τ e_p. The constant ‖(I − QQᵀ) U‖² is left out of the cost.
    """

    def __init__(self, Z, U, weight: float):
        n_action = U.shape[1]
        basis, triangle = np.linalg.qr(Z)
        self.scale = np.sqrt(weight)
        self.targets = (basis.T @ U).ravel()  # row (j, p) at j · P + p
        self.features = np.repeat(triangle, n_action, axis=0)
        self.outputs = np.tile(np.arange(n_action), triangle.shape[0])
        self.g = np.zeros((len(self.outputs), 1, n_action))
        self.g[np.arange(len(self.outputs)), 0, self.outputs] = -self.scale

    def residuals(self, weights) -> NDArray[np.float64]:
        """Shape (k · P, 1)."""
        predicted = np.einsum("rk,rk->r", self.features, weights[self.outputs])
        return (self.scale * (self.targets - predicted))[:, None]


def _step1_problem(Z, U, task_weight: float):
    """``evaluate`` and ``features`` of :func:`~cclearn._optimize.minimise` for eq. (5) on
    the coordinates Z, with the task-energy term when ``task_weight`` > 0."""
    if task_weight <= 0:
        return functools.partial(null_space_residuals, features=Z, U=U), Z
    extra = _TaskEnergy(Z, U, task_weight)

    def evaluate(weights):
        base = null_space_residuals(weights, Z, U)
        return StructuredResiduals(
            np.vstack([base.residuals, extra.residuals(weights)]),
            np.concatenate([base.g, extra.g]),
        )

    return evaluate, np.vstack([Z, extra.features])


def choose_task_weight(costs, energies) -> int:
    """Which of the fits of ``task_weight="auto"`` to keep, by index.

    The fits are those with ``AUTO_TASK_WEIGHTS``, in increasing order of weight.

    Parameters
    ----------
    costs : sequence of float
        ``validation_cost_`` of each fit (held-out eq. (5), without the task term).
    energies : sequence of float
        Σ‖ũ_ns‖² of each fit on the training rows.

    Returns
    -------
    int
        Among the fits whose held-out cost per unit of ũ_ns energy is at most
        ``ENERGY_COST_FACTOR`` times the lowest, the first (the one with the smallest
        weight) whose energy is at least 1 − ``ENERGY_TOLERANCE`` of the largest.

    Notes
    -----
    A fit that follows u itself is held back by its cost. The cost is taken per unit of
    energy because a collapsed fit's raw cost is the lowest of all and can rule out the
    rest (at 10⁶ rows of the 7-joint arm the collapsed fits' raw costs were the lowest,
    ``benchmarks/auto_choice_large_n.py``). The true u_ns is the largest of the
    solutions eq. (5) cannot tell apart, so a fit well below the largest energy has shrunk
    (towards 0 at large N: ``benchmarks/large_n_step1.py``). Among those that have not,
    the smallest weight tilts ũ_ns least out of the null space, towards u; the tilt, not
    the energy, is what learn Λ's NPPE follows (``benchmarks/auto_task_weight.py``).
    """
    costs, energies = np.asarray(costs, dtype=float), np.asarray(energies, dtype=float)
    per_energy = costs / np.maximum(energies, 1e-300)
    eligible = np.flatnonzero(per_energy <= ENERGY_COST_FACTOR * np.min(per_energy))
    largest = np.max(energies[eligible])
    return int(next(i for i in eligible if energies[i] >= (1 - ENERGY_TOLERANCE) * largest))


def spectral_stages(spectral, first_rcond: float, growth: float, rcond: float) -> list[int]:
    """Ranks k of the continuation stages on the coordinates ``spectral`` (a ``_Spectral``).

    The first stage keeps the directions whose singular value is at least
    ``first_rcond`` times the largest (at least six, when there are as many), preceded by
    the affine model alone when there are linear features; each later one ×``growth`` (at
    least +1) more, up to the directions above ``rcond`` times the largest.
    """
    n_max = max(spectral.rank(rcond), 1)
    ranks = [min(max(spectral.rank(first_rcond), 6), n_max)]
    if 0 < spectral.n_fixed < ranks[0]:
        ranks.insert(0, spectral.n_fixed)  # with linear features: the affine model first
    while ranks[-1] < n_max:
        ranks.append(min(n_max, max(ranks[-1] + 1, int(round(ranks[-1] * growth)))))
    return ranks


class _Spectral:
    """Orthonormal coordinates of a feature matrix F (N × M): ũ = Z[:, :k] Cᵀ.

    Without linear features, Z holds the left singular vectors of F (F = Z S Vᵀ), in
    order of decreasing singular value. With ``n_linear`` appended linear features, the
    affine functions of x (the constant, since rows of β sum to one, and the ``n_linear``
    state columns) come first, orthonormalised, followed by the singular vectors of the
    radial part with the affine part projected out. The continuation then starts from
    the affine model alone (measured on the linear toy policy: exact in 28 of 30 trials
    when the first stage mixed radial directions in, in all 30 from the affine model).
    """

    def __init__(self, features: NDArray[np.float64], n_linear: int = 0):
        n_features = features.shape[1]
        if n_linear == 0:
            self.left, values, right = np.linalg.svd(features, full_matrices=False)
            self.n_fixed = 0
            self.values = values
            self.maps = right.T / np.where(values > 0, values, np.inf)  # F maps = Z
            return
        n_rbf = n_features - n_linear
        combine = np.zeros((n_features, n_linear + 1))
        combine[:n_rbf, 0] = 1.0
        combine[n_rbf:, 1:] = np.eye(n_linear)
        fixed, triangle = np.linalg.qr(features @ combine)
        fixed_maps = combine @ np.linalg.inv(triangle)
        radial = features[:, :n_rbf]
        overlap = fixed.T @ radial
        rest, values, right = np.linalg.svd(radial - fixed @ overlap, full_matrices=False)
        inverse = right.T / np.where(values > 0, values, np.inf)
        rest_maps = np.zeros((n_features, len(values)))
        rest_maps[:n_rbf] = inverse
        rest_maps -= fixed_maps @ (overlap @ inverse)
        self.left = np.hstack([fixed, rest])
        self.n_fixed = n_linear + 1
        self.values = np.concatenate([np.full(self.n_fixed, np.inf), values])
        self.maps = np.hstack([fixed_maps, rest_maps])
        self._gram = features.T @ self.left

    def rank(self, rcond: float = 1e-12) -> int:
        """Directions whose singular value exceeds ``rcond`` times the largest finite one
        (the affine directions always count)."""
        finite = self.values[self.n_fixed :]
        if len(finite) == 0 or finite[0] <= 0:
            return self.n_fixed
        return self.n_fixed + int(np.sum(finite > rcond * finite[0]))

    def to_weights(self, coefficients: NDArray[np.float64]) -> NDArray[np.float64]:
        """W with F Wᵀ = Z[:, :k] Cᵀ, for C of shape (n_action, k)."""
        return coefficients @ self.maps[:, : coefficients.shape[1]].T

    def from_weights(self, weights: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        """C of the projection of F Wᵀ onto the k leading directions: W Fᵀ Z[:, :k]
        (W V S for the plain SVD; kept in that form, whose rounding the published results
        were computed with)."""
        if self.n_fixed == 0:
            return (weights @ self.maps[:, :k]) * self.values[:k] ** 2
        return weights @ self._gram[:, :k]


class _Path:
    """The spectral continuation of eq. (5) on one set of rows, from a given start.

    ``start`` is ũ_ns on these rows (n_rows, n_action), the coarse solution found by
    :meth:`NullSpaceComponent._first_stage`; ``held_out`` is (features, U) of the rows
    left out. ``weights[j]`` is W after stage j (rank ``ranks[j]``) and
    ``held_out_costs[j]`` its cost of eq. (5) on the held-out rows. The path stops early
    once that cost has not improved for ``_PATIENCE`` stages.
    """

    def __init__(self, estimator, features, U, stages, start, held_out, task_weight=0.0):
        self.U = U
        self.task_weight = float(task_weight)
        self.spectral = _Spectral(features, estimator._n_linear(features))
        usable = max(self.spectral.rank(), 1)
        self.n_iter = 0
        ranks = sorted({min(k, usable) for k in stages})
        coefficients = start.T @ self.spectral.left[:, : ranks[0]]
        self.coefficients, self.weights, self.held_out_costs = [], [], []
        for k in ranks:
            padded = np.zeros((U.shape[1], k))
            padded[:, : coefficients.shape[1]] = coefficients
            coefficients = self._run(k, padded, estimator.max_iter).weights
            self.coefficients.append(coefficients)
            self.weights.append(self.spectral.to_weights(coefficients))
            self.held_out_costs.append(_cost(self.weights[-1], *held_out))
            # stop once the held-out cost has not improved for _PATIENCE stages
            if len(self.held_out_costs) - 1 - int(np.argmin(self.held_out_costs)) >= _PATIENCE:
                break
        self.ranks = [c.shape[1] for c in self.coefficients]
        self.complete = len(self.coefficients) == len(ranks)

    def _run(self, k: int, start, max_iter: int, task_weight: float | None = None) -> LMResult:
        weight = self.task_weight if task_weight is None else task_weight
        result = _fit_rank(self.spectral, k, self.U, start, max_iter, weight)
        self.n_iter += result.n_iter
        return result

    def refine(self, stage: int, max_iter: int) -> NDArray[np.float64]:
        """W of stage ``stage`` after up to ``max_iter`` more iterations at its rank, of
        eq. (5) alone (without the task-energy term, whose pull towards u would tilt the
        constraint that step 2 learns)."""
        coefficients = self.coefficients[stage]
        result = self._run(coefficients.shape[1], coefficients, max_iter, task_weight=0.0)
        return self.spectral.to_weights(result.weights)


@dataclass
class _FoldFit:
    """The model of one fold path at its chosen stage (see ``_fit_folds``)."""

    weights: NDArray[np.float64]
    rank: int
    complete: bool  # the chosen stage is the last of a path followed to the end
    cost: float  # held-out cost of eq. (5) over the block's Σ‖u‖²
    held_out_energy: float
    n_iter: int


def _rank_options(U) -> dict:
    """Stopping tests of every fit of eq. (5) on the rows of U."""
    return {"ftol": 1e-12, "xtol": 1e-12, "cost_floor": 1e-24 * float(np.sum(U**2))}


def _rank_problem(Z, U, task_weight, start, rows):
    """Eq. (5) in the spectral coordinates Z on ``rows``, from ``start`` (the problem of
    :func:`~cclearn._optimize.screen_and_refine`)."""
    evaluate, features = _step1_problem(Z[rows], U[rows], task_weight)
    return evaluate, features, start


def _fit_rank(
    spectral: _Spectral, k: int, U, start, max_iter: int, task_weight: float = 0.0
) -> LMResult:
    """Levenberg–Marquardt on eq. (5) in the k leading spectral coordinates."""
    evaluate, features = _step1_problem(spectral.left[:, :k], U, task_weight)
    return minimise(evaluate, features, start, max_iter=max_iter, **_rank_options(U))


class NullSpaceComponent(ActionEstimator):
    """Learn ũ_ns(x) = W β(x) from states and actions by eq. (5) ``learn-uns``.

    Parameters
    ----------
    n_basis : int or sequence of int, default=16
        Number of radial basis functions. A sequence: each is tried and the one with the
        lowest held-out cost (``validation_cost_``) is kept (see ``fit``).
    linear_features : bool, default=False
        Append the state x to the basis, so that affine null-space components (for example
        a linear policy under a constant constraint) are represented exactly.
    width_scale : float or sequence of float, default=1.0
        Kernel width as a multiple of the mean distance between centres; a sequence is
        searched like ``n_basis`` (with it, over all combinations).
    n_folds : int, default=5
        Contiguous blocks of rows used to choose the model's rank (see the module notes);
        at least 2. Rows should be in recording order (trajectory by trajectory), or
        shuffled if they are independent samples; each block must hold at least one row.
    first_rcond : float, default=1e-3
        The first, coarse stage uses the spectral directions whose singular value is at
        least ``first_rcond`` times the largest (at least ``min(6, rank)`` of them).
    growth : float, default=1.3
        Factor between the ranks of successive stages.
    rcond : float, default=1e-9
        Spectral directions whose singular value is below ``rcond`` times the largest
        are never used (they are numerically absent from the data).
    n_restarts : int, default=5
        Random starts of the first stage besides the regression of U on β. Random starts
        are smooth random fields (weights drawn at the scale of U).
    screen_iter : int, default=10
        Levenberg–Marquardt iterations given to each start of the first stage.
    max_iter : int, default=10
        Iterations of each later stage (30 for the winner of the first stage).
    min_energy : float, default=0.01
        First-stage fits whose ũ_ns carries less than this share of the energy Σ‖u‖²
        are taken for the degenerate solution ũ → 0 and passed over (unless all are).
    task_weight : float or "auto", default=0.0
        τ ≥ 0: add τ Σ‖u − ũ_ns‖² to eq. (5) in the fits (not in the held-out costs).
        For null spaces of two or more dimensions, where eq. (5) cannot tell u_ns from
        its projections onto parts of the null space (module notes). ``"auto"`` fits
        each of ``AUTO_TASK_WEIGHTS`` (0, 1e-5 and 1e-3) and keeps, among the fits whose
        held-out cost per unit of ũ_ns energy is within ``ENERGY_COST_FACTOR`` (10×) of the
        lowest, the one with the smallest weight whose ũ_ns has at least
        1 − ``ENERGY_TOLERANCE`` (90 %) of the largest energy (:func:`choose_task_weight`).
        0 is the paper's objective.
    random_state : int, RandomState instance or None, default=None
        Seeds k-means and the random starts.
    n_jobs : int or None, default=None
        Threads for the parts of the fit that are independent of one another: the fold
        paths and the screening of the first stage's starts. None is one thread, −1 every
        CPU (:func:`~cclearn._threads.thread_count`). The fitted model is the same, bit
        for bit, for every value; only the time changes.

    Attributes
    ----------
    basis_ : RadialBasis
        The fitted basis.
    n_basis_, width_scale_ : int, float
        The basis size and width used (the chosen ones when candidates were given). A
        refinement (:func:`~cclearn.refine_with_null_space`) may then switch to another
        candidate's fit, the one whose basis best predicts Ñ u on held-out rows.
    candidates_ : list of (int, float)
        The (n_basis, width_scale) combinations tried, in order.
    selection_costs_ : ndarray of shape (n_candidates,)
        ``validation_cost_`` of each candidate.
    weights_ : ndarray of shape (n_action, n_features)
        W.
    cost_ : float
        Value of eq. (5) on the training data at ``weights_``.
    ranks_ : ndarray of shape (n_folds,)
        Rank k chosen in each fold.
    fold_costs_ : ndarray of shape (n_folds,)
        Held-out cost of eq. (5) of each fold model, divided by its block's Σ‖u‖².
    folds_kept_ : ndarray of shape (n_folds,), dtype bool
        Folds in the mean (held-out cost within 100× of the best fold's).
    validation_cost_ : float
        Held-out cost of eq. (5) of the fold models at their chosen ranks, summed over
        folds and divided by Σ‖u‖² (0 is perfect).
    task_weight_ : float
        The task weight of the fit kept (``task_weight`` itself unless ``"auto"``).
    task_weight_costs_, task_weight_energies_ : ndarray of shape (n_weights,)
        What :func:`choose_task_weight` chose from, per weight tried
        (``AUTO_TASK_WEIGHTS`` for ``"auto"``, else ``task_weight`` alone): the held-out
        cost (as ``validation_cost_``) and Σ‖ũ_ns‖² on the training rows of that weight's
        mean fold model, before any final polish.
    n_iter_ : int
        Levenberg–Marquardt iterations run in the whole fit.
    stop_reason_ : str
        ``"rank_selected"`` when every fold's path was followed past its chosen rank (so
        the choice was made by held-out cost, not by running out of stages), else
        ``"max_rank"``; the final polish's reason is appended after a comma when the
        paths were fitted on subsamples (more than ``PATH_SAMPLES`` rows per fold).
    n_features_in_ : int
        Number of state dimensions.
    n_action_ : int
        Number of action dimensions.
    feature_names_in_ : ndarray of str objects of shape (n_features_in_,)
        Names of the state columns, when X was a table with string column names (a
        DataFrame); a table given later is put into this order (:mod:`cclearn._base`).
    action_names_ : ndarray of str objects of shape (n_action_,)
        Names of the action columns, when the actions were such a table.

    References
    ----------
    .. [1] Towell, Howard and Vijayakumar, "Learning nullspace policies", IROS 2010,
       doi:10.1109/IROS.2010.5650663.
    .. [2] Lin and Howard, "Learning null space projections in operational space
       formulation", 2016 (the paper in ``shared/paper``), §3.1.
    """

    def __init__(
        self,
        n_basis: int = 16,
        *,
        linear_features: bool = False,
        width_scale: float = 1.0,
        n_folds: int = 5,
        first_rcond: float = 1e-3,
        growth: float = 1.3,
        rcond: float = 1e-9,
        n_restarts: int = 5,
        screen_iter: int = 10,
        max_iter: int = 10,
        min_energy: float = 0.01,
        task_weight: float = 0.0,
        random_state=None,
        n_jobs: int | None = None,
    ):
        self.n_basis = n_basis
        self.linear_features = linear_features
        self.width_scale = width_scale
        self.n_folds = n_folds
        self.first_rcond = first_rcond
        self.growth = growth
        self.rcond = rcond
        self.n_restarts = n_restarts
        self.screen_iter = screen_iter
        self.max_iter = max_iter
        self.min_energy = min_energy
        self.task_weight = task_weight
        self.random_state = random_state
        self.n_jobs = n_jobs

    def _check_params(self) -> None:
        check_n_jobs(self.n_jobs)
        for n_basis in _candidates(self.n_basis):
            check_positive_int(n_basis, "n_basis")
        for width in _candidates(self.width_scale):
            if check_nonnegative_float(width, "width_scale") == 0:
                raise ValueError("width_scale must be positive; got 0.")
        check_positive_int(self.screen_iter, "screen_iter")
        check_positive_int(self.max_iter, "max_iter")
        check_nonnegative_int(self.n_restarts, "n_restarts")
        check_nonnegative_float(self.min_energy, "min_energy")
        if not (isinstance(self.task_weight, str) and self.task_weight == "auto"):
            check_nonnegative_float(self.task_weight, "task_weight")
        n_folds = check_positive_int(self.n_folds, "n_folds")
        if n_folds < 2:
            raise ValueError(f"n_folds must be at least 2; got {n_folds}.")
        if check_nonnegative_float(self.growth, "growth") <= 1:
            raise ValueError(f"growth must be above 1; got {self.growth!r}.")
        for name in ("rcond", "first_rcond"):
            value = check_nonnegative_float(getattr(self, name), name)
            if not 0 < value < 1:
                raise ValueError(f"{name} must lie in (0, 1); got {value!r}.")
        if self.first_rcond < self.rcond:
            raise ValueError(
                f"first_rcond must be at least rcond; got first_rcond={self.first_rcond!r} "
                f"and rcond={self.rcond!r}."
            )

    def fit(self, X: ArrayLike, U: ArrayLike) -> NullSpaceComponent:
        """Fit W by Levenberg–Marquardt on eq. (5), with the rank chosen on held-out rows.

        When ``n_basis`` or ``width_scale`` is a sequence, every combination is fitted
        (with the same seed) and the one with the lowest ``validation_cost_`` is kept.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)
        U : array-like of shape (n_samples, n_action)
            Observed actions, n_action >= 2.

        Returns
        -------
        self
        """
        self._check_params()
        self._record_names(X, U=U)
        X = check_matrix(X, "X")
        U = check_actions(U, "U")
        check_same_rows(X=X, U=U)
        sizes, widths = _candidates(self.n_basis), _candidates(self.width_scale)
        if X.shape[0] < max(sizes):
            raise ValueError(
                f"need at least as many samples as basis functions: got {X.shape[0]} samples "
                f"and n_basis={max(sizes)}; lower n_basis or supply more data."
            )
        if X.shape[0] < 2 * self.n_folds:
            raise ValueError(
                f"need at least two rows per fold: got {X.shape[0]} samples and "
                f"n_folds={self.n_folds}; lower n_folds or supply more data."
            )
        rng = make_rng(self.random_state)
        grid = [(n_basis, width) for n_basis in sizes for width in widths]
        self._candidate_fits = None
        if len(grid) == 1:
            self._fit_one(X, U, *grid[0], rng)
            self.selection_costs_ = np.array([self.validation_cost_])
        else:
            # every candidate sees the same seed, so that they differ only by the basis
            seed = int(rng.integers(np.iinfo(np.int32).max))
            fitted = []
            for n_basis, width in grid:
                candidate = copy.copy(self)
                candidate.n_basis, candidate.width_scale = n_basis, width
                candidate._fit_one(X, U, n_basis, width, make_rng(seed))
                fitted.append(candidate)
            costs = np.array([candidate.validation_cost_ for candidate in fitted])
            # every candidate's fit is kept (privately, not saved with the model): the
            # refinement chooses its smooth basis among them (cclearn._refine)
            self._candidate_fits = [_fitted_attributes(candidate) for candidate in fitted]
            self._adopt_candidate(int(np.argmin(costs)))
            self.selection_costs_ = costs
        self.candidates_ = grid
        return self

    def _adopt_candidate(self, index: int) -> None:
        """Make the fit of candidate ``index`` (of ``candidates_``) the fitted model.

        Only the attributes of that candidate's own fit change; ``candidates_`` and
        ``selection_costs_`` stay those of the whole search.
        """
        for name, value in self._candidate_fits[index].items():
            setattr(self, name, value)

    def _fit_one(self, X, U, n_basis: int, width_scale: float, rng) -> None:
        self.n_basis_, self.width_scale_ = n_basis, width_scale
        # one BLAS thread throughout: the systems are small, and the same seed then gives
        # the same model whatever the machine's thread count
        with single_threaded_blas():
            basis = RadialBasis(
                n_basis, width_scale=width_scale, linear_features=self.linear_features
            )
            basis.fit(X, rng)
            features = basis.transform(X)
            self._fit_task_weights(features, U, rng)
        self.basis_ = basis
        self.n_features_in_ = X.shape[1]
        self.n_action_ = U.shape[1]

    # ------------------------------------------------------------------ fitting
    def _fit_folds(self, features, U, rng, spectral, task_weight: float = 0.0) -> bool:
        """Fit the fold paths with ``task_weight`` and set the mean fold model (without
        ``cost_``); return whether the paths were fitted on subsamples, in which case the
        model still needs :meth:`_polish`. ``spectral`` holds the coordinates of
        ``features``."""
        n_samples = len(U)
        stages = spectral_stages(spectral, self.first_rcond, self.growth, self.rcond)
        start, n_iter = self._first_stage(features, U, stages[0], rng, task_weight)
        edges = np.linspace(0, n_samples, self.n_folds + 1).astype(int)
        folds = []  # (training rows, held-out rows), the subsets drawn in order
        subsampled = False
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            train = np.r_[0:lo, hi:n_samples]
            held = np.arange(lo, hi)
            if len(train) > PATH_SAMPLES:
                train = np.sort(rng.choice(train, PATH_SAMPLES, replace=False))
                subsampled = True
            if len(held) > VALIDATION_SAMPLES:
                held = np.sort(rng.choice(held, VALIDATION_SAMPLES, replace=False))
            folds.append((train, held))

        def fit_fold(fold) -> _FoldFit:
            train, held = fold
            F_held, U_held = features[held], U[held]
            path = _Path(
                self,
                features[train],
                U[train],
                stages,
                start[train],
                (F_held, U_held),
                task_weight,
            )
            costs = path.held_out_costs
            best = int(np.argmin(costs))
            # the chosen stage was given only ``max_iter`` iterations: refine it at its
            # rank, and keep the refinement unless it does worse on the held-out block
            refined = path.refine(best, _REFINE_ITER)
            refined_cost = _cost(refined, F_held, U_held)
            if refined_cost <= costs[best]:
                weights, cost = refined, refined_cost
            else:
                weights, cost = path.weights[best], costs[best]
            complete = best == len(path.weights) - 1 and path.complete
            energy = float(np.sum(U_held**2))
            relative = cost / max(energy, 1e-300)
            return _FoldFit(weights, path.ranks[best], complete, relative, energy, path.n_iter)

        fits = thread_map(fit_fold, folds, self.n_jobs)  # the paths are independent
        n_iter += sum(fit.n_iter for fit in fits)
        fold_weights = [fit.weights for fit in fits]
        ranks = [fit.rank for fit in fits]
        reasons = ["max_rank" if fit.complete else "rank_selected" for fit in fits]
        held_out_energy = [fit.held_out_energy for fit in fits]
        fold_costs = [fit.cost for fit in fits]
        # a fold model whose held-out cost is far above the best fold's landed in another
        # basin (measured on the linear toy policy: exact folds beside folds at 1e-3)
        fold_costs_arr = np.array(fold_costs)
        kept = fold_costs_arr <= _OUTLIER_FACTOR * np.min(fold_costs_arr)
        weights = np.mean(np.array(fold_weights)[kept], axis=0)
        reason = "max_rank" if "max_rank" in reasons else "rank_selected"
        self.weights_ = weights
        self.ranks_ = np.array(ranks)
        self.fold_costs_ = fold_costs_arr
        self.folds_kept_ = kept
        energy = np.array(held_out_energy)
        self.validation_cost_ = float(np.sum(fold_costs_arr * energy) / max(energy.sum(), 1e-300))
        self.n_iter_ = n_iter
        self.stop_reason_ = reason
        return subsampled

    def _polish(self, features, U, spectral) -> None:
        """The paths saw subsets: polish the mean model on every row, at its rank, with
        its task weight."""
        k = min(int(np.max(self.ranks_)), spectral.rank())
        start = spectral.from_weights(self.weights_, k)
        polished = _fit_rank(spectral, k, U, start, _POLISH_ITER, self.task_weight_)
        self.weights_ = spectral.to_weights(polished.weights)
        self.n_iter_ += polished.n_iter
        self.stop_reason_ += f", {polished.reason}"

    def _fit_task_weights(self, features, U, rng) -> None:
        """:meth:`_fit_folds` with each candidate task weight; keep one by
        :func:`choose_task_weight`.

        Every candidate starts from the same random state and shares the spectral
        coordinates of ``features`` (so each is bit for bit the fit with that weight alone).
        The choice is made on the mean fold models; when their paths saw subsamples, only
        the chosen one is then polished on every row.
        """
        weights = AUTO_TASK_WEIGHTS if self.task_weight == "auto" else (float(self.task_weight),)
        spectral = _Spectral(features, self._n_linear(features))
        snapshot = copy.deepcopy(rng) if len(weights) > 1 else None
        fits, energies = [], []
        for index, weight in enumerate(weights):
            state = rng if index == 0 else copy.deepcopy(snapshot)
            subsampled = self._fit_folds(features, U, state, spectral, weight)
            self.task_weight_ = weight
            fits.append(_fitted_attributes(self))
            energies.append(float(np.sum((features @ self.weights_.T) ** 2)))
        costs = [fit["validation_cost_"] for fit in fits]
        for name, value in fits[choose_task_weight(costs, energies)].items():
            setattr(self, name, value)
        self.task_weight_costs_ = np.array(costs, dtype=float)
        self.task_weight_energies_ = np.array(energies, dtype=float)
        self.n_iter_ = sum(fit["n_iter_"] for fit in fits)
        if subsampled:
            self._polish(features, U, spectral)
        self.cost_ = _cost(self.weights_, features, U)

    def _n_linear(self, features) -> int:
        return features.shape[1] - self.n_basis_ if self.linear_features else 0

    def _first_stage(
        self, features, U, k, rng, task_weight: float = 0.0
    ) -> tuple[NDArray[np.float64], int]:
        """The coarse fit at rank k, from several starts; returns ũ_ns on every row.

        The coarse problem has few parameters and few minima, so its starts are screened
        once for all folds, on at most ``SCREEN_SAMPLES`` rows drawn first (the starts
        are built on them): the regression of U on the k leading directions and
        ``n_restarts`` smooth random fields (weights at the scale of U). The chosen one
        (:meth:`_choose`) is refined on the same rows by :func:`screen_and_refine`.
        """
        rows = screening_subset(len(U), rng)
        spectral = _Spectral(features[rows], self._n_linear(features))
        k = min(k, max(spectral.rank(), 1))
        Z, U_rows = spectral.left[:, :k], U[rows]
        starts = [U_rows.T @ Z]
        scale = np.sqrt(np.mean(U**2, axis=0))[:, None]
        for _ in range(int(self.n_restarts)):
            smooth = scale * rng.standard_normal((U.shape[1], features.shape[1]))
            starts.append(spectral.from_weights(smooth, k))
        screened = screen_and_refine(
            starts,
            functools.partial(_rank_problem, Z, U_rows, task_weight),
            len(U_rows),
            None,
            screen_iter=self.screen_iter,
            refine_iter=3 * self.max_iter,
            subset_size=None,  # the rows are already a subset
            choose=functools.partial(self._choose, Z=Z, U=U_rows),
            n_jobs=self.n_jobs,
            **_rank_options(U_rows),
        )
        weights = spectral.to_weights(screened.result.weights)
        return features @ weights.T, screened.n_iter

    def _choose(self, candidates: list[LMResult], Z, U) -> int:
        """The index of the candidate with the lowest cost per unit of null-space energy.

        As ũ shrinks along directions orthogonal to u, the cost of eq. (5) shrinks too: on
        a coarse stage the raw cost can prefer "almost no null-space motion" to a
        consistent but not exactly representable ũ_ns. Comparing Σ r² / Σ ‖ũ‖² removes
        that pull; candidates below ``min_energy`` of the action energy are passed over
        unless every candidate is.
        """
        threshold = self.min_energy * float(np.sum(U**2))
        energies = [float(np.sum((Z @ c.weights.T) ** 2)) for c in candidates]
        valid = [i for i, e in enumerate(energies) if e >= threshold] or range(len(candidates))
        return min(valid, key=lambda i: candidates[i].cost / max(energies[i], 1e-300))

    def _smooth_coordinates(self, X, candidate: int | None = None) -> tuple[_Spectral, int]:
        """Spectral coordinates of a fitted basis on (training) states X and the rank of
        its model (the largest rank a fold chose).

        The basis is the fitted one, or with ``candidate`` the one of that candidate (an
        index into ``candidates_``; see :meth:`_candidate_count`).
        """
        fit = vars(self) if candidate is None else self._candidate_fits[candidate]
        features = fit["basis_"].transform(X)
        n_linear = features.shape[1] - fit["n_basis_"] if self.linear_features else 0
        spectral = _Spectral(features, n_linear)
        return spectral, min(int(np.max(fit["ranks_"])), spectral.rank(self.rcond))

    def _candidate_count(self) -> int:
        """How many candidate fits :meth:`_smooth_coordinates` can use: 0 when step 1 had
        a single candidate, or was loaded from a file (the candidates are not saved)."""
        fits = getattr(self, "_candidate_fits", None)
        return 0 if fits is None else len(fits)

    # --------------------------------------------------------------- prediction
    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        """Predict the null-space component ũ_ns(x).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)

        Returns
        -------
        ndarray of shape (n_samples, n_action)
        """
        check_is_fitted(self, "weights_")
        X = self._check_columns(X, "X")
        # one BLAS thread: a threaded product rounds differently at some shapes (2,500 x 100
        # features and a 7-D action), and ũ_ns is step 2's input, so the same seed would
        # give another model with another thread count
        with single_threaded_blas():
            return self.basis_.transform(X) @ self.weights_.T

    def score(self, X: ArrayLike, U: ArrayLike) -> float:
        """Negative cost of eq. (5) on (X, U), normalised by N σ²_u (higher is better).

        Needs no ground truth, so it can compare models on held-out data, for example
        with :func:`sklearn.model_selection.cross_val_score` or ``GridSearchCV`` (use
        folds of whole trajectories, e.g. ``KFold`` without shuffling on rows in
        recording order: held-out rows next to training rows of the same trajectory
        reward models that merely follow u).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)
        U : array-like of shape (n_samples, n_action)

        Returns
        -------
        float
            −Σ_n r_n² / (N σ²_u), σ²_u the total variance of U; 0 is a perfect fit.
        """
        check_is_fitted(self, "weights_")
        X = self._check_columns(X, "X")
        U = self._check_columns(U, "U", "action_names_", n_columns=self.n_action_, min_rows=2)
        check_same_rows(X=X, U=U)
        cost = _cost(self.weights_, self.basis_.transform(X), U)
        return -cost / (len(U) * total_variance(U))

    def decompose(
        self, X: ArrayLike, U: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Split observed actions into task-space and null-space parts.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)
        U : array-like of shape (n_samples, n_action)

        Returns
        -------
        U_ts : ndarray of shape (n_samples, n_action)
            ũ_ts = u − ũ_ns.
        U_ns : ndarray of shape (n_samples, n_action)
            ũ_ns.
        """
        check_is_fitted(self, "weights_")
        U = self._check_columns(U, "U", "action_names_", n_columns=self.n_action_)
        U_ns = self.predict(X)
        check_same_rows(X=U_ns, U=U)
        return U - U_ns, U_ns

    # -------------------------------------------------------------- persistence
    def _persist_state(self, prefix: str, arrays: dict) -> dict:
        """Arrays into ``arrays`` (keys under ``prefix``); the JSON-able rest returned."""
        from ._basis_state import basis_state  # here, so that saving stays in one block

        arrays[prefix + "weights"] = self.weights_
        basis = basis_state(self.basis_, prefix + "basis/", arrays)
        arrays[prefix + "ranks"] = self.ranks_
        arrays[prefix + "fold_costs"] = self.fold_costs_
        arrays[prefix + "folds_kept"] = self.folds_kept_
        arrays[prefix + "selection_costs"] = self.selection_costs_
        arrays[prefix + "task_weight_costs"] = self.task_weight_costs_
        arrays[prefix + "task_weight_energies"] = self.task_weight_energies_
        return {
            "basis": basis,
            "candidates": [list(candidate) for candidate in self.candidates_],
            "scalars": {
                "n_basis_": self.n_basis_,
                "width_scale_": self.width_scale_,
                "cost_": self.cost_,
                "validation_cost_": self.validation_cost_,
                "n_iter_": self.n_iter_,
                "stop_reason_": self.stop_reason_,
                "task_weight_": self.task_weight_,
                "n_features_in_": self.n_features_in_,
                "n_action_": self.n_action_,
            },
        }

    def _restore_state(self, meta: dict, prefix: str, arrays: dict, jacobian) -> None:
        """Set the arrays saved by :meth:`_persist_state` back (scalars are already set)."""
        from ._basis_state import basis_from_state

        self.weights_ = arrays[prefix + "weights"]
        if not hasattr(self, "task_weight_"):  # a file from before the task weight
            self.task_weight_ = 0.0
        self.ranks_ = arrays[prefix + "ranks"]
        self.fold_costs_ = arrays[prefix + "fold_costs"]
        self.folds_kept_ = arrays[prefix + "folds_kept"].astype(bool)  # saved as float
        self.selection_costs_ = arrays[prefix + "selection_costs"]
        for name in ("task_weight_costs", "task_weight_energies"):  # absent from older files
            saved = arrays.get(prefix + name)
            setattr(self, name + "_", np.full(1, np.nan) if saved is None else saved)
        self.candidates_ = [tuple(candidate) for candidate in meta["candidates"]]
        self.basis_ = basis_from_state(meta["basis"], prefix + "basis/", arrays)
