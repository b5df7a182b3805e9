"""Step 1: learn the null-space component ũ_ns(x) from raw observations (paper §3.1).

Notation (paper → code)
-----------------------
x_n, u_n            ``X[n]``, ``U[n]``                 states and observed actions
β(x)                ``RadialBasis.transform(X)``        normalised Gaussian RBF features
W                   ``weights_``                        ũ_ns(x) = W β(x)
ũ_ns, ũ_ts          ``predict(X)``, ``U − predict(X)``  learnt null-space / task-space parts
P̃_n                 ũ_n ũ_nᵀ / ‖ũ_n‖²                   projection onto ũ_n

Eq. ``learn-uns`` (Towell et al. 2010) minimises E[ũ] = Σ_n ‖P̃_n u_n − ũ_n‖². Because
P̃_n u_n − ũ_n = ũ_n (ũ_nᵀu_n/‖ũ_n‖² − 1), its norm is |ũ_nᵀu_n/‖ũ_n‖ − ‖ũ_n‖|, so each
sample contributes the single residual

    r_n = û_nᵀ u_n − ‖ũ_n‖,      û_n = ũ_n / ‖ũ_n‖,

whose gradient with respect to ũ_n is g_n = (I − û_n û_nᵀ) u_n / ‖ũ_n‖ − û_n, and with
respect to W is g_n ⊗ β(x_n). No ε is added under the norm: an ε there makes ũ ≡ 0 a
spurious zero-cost solution.

The objective has a trivial minimiser, ũ = u, which a flexible model can approach; the
start from the regression of U on β sits close to it. Random restarts, screened briefly
with the best refined, are what finds the consistent solution (see ``n_restarts``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.utils.validation import check_is_fitted

from ._base import ActionEstimator
from ._optimize import StructuredResiduals, minimise, single_threaded_blas
from ._validation import (
    check_actions,
    check_matrix,
    check_nonnegative_float,
    check_positive_int,
    check_same_rows,
    make_rng,
)
from .basis import RadialBasis

__all__ = ["NullSpaceComponent", "null_space_residuals"]

# Starts are compared on a random subset of at most this many samples: enough to tell a
# consistent solution from a degenerate one, and it keeps 100,000-sample fits fast.
SCREEN_SAMPLES = 5_000


def _screening_subset(n_samples: int, rng: np.random.Generator) -> NDArray[np.intp]:
    if n_samples <= SCREEN_SAMPLES:
        return np.arange(n_samples)
    return np.sort(rng.choice(n_samples, SCREEN_SAMPLES, replace=False))


# the coarse problem is small: it is searched with more random starts
_COARSE_RESTARTS, _COARSE_SCREEN, _COARSE_ITER = 2, 1, 1


def null_space_residuals(
    weights: NDArray[np.float64], features: NDArray[np.float64], U: NDArray[np.float64]
) -> StructuredResiduals:
    """Residuals of eq. ``learn-uns`` and their factored Jacobian.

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
    norm = np.linalg.norm(estimate, axis=1)
    # guards only the division; at ũ = 0 exactly the residual is 0 but the point is a
    # kink, never a minimiser that the optimiser can settle in
    safe = np.maximum(norm, 1e-300)
    direction = estimate / safe[:, None]
    along = np.einsum("nq,nq->n", direction, U)
    residuals = along - norm
    g = (U - along[:, None] * direction) / safe[:, None] - direction
    return StructuredResiduals(residuals[:, None], g[:, None, :])


class NullSpaceComponent(ActionEstimator):
    """Learn ũ_ns(x) = W β(x) from states and actions by eq. ``learn-uns``.

    Parameters
    ----------
    n_basis : int, default=16
        Number of radial basis functions.
    linear_features : bool, default=False
        Append the state x to the basis, so that affine null-space components (for example
        a linear policy under a constant constraint) are represented exactly.
    width_scale : float, default=1.0
        Kernel width as a multiple of the mean distance between centres.
    coarse_basis : int or None, default=None
        Size of the coarse model whose solution starts the fit (``None``: about
        √n_basis; ``0``: none). A coarse model cannot fit u itself, the trivial
        zero-cost solution of eq. ``learn-uns``, so it lands near a consistent ũ_ns.
    n_restarts : int, default=5
        Random starts tried besides the regression and coarse starts. Every start is run
        for ``screen_iter`` iterations; the lowest-cost one is then refined.
    screen_iter : int, default=5
        Levenberg–Marquardt iterations given to each start.
    max_iter : int, default=50
        Cap on iterations of the final refinement. More rarely helps: the accuracy of
        ũ_ns is set by which start wins, not by the last digits of the cost.
    min_energy : float, default=0.01
        Starts whose fitted ũ_ns carries less than this share of the energy Σ‖u‖² are
        taken for the degenerate solution ũ → 0 and passed over (unless all are).
    ridge : float, default=1e-10
        Adds ``ridge * n_samples * ‖W_rbf‖²`` (the radial basis weights) to eq.
        ``learn-uns``. Without it, weights of basis
        functions that see almost no data can grow without bound and ruin predictions
        away from the data. In ``cclearn reproduce arm --trials 50`` six of 150 trials had
        test NNCE above 1 without it (78.6, 12.6, 8.7, 3.5, 2.7, 2.1); with ridge=1e-10 the
        same trials give 0.14, 0.024, 0.14, 0.016, 0.026, 0.019 and none exceeds 0.44.
    random_state : int, RandomState instance or None, default=None
        Seeds k-means and the random starts.

    Attributes
    ----------
    basis_ : RadialBasis
        The fitted basis.
    weights_ : ndarray of shape (n_action, n_features)
        W.
    cost_ : float
        Value of eq. ``learn-uns`` at ``weights_``.
    n_features_in_ : int
        Number of state dimensions.
    n_action_ : int
        Number of action dimensions.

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
        coarse_basis: int | None = None,
        linear_features: bool = False,
        width_scale: float = 1.0,
        n_restarts: int = 5,
        screen_iter: int = 5,
        max_iter: int = 50,
        min_energy: float = 0.01,
        ridge: float = 1e-10,
        random_state=None,
    ):
        self.min_energy = min_energy
        self.ridge = ridge
        self.n_basis = n_basis
        self.coarse_basis = coarse_basis
        self.linear_features = linear_features
        self.width_scale = width_scale
        self.n_restarts = n_restarts
        self.screen_iter = screen_iter
        self.max_iter = max_iter
        self.random_state = random_state

    def fit(self, X: ArrayLike, U: ArrayLike) -> NullSpaceComponent:
        """Fit W by Levenberg–Marquardt on eq. ``learn-uns``.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)
        U : array-like of shape (n_samples, n_action)
            Observed actions, n_action >= 2.

        Returns
        -------
        self
        """
        n_basis = check_positive_int(self.n_basis, "n_basis")
        n_restarts = int(check_nonnegative_float(self.n_restarts, "n_restarts"))
        check_positive_int(self.screen_iter, "screen_iter")
        check_nonnegative_float(self.min_energy, "min_energy")
        check_nonnegative_float(self.ridge, "ridge")
        if self.coarse_basis is not None:
            check_nonnegative_float(self.coarse_basis, "coarse_basis")
        check_positive_int(self.max_iter, "max_iter")
        width_scale = check_nonnegative_float(self.width_scale, "width_scale")
        if width_scale == 0:
            raise ValueError("width_scale must be positive; got 0.")
        X = check_matrix(X, "X")
        U = check_actions(U, "U")
        check_same_rows(X=X, U=U)
        if X.shape[0] < n_basis:
            raise ValueError(
                f"need at least as many samples as basis functions: got {X.shape[0]} samples "
                f"and n_basis={n_basis}; lower n_basis or supply more data."
            )
        rng = make_rng(self.random_state)
        basis = RadialBasis(n_basis, width_scale=width_scale, linear_features=self.linear_features)
        basis.fit(X, rng)
        features = basis.transform(X)
        self.basis_ = basis
        self.n_features_in_ = X.shape[1]
        self.n_action_ = U.shape[1]
        with single_threaded_blas():
            self.weights_, self.cost_ = self._optimise(features, X, U, rng, n_restarts)
        return self

    def _optimise(
        self,
        features: NDArray[np.float64],
        X: NDArray[np.float64],
        U: NDArray[np.float64],
        rng: np.random.Generator,
        n_restarts: int,
    ) -> tuple[NDArray[np.float64], float]:
        # only the radial basis weights are penalised: appended linear features are global
        # and do not run away where data are sparse
        ridge = np.zeros((U.shape[1], features.shape[1]))
        ridge[:, : self.n_basis] = self.ridge

        def evaluate(weights: NDArray[np.float64]) -> StructuredResiduals:
            return null_space_residuals(weights, features, U)

        def fit_features(target: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.linalg.lstsq(features, target, rcond=None)[0].T

        # starts are screened (and the coarse model fitted) on at most SCREEN_SAMPLES
        # samples; only the winner is refined on all of them
        subset = _screening_subset(len(U), rng)
        X_screen, U_screen, F_screen = X[subset], U[subset], features[subset]

        def evaluate_screen(weights: NDArray[np.float64]) -> StructuredResiduals:
            return null_space_residuals(weights, F_screen, U_screen)

        floor = 1e-20 * float(np.sum(U**2))
        starts = [fit_features(U)]
        n_coarse = self._coarse_basis()
        if n_coarse:
            # a model too coarse to fit u itself finds a consistent ũ_ns; its prediction,
            # re-expressed in the fine basis, starts the fine fit near that solution
            coarse = NullSpaceComponent(
                n_coarse,
                coarse_basis=0,
                linear_features=self.linear_features,
                width_scale=self.width_scale,
                n_restarts=_COARSE_RESTARTS * n_restarts,
                screen_iter=_COARSE_SCREEN * self.screen_iter,
                max_iter=_COARSE_ITER * self.max_iter,
                min_energy=self.min_energy,
                ridge=self.ridge,
                random_state=rng,
            )
            coarse.fit(X_screen, U_screen)
            starts.append(fit_features(coarse.predict(X)))
        scale = np.sqrt(np.mean(U**2, axis=0))[:, None]
        for _ in range(n_restarts):
            start = np.zeros_like(starts[0])
            start[:, : self.n_basis] = scale * rng.standard_normal((U.shape[1], self.n_basis))
            starts.append(start)
        screened = [
            minimise(
                evaluate_screen,
                F_screen,
                start,
                max_iter=self.screen_iter,
                cost_floor=floor,
                ridge=ridge * len(U_screen),
            )
            for start in starts
        ]
        best = self._choose(screened, F_screen, U_screen)[0]
        refined = minimise(
            evaluate,
            features,
            best,
            max_iter=self.max_iter,
            cost_floor=floor,
            ridge=ridge * len(U),
        )
        # the screened winner scored on all samples, penalty included (no iterations)
        unrefined = minimise(evaluate, features, best, max_iter=0, ridge=ridge * len(U))
        return self._choose([refined, unrefined], features, U)

    def _choose(self, candidates, features, U):
        """The candidate with the lowest cost per unit of null-space energy.

        As ũ shrinks along directions orthogonal to u, the cost of eq. ``learn-uns``
        shrinks too: the raw cost prefers "almost no null-space motion" whenever the true
        ũ_ns is not exactly representable (measured: sinusoidal toy policy, NNCE 0.95 with
        the raw cost against 0.50 with this ratio). Comparing Σ r² / Σ ‖ũ‖² removes that
        pull; candidates below ``min_energy`` of the action energy are passed over unless
        every candidate is.

        Parameters
        ----------
        candidates : list of (weights, cost)
        """
        threshold = self.min_energy * float(np.sum(U**2))
        energies = [float(np.sum((features @ c[0].T) ** 2)) for c in candidates]
        valid = [i for i, e in enumerate(energies) if e >= threshold] or range(len(candidates))
        best = min(valid, key=lambda i: candidates[i][1] / max(energies[i], 1e-300))
        return candidates[best]

    def _coarse_basis(self) -> int:
        if self.coarse_basis is None:
            n_coarse = int(round(np.sqrt(self.n_basis)))
            return n_coarse if 2 <= n_coarse < self.n_basis else 0
        return int(self.coarse_basis)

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
        X = check_matrix(X, "X", n_columns=self.n_features_in_)
        return self.basis_.transform(X) @ self.weights_.T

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
        U = check_matrix(U, "U", n_columns=self.n_action_)
        U_ns = self.predict(X)
        check_same_rows(X=U_ns, U=U)
        return U - U_ns, U_ns
