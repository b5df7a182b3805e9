"""Normalised Gaussian radial basis functions β(x) (paper §3.4).

β_i(x) = K(x − c_i) / Σ_m K(x − c_m), with Gaussian kernels K(d) = exp(−‖d‖² / (2σ²)),
centres c_i from k-means and one width σ taken from the mean distance between centres.
Optionally the raw state x is appended to β, so that a linear-in-parameters model
W β(x) can represent affine functions of x exactly.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.distance import cdist, pdist
from scipy.special import softmax
from sklearn.cluster import KMeans

from ._threads import single_threaded

__all__ = ["RadialBasis"]

# k-means on more points than this gains nothing for placing ~100 centres and costs time
# linear in the data; the centres are fitted on a random subset instead.
_KMEANS_MAX_SAMPLES = 20_000
_NEGLIGIBLE = 1e-100


class RadialBasis:
    """Normalised Gaussian radial basis functions with k-means centres.

    Parameters
    ----------
    n_basis : int
        Number of basis functions M.
    width_scale : float, default=1.0
        σ = width_scale × (mean distance between distinct centres).
    linear_features : bool, default=False
        Append the raw state x to β(x), giving M + n_state features.

    Attributes
    ----------
    centres : ndarray of shape (n_basis, n_state)
    width : float
        The kernel width σ.
    """

    def __init__(self, n_basis: int, *, width_scale: float = 1.0, linear_features: bool = False):
        self.n_basis = n_basis
        self.width_scale = width_scale
        self.linear_features = linear_features
        self.centres: NDArray[np.float64] | None = None
        self.width: float | None = None

    @property
    def n_features(self) -> int:
        """Number of features per sample (M, or M + n_state with linear features)."""
        assert self.centres is not None
        extra = self.centres.shape[1] if self.linear_features else 0
        return self.n_basis + extra

    def fit(self, X: NDArray[np.float64], rng: np.random.Generator) -> RadialBasis:
        """Place the centres by k-means on X and set the width.

        Parameters
        ----------
        X : ndarray of shape (n_samples, n_state)
            Validated states, n_samples >= n_basis.
        rng : numpy.random.Generator
        """
        if X.shape[0] > _KMEANS_MAX_SAMPLES:
            X = X[rng.choice(X.shape[0], _KMEANS_MAX_SAMPLES, replace=False)]
        seed = int(rng.integers(2**31 - 1))
        # one thread: k-means' parallel reductions change the centres' last bits with the
        # thread count, and step 1 amplifies such differences into different minima
        # (measured: 0.08 apart); single-threaded, k-means costs 0.94 s against 0.84 s on
        # 20,000 points and 100 centres here
        with single_threaded():
            kmeans = KMeans(n_clusters=self.n_basis, n_init=3, random_state=seed).fit(X)
        self.set_params(kmeans.cluster_centers_, None, X)
        return self

    def set_params(
        self,
        centres: NDArray[np.float64],
        width: float | None,
        X: NDArray[np.float64] | None = None,
    ) -> None:
        """Set centres and width directly (used by fit and when loading a model)."""
        self.centres = np.array(centres, dtype=np.float64)
        if width is None:
            if self.centres.shape[0] > 1:
                spread = float(np.mean(pdist(self.centres)))
            else:
                spread = float(np.sqrt(np.sum(np.var(X, axis=0)))) if X is not None else 1.0
            width = self.width_scale * spread if spread > 0 else 1.0
        self.width = float(width)

    def transform(self, X: ArrayLike) -> NDArray[np.float64]:
        """Evaluate the features.

        Parameters
        ----------
        X : ndarray of shape (n_samples, n_state)

        Returns
        -------
        ndarray of shape (n_samples, n_features)
            Rows of β sum to one (before any appended linear features).
        """
        assert self.centres is not None and self.width is not None
        X = np.asarray(X, dtype=np.float64)
        # softmax of the log-kernels is the normalised RBF, and stays finite far from
        # every centre, where the kernels themselves underflow to 0 / 0.
        log_kernel = -cdist(X, self.centres, "sqeuclidean") / (2.0 * self.width**2)
        beta = softmax(log_kernel, axis=1)
        # weights far below any that matter are set to 0: left in, their products
        # underflow to subnormal numbers, which slow BLAS down by an order of magnitude
        beta[beta < _NEGLIGIBLE] = 0.0
        if self.linear_features:
            beta = np.hstack([beta, X])
        return beta
