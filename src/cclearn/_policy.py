"""Learn the null-space policy π(x) from null-space components (Howard et al. 2008, 2009).

Once the null-space components u_ns,n = N_n π(x_n) are known (here: learnt with
:class:`~cclearn.ProjectionLearner`), the policy that produced them can be estimated without
knowing N. Each u_ns,n only tells what π looks like along its own direction, so the
objective compares prediction and data after projecting both onto that direction.

Notation (paper → code)
-----------------------
x_n, u_n            ``X[n]``, ``U_ns[n]``           states and null-space components
û_n                 u_n / ‖u_n‖                      unit direction of u_n
P̃_n                 û_n û_nᵀ                         projection onto u_n
π̃(x)                ``predict(X)``                   learnt null-space policy
β(x)                ``RadialBasis.transform(X)``     normalised Gaussian RBF features
W                   ``weights_``                     ``model="rbf"``: π̃(x) = W β(x)
c_k, b_k, B_k       ``basis_.centres``,              ``model="local_linear"``: local models
                    ``offsets_``, ``slopes_``        π̃_k(x) = b_k + B_k (x − c_k)

The objective and why it is linear least squares
------------------------------------------------
Howard et al. minimise E[π̃] = Σ_n ‖P̃_n u_n − P̃_n π̃(x_n)‖². Since u_n lies along û_n,
P̃_n u_n = u_n = ‖u_n‖ û_n, and P̃_n π̃_n = û_n (û_nᵀ π̃_n), so

    P̃_n u_n − P̃_n π̃_n = û_n (‖u_n‖ − û_nᵀ π̃_n),
    ‖P̃_n u_n − P̃_n π̃_n‖² = (‖u_n‖ − û_nᵀ π̃_n)²        (‖û_n‖ = 1).

Each sample gives one scalar residual r_n = ‖u_n‖ − û_nᵀ π̃(x_n). For π̃(x) = W β(x),
û_nᵀ W β_n = (û_n ⊗ β_n) · vec(W), linear in the parameters: E is an ordinary
least-squares problem with design rows û_n ⊗ β_n and targets ‖u_n‖, solved in closed form
(with a small ridge penalty), with no iterative optimiser. The local linear models are each
fitted the same way, by weighted least squares with their receptive-field weights.

Samples with u_n ≈ 0 have no direction û_n and are dropped (they carry no information
about π under this objective); ``n_samples_used_`` records how many remained.

Identifiability
---------------
Only û_nᵀ π(x_n) is ever observed. Under one constant constraint every û_n lies in the
same null space, so the component of π along the constraint normals never enters E: it is
not learnt (the ridge penalty sets it to zero). π̃ then reproduces N π well (small NCPE,
:func:`cclearn.metrics.ncpe`) but not π itself (large NUPE, :func:`cclearn.metrics.nupe`),
and it will not transfer to a constraint whose null space includes the unseen direction.
Data whose constraints vary — several datasets under different constraints pooled, or a
state-dependent constraint such as the arm's A = Λ J(q) — observe π along several
directions near each x and make it identifiable.

References
----------
M. Howard, S. Klanke, M. Gienger, C. Goerick and S. Vijayakumar, "A novel method for
learning policies from variable constraint data", Autonomous Robots 27 (2009).
"""

from __future__ import annotations

import contextlib

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.distance import cdist
from sklearn.utils.validation import check_is_fitted

from ._base import ActionEstimator
from ._basis import RadialBasis
from ._threads import single_threaded_blas
from ._validation import (
    check_choice,
    check_matrix,
    check_nonnegative_float,
    check_positive_int,
    check_same_rows,
    make_rng,
)

__all__ = ["MODELS", "PolicyLearner", "policy_residuals"]

#: Policy models accepted by :class:`PolicyLearner`.
MODELS = ("rbf", "local_linear")

# ‖u_n‖ at or below this fraction of the largest ‖u‖ counts as zero (û_n undefined)
_ZERO_RELATIVE = 1e-10
# kernel width per model when width_scale is None (see the class docstring)
_DEFAULT_WIDTH_SCALE = {"rbf": 1.0, "local_linear": 0.2}
_DEFAULT_RIDGE = {"rbf": 1e-8, "local_linear": 1e-3}
# receptive-field weights below this are treated as zero when fitting a local model
_NEGLIGIBLE = 1e-100


def policy_residuals(Pi_pred: ArrayLike, U_ns: ArrayLike) -> NDArray[np.float64]:
    """Residuals r_n = ‖u_n‖ − û_nᵀ π̃(x_n) of the policy objective.

    ``Σ_n r_n² = Σ_n ‖P̃_n u_n − P̃_n π̃_n‖²``, see the module docstring.

    Parameters
    ----------
    Pi_pred : array-like of shape (n_samples, n_action)
        Policy predictions π̃(x_n).
    U_ns : array-like of shape (n_samples, n_action)
        Null-space components u_n; rows with u_n = 0 give a residual of 0.

    Returns
    -------
    ndarray of shape (n_samples,)
    """
    U_ns = check_matrix(U_ns, "U_ns")
    Pi_pred = check_matrix(Pi_pred, "Pi_pred", n_columns=U_ns.shape[1])
    check_same_rows(Pi_pred=Pi_pred, U_ns=U_ns)
    norms = np.linalg.norm(U_ns, axis=1)
    directions = np.divide(U_ns, norms[:, None], out=np.zeros_like(U_ns), where=norms[:, None] > 0)
    return norms - np.einsum("ni,ni->n", directions, Pi_pred)


def _ridge_solve(
    design: NDArray[np.float64],
    targets: NDArray[np.float64],
    ridge: float,
    weights: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """argmin_θ (Σ w_n (y_n − φ_nᵀθ)²) / Σ w_n + ridge ‖θ‖², via the normal equations.

    With ``ridge == 0`` a rank-deficient problem gets the minimum-norm solution.
    """
    if weights is None:
        weights = np.ones(design.shape[0])
    total = float(np.sum(weights))
    scaled = design * (weights / total)[:, None]
    gram = scaled.T @ design
    rhs = scaled.T @ targets
    if ridge > 0:
        gram[np.diag_indices_from(gram)] += ridge
        # ridge > 0 makes gram definite; lstsq below only if rounding says otherwise
        with contextlib.suppress(np.linalg.LinAlgError):
            return np.linalg.solve(gram, rhs)
    return np.linalg.lstsq(gram, rhs, rcond=None)[0]


class PolicyLearner(ActionEstimator):
    """Learn the null-space policy π̃(x) from null-space components u_ns = N π.

    Minimises Σ_n ‖P̃_n u_n − P̃_n π̃(x_n)‖², P̃_n = u_n u_nᵀ / ‖u_n‖², which reduces to the
    scalar residuals ‖u_n‖ − û_nᵀ π̃(x_n) (module docstring), a linear least-squares
    problem for both models.

    Parameters
    ----------
    model : {"rbf", "local_linear"}, default="rbf"
        ``"rbf"``: π̃(x) = W β(x) with ``n_basis`` normalised Gaussian RBFs.
        ``"local_linear"``: ``n_basis`` local linear models π̃_k(x) = b_k + B_k (x − c_k)
        with Gaussian receptive fields w_k(x) = exp(−‖x − c_k‖² / 2σ²) at k-means centres
        c_k; π̃(x) = Σ_k w_k(x) π̃_k(x) / Σ_k w_k(x). Each local model is fitted separately
        by weighted least squares (weights w_k(x_n)) on the same residuals.
    n_basis : int, default=16
        Number of basis functions or local models; at most the number of usable samples.
    width_scale : float or None, default=None
        Kernel width σ as a multiple of the mean distance between centres; ``None`` uses
        1.0 for ``"rbf"`` and 0.2 for ``"local_linear"``. Local models are fitted
        independently, so wide receptive fields make each one a near-global linear fit
        and the blend too smooth; they need narrower fields than a jointly fitted RBF model.
    ridge : float or None, default=None
        Penalty on the squared parameters, added to the mean squared residual (per local
        model, the weighted mean). It keeps the directions of π that the data do not
        observe near zero (see *Identifiability* in the module docstring). ``None`` uses
        1e-8 for ``"rbf"`` (its Gram matrix is ill-conditioned, and more shrinks the fit)
        and 1e-3 for ``"local_linear"`` (small per-model problems; less lets errors in a
        learnt ũ_ns drive the unobserved slopes, which then extrapolate badly).
    random_state : int, RandomState instance or None, default=None
        Seeds the k-means placement of the centres.

    Attributes
    ----------
    basis_ : RadialBasis
        Centres c_k (``basis_.centres``, shape (n_basis, n_state)) and width σ.
    weights_ : ndarray of shape (n_action, n_basis)
        W (``model="rbf"`` only).
    offsets_ : ndarray of shape (n_basis, n_action)
        b_k (``model="local_linear"`` only).
    slopes_ : ndarray of shape (n_basis, n_action, n_state)
        B_k (``model="local_linear"`` only).
    n_samples_used_ : int
        Samples left after dropping those with u_n ≈ 0.
    cost_ : float
        Mean squared residual (1/n) Σ_n (‖u_n‖ − û_nᵀ π̃(x_n))² on the samples used.
    n_iter_ : int
        Always 0: the fit is a direct (closed-form) solve.
    stop_reason_ : str
        Always ``"closed_form"``.
    n_features_in_ : int
        n_state.
    n_action_ : int
    feature_names_in_ : ndarray of str objects of shape (n_features_in_,)
        Names of the state columns, when X was a table with string column names (a
        DataFrame); a table given later is put into this order (:mod:`cclearn._base`).
    action_names_ : ndarray of str objects of shape (n_action_,)
        Names of the action columns, when the actions were such a table.

    Examples
    --------
    >>> from cclearn.systems import make_toy
    >>> data = make_toy(200, "limit_cycle", theta=0.3, random_state=0)
    >>> policy = PolicyLearner(n_basis=16, random_state=0).fit(data.X, data.U_ns)
    >>> policy.predict(data.X).shape
    (200, 2)
    """

    def __init__(
        self,
        model: str = "rbf",
        n_basis: int = 16,
        *,
        width_scale: float | None = None,
        ridge: float | None = None,
        random_state=None,
    ):
        self.model = model
        self.n_basis = n_basis
        self.width_scale = width_scale
        self.ridge = ridge
        self.random_state = random_state

    def _check_params(self) -> tuple[str, int, float, float]:
        model = check_choice(self.model, "model", MODELS)
        n_basis = check_positive_int(self.n_basis, "n_basis")
        if self.width_scale is None:
            width_scale = _DEFAULT_WIDTH_SCALE[model]
        else:
            width_scale = check_nonnegative_float(self.width_scale, "width_scale")
        if width_scale == 0:
            raise ValueError("width_scale must be positive; got 0.")
        if self.ridge is None:
            ridge = _DEFAULT_RIDGE[model]
        else:
            ridge = check_nonnegative_float(self.ridge, "ridge")
        return model, n_basis, width_scale, ridge

    def fit(self, X: ArrayLike, U_ns: ArrayLike) -> PolicyLearner:
        """Fit π̃ to states and (learnt or true) null-space components.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)
        U_ns : array-like of shape (n_samples, n_action)
            Null-space components, e.g. ``ProjectionLearner.predict_null_space(X)``.
            Rows with ‖u_n‖ ≤ 1e-10 · max_m ‖u_m‖ are dropped (no direction).

        Returns
        -------
        self

        Raises
        ------
        ValueError
            On invalid parameters, non-finite or mis-shaped input, when every u_n is zero,
            or when fewer usable samples than ``n_basis`` remain.
        """
        model, n_basis, width_scale, ridge = self._check_params()
        self._record_names(X, U_ns=U_ns)
        X = check_matrix(X, "X")
        if U_ns is None:
            raise ValueError(
                "U_ns is required: PolicyLearner.fit needs the null-space "
                "components as its target y, but got None."
            )
        U_ns = check_matrix(U_ns, "U_ns")
        check_same_rows(X=X, U_ns=U_ns)
        norms = np.linalg.norm(U_ns, axis=1)
        largest = float(norms.max())
        kept = norms > _ZERO_RELATIVE * largest if largest > 0 else np.zeros(norms.shape, bool)
        n_used = int(kept.sum())
        if n_used == 0:
            raise ValueError(
                "U_ns is zero in every row, so no direction of the policy is observed; "
                "there is nothing to learn from."
            )
        if n_used < n_basis:
            raise ValueError(
                f"{n_used} sample(s) have a non-zero null-space component, fewer than "
                f"n_basis={n_basis}; pass more data or a smaller n_basis."
            )
        X_used, U_used, norms = X[kept], U_ns[kept], norms[kept]
        directions = U_used / norms[:, None]

        basis = RadialBasis(n_basis, width_scale=width_scale).fit(
            X_used, make_rng(self.random_state)
        )
        self.basis_ = basis
        self.n_features_in_ = X.shape[1]
        self.n_action_ = U_ns.shape[1]
        self.n_samples_used_ = n_used
        # one BLAS thread: a threaded solve rounds differently at some shapes (2,500 rows,
        # 100 features, a 7-D action), and the same seed should give the same policy
        with single_threaded_blas():
            if model == "rbf":
                features = basis.transform(X_used)
                design = (directions[:, :, None] * features[:, None, :]).reshape(n_used, -1)
                theta = _ridge_solve(design, norms, ridge)
                self.weights_ = theta.reshape(self.n_action_, n_basis)
            else:
                self._fit_local(X_used, directions, norms, ridge)
        residuals = norms - np.einsum("ni,ni->n", directions, self._predict(X_used))
        self.cost_ = float(np.mean(residuals**2))
        self.n_iter_, self.stop_reason_ = 0, "closed_form"
        return self

    def _receptive_fields(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """Log of the Gaussian receptive-field weights, shape (n_samples, n_basis)."""
        return -cdist(X, self.basis_.centres, "sqeuclidean") / (2.0 * self.basis_.width**2)

    def _fit_local(
        self,
        X: NDArray[np.float64],
        directions: NDArray[np.float64],
        norms: NDArray[np.float64],
        ridge: float,
    ) -> None:
        n, n_state = X.shape
        n_action = directions.shape[1]
        fields = np.exp(self._receptive_fields(X))
        offsets = np.zeros((self.n_basis, n_action))
        slopes = np.zeros((self.n_basis, n_action, n_state))
        for k, centre in enumerate(self.basis_.centres):
            weight = fields[:, k]
            active = weight > _NEGLIGIBLE
            if not active.any():  # no sample in reach: the model stays at zero
                continue
            local = np.hstack([np.ones((int(active.sum()), 1)), X[active] - centre])
            # û_nᵀ (b + B (x − c)) = (û_n ⊗ [1, x − c]) · vec([b, B])
            design = (directions[active][:, :, None] * local[:, None, :]).reshape(
                local.shape[0], -1
            )
            theta = _ridge_solve(design, norms[active], ridge, weight[active]).reshape(
                n_action, n_state + 1
            )
            offsets[k] = theta[:, 0]
            slopes[k] = theta[:, 1:]
        self.offsets_ = offsets
        self.slopes_ = slopes

    def _predict(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.model == "rbf":
            with single_threaded_blas():  # the same bits whatever the thread count
                return self.basis_.transform(X) @ self.weights_.T
        # normalised receptive fields, computed stably far from every centre
        mixing = self.basis_.transform(X)
        offsets = X[:, None, :] - self.basis_.centres[None, :, :]
        local = self.offsets_[None] + np.einsum("kas,nks->nka", self.slopes_, offsets)
        return np.einsum("nk,nka->na", mixing, local)

    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        """Predict the policy π̃(x).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)

        Returns
        -------
        ndarray of shape (n_samples, n_action)
        """
        check_is_fitted(self, "basis_")
        X = self._check_columns(X, "X")
        return self._predict(X)

    # ------------------------------------------------------------ persistence
    def _persist_state(self, prefix: str, arrays: dict) -> dict:
        arrays[prefix + "basis/centres"] = self.basis_.centres
        if self.model == "rbf":
            arrays[prefix + "weights"] = self.weights_
        else:
            arrays[prefix + "offsets"] = self.offsets_
            arrays[prefix + "slopes"] = self.slopes_
        return {
            "basis": {"width": self.basis_.width, "width_scale": self.basis_.width_scale},
            "scalars": {
                "n_features_in_": self.n_features_in_,
                "n_action_": self.n_action_,
                "n_samples_used_": self.n_samples_used_,
                "cost_": self.cost_,
            },
        }

    def _restore_state(self, meta: dict, prefix: str, arrays: dict, jacobian) -> None:
        centres = arrays[prefix + "basis/centres"]
        basis = RadialBasis(centres.shape[0], width_scale=meta["basis"]["width_scale"])
        basis.set_params(centres, meta["basis"]["width"])
        self.n_iter_, self.stop_reason_ = 0, "closed_form"
        self.basis_ = basis
        if self.model == "rbf":
            self.weights_ = arrays[prefix + "weights"]
        else:
            self.offsets_ = arrays[prefix + "offsets"]
            self.slopes_ = arrays[prefix + "slopes"]
