"""Two-dimensional toy system with a one-dimensional constraint (paper §4.2).

Notation (Lin & Howard, §2 and §4.2) and variable names::

    x ∈ (-1, 1)²          X      states, i.i.d. uniform
    α̂ = (cos θ, sin θ)    A      constraint A = α̂ ∈ R^{1×2}, θ ~ U(0, π]
    ρ = α̂·x               -      position along α̂
    b = β_ts (ρ* − ρ)      b      task-space policy, β_ts = 0.1, ρ* ~ U[-2, 2]
    π(x)                   Pi     null-space policy (linear, limit cycle, sinusoidal)
    u = A⁺ b + N π         U      observed action, N = I − A⁺A

References
----------
H.-C. Lin and M. Howard, "Learning Null Space Projections in Operational Space
Formulation".
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import check_matrix_rows, check_positive_int, make_rng
from ._dataset import ConstrainedDataset
from ._projection import constrained_action

__all__ = [
    "TASK_GAIN",
    "TOY_POLICIES",
    "limit_cycle_policy",
    "linear_policy",
    "make_toy",
    "sinusoidal_policy",
]

#: Names accepted by :func:`make_toy` for the null-space policy.
TOY_POLICIES = ("linear", "limit_cycle", "sinusoidal")

#: Scaling factor β_ts of the task-space attractor (eq. 15 of the paper, ``task-space-policy``).
TASK_GAIN = 0.1

_LINEAR_GAINS = np.array([[2.0, 4.0, 0.0], [1.0, 3.0, -1.0]])
_LIMIT_CYCLE_RHO = 0.75
_LIMIT_CYCLE_ANGULAR_VELOCITY = 1.0


def linear_policy(X: ArrayLike) -> NDArray[np.float64]:
    """Linear null-space policy ``π = −L x̄`` with ``x̄ = (xᵀ, 1)ᵀ``.

    ``L`` has rows (2, 4, 0) and (1, 3, −1), so ``π(0, 0) = (0, 1)``.

    Parameters
    ----------
    X : array-like of shape (n_samples, 2)
        States.

    Returns
    -------
    Pi : ndarray of shape (n_samples, 2)
        Policy values.
    """
    X, _ = check_matrix_rows(X, 2, "X")
    X_bar = np.hstack([X, np.ones((X.shape[0], 1))])
    return -X_bar @ _LINEAR_GAINS.T


def limit_cycle_policy(X: ArrayLike) -> NDArray[np.float64]:
    """Limit-cycle null-space policy, ``ṙ = r(ρ − r²)``, ``φ̇ = 1 rad/s``, ``ρ = 0.75``.

    With ``x = (r cos φ, r sin φ)`` the Cartesian velocity is
    ``π = (ṙ/r) x + φ̇ (−x₂, x₁)``. The formula is taken literally from the
    paper, so the radial velocity vanishes at ``r = √ρ ≈ 0.866`` (the paper
    calls ρ the radius; the equation puts the cycle at √ρ).

    Parameters
    ----------
    X : array-like of shape (n_samples, 2)
        States.

    Returns
    -------
    Pi : ndarray of shape (n_samples, 2)
        Policy values.
    """
    X, _ = check_matrix_rows(X, 2, "X")
    radial_rate = _LIMIT_CYCLE_RHO - np.sum(X**2, axis=1, keepdims=True)
    rotated = np.stack([-X[:, 1], X[:, 0]], axis=1)
    return radial_rate * X + _LIMIT_CYCLE_ANGULAR_VELOCITY * rotated


def sinusoidal_policy(X: ArrayLike) -> NDArray[np.float64]:
    """Sinusoidal null-space policy ``π = (cos z₁ cos z₂, −sin z₁ sin z₂)``.

    ``z₁ = π x₁`` and ``z₂ = π (x₂ + ½)``.

    Parameters
    ----------
    X : array-like of shape (n_samples, 2)
        States.

    Returns
    -------
    Pi : ndarray of shape (n_samples, 2)
        Policy values.
    """
    X, _ = check_matrix_rows(X, 2, "X")
    z1 = np.pi * X[:, 0]
    z2 = np.pi * (X[:, 1] + 0.5)
    return np.stack([np.cos(z1) * np.cos(z2), -np.sin(z1) * np.sin(z2)], axis=1)


_POLICY_FUNCTIONS: dict[str, Callable[[ArrayLike], NDArray[np.float64]]] = {
    "linear": linear_policy,
    "limit_cycle": limit_cycle_policy,
    "sinusoidal": sinusoidal_policy,
}


def make_toy(
    n_samples: int = 150,
    policy: str = "limit_cycle",
    *,
    theta: float | None = None,
    noise: float = 0.0,
    random_state: None | int | np.random.Generator = None,
) -> ConstrainedDataset:
    """Sample the 2-D toy system of §4.2 with a 1-D constraint ``A = α̂``.

    Parameters
    ----------
    n_samples : int, default=150
        Number of independent data points.
    policy : {"linear", "limit_cycle", "sinusoidal"}, default="limit_cycle"
        Null-space policy π, see :data:`TOY_POLICIES`.
    theta : float, optional
        Constraint angle, ``α̂ = (cos θ, sin θ)``. Drawn once for the data set
        from U(0, π] if not given.
    noise : float, default=0.0
        Noise level as a fraction. Isotropic Gaussian noise is added to π with
        total variance (summed over both dimensions) equal to
        ``noise × trace(Cov(U_clean))``, where ``U_clean`` are the noise-free
        actions of this data set (population covariance, ``ddof=0``). The noisy
        π is then projected, so the observations stay constraint-consistent.
    random_state : None, int or numpy.random.Generator, optional
        Seed or generator for reproducible data.

    Returns
    -------
    dataset : ConstrainedDataset
        ``X`` of shape (n_samples, 2), ``A`` of shape (n_samples, 1, 2). The
        ground truth describes the system that was actually run: ``Pi`` is the
        noisy π and ``U_ns = N Pi``. ``info`` holds ``theta``, ``alpha``,
        ``policy``, ``task_gain``, ``noise``, ``noise_std`` (per dimension) and
        ``per_sample`` with ``targets`` (ρ*, shape (n_samples,)) and
        ``Pi_clean`` (noise-free π).

    Notes
    -----
    The paper draws ρ* ~ U[−2, 2] "for each trajectory" but its data points are
    drawn independently across the space; here every data point is its own
    trajectory with its own ρ*, and ``trajectory`` is ``0 .. n_samples − 1``.

    Examples
    --------
    >>> data = make_toy(150, "linear", random_state=0)
    >>> data.X.shape, data.A.shape
    ((150, 2), (150, 1, 2))
    """
    n_samples = check_positive_int(n_samples, "n_samples")
    if policy not in _POLICY_FUNCTIONS:
        raise ValueError(f"policy must be one of {TOY_POLICIES}, got {policy!r}.")
    if not np.isfinite(noise) or noise < 0:
        raise ValueError(f"noise must be a finite fraction >= 0, got {noise!r}.")
    rng = make_rng(random_state, stream="data")

    if theta is None:
        # 1 - U[0, 1) lies in (0, 1], giving θ ~ U(0, π] as in the paper.
        theta = np.pi * (1.0 - rng.random())
    elif not np.isfinite(theta):
        raise ValueError(f"theta must be a finite angle in radians, got {theta!r}.")
    theta = float(theta)
    alpha = np.array([np.cos(theta), np.sin(theta)])

    X = rng.uniform(-1.0, 1.0, size=(n_samples, 2))
    targets = rng.uniform(-2.0, 2.0, size=n_samples)
    A = np.broadcast_to(alpha, (n_samples, 1, 2)).copy()
    b = (TASK_GAIN * (targets - X @ alpha))[:, np.newaxis]
    Pi_clean = _POLICY_FUNCTIONS[policy](X)

    U_clean, _, _, _ = constrained_action(A, b, Pi_clean)
    noise_std = float(np.sqrt(noise * np.trace(np.cov(U_clean, rowvar=False, ddof=0)) / 2.0))
    Pi = Pi_clean + noise_std * rng.standard_normal((n_samples, 2)) if noise > 0 else Pi_clean
    U, U_ts, U_ns, N = constrained_action(A, b, Pi)

    info = {
        "system": "toy",
        "policy": policy,
        "theta": theta,
        "alpha": alpha,
        "task_gain": TASK_GAIN,
        "noise": float(noise),
        "noise_std": noise_std,
        "per_sample": {"targets": targets, "Pi_clean": Pi_clean},
    }
    return ConstrainedDataset(
        X=X,
        U=U,
        U_ts=U_ts,
        U_ns=U_ns,
        Pi=Pi,
        A=A,
        b=b,
        N=N,
        trajectory=np.arange(n_samples),
        info=info,
    )
