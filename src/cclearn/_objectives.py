"""The paper's objectives for learning N, written as residuals for least squares.

Notation (paper → code)
-----------------------
ũ_ns,n, ũ_ts,n      ``U_ns[n]``, ``U_ts[n]``     null-space / task-space parts of u_n
α_s(x_n)            ``alpha[n]``                 s-th constraint vector (unit, ⟂ α_j, j < s)
Ã_s                 rows α_1 … α_s                learnt constraint matrix with s rows
Ñ_s = I − Ã_sᵀÃ_s   projection after s vectors   (the rows are orthonormal, so Ã⁺ = Ãᵀ)

With orthonormal rows, ‖ũ_ns − Ñ_s ũ_ns‖² = ‖Ã_s ũ_ns‖² = Σ_{j≤s} (α_jᵀ ũ_ns)², so each
objective splits into one term per constraint vector:

* eq. (7) ``learn-n-uns`` (paper eq. 7):  E_ns[Ñ] = Σ_n ‖ũ_ns,n − Ñ_n ũ_ns,n‖²
  — residual of vector s: r_n = α_s(x_n)ᵀ ũ_ns,n (one per sample);
* eq. (8) ``learn-n-uts`` (paper eq. 8):  E_ts[Ñ] = Σ_n ‖Ñ_n ũ_ts,n‖²
  — residual: r_n = w_n − α_s (α_sᵀ w_n), w_n = Ñ_{s−1,n} ũ_ts,n (n_action per sample);
* eq. (9) ``learn-n-with-tasks`` (paper eq. 9):  E[Ñ] = E_ns + E_ts, both residuals stacked.

E_ns never decreases as vectors are added and E_ts never increases: used alone, the first
favours too few constraints (rank of Ñ over-estimated) and the second too many; their sum is
what Algorithm 1 uses to decide the number of constraints.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ._directions import Direction

__all__ = ["OBJECTIVES", "vector_residuals", "objective_terms"]

OBJECTIVES = ("ns", "ts", "combined")


def vector_residuals(
    direction: Direction,
    U_ns: NDArray[np.float64],
    W_ts: NDArray[np.float64] | None,
    objective: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Residuals of one constraint vector under ``objective`` and dr/dθ_n.

    Parameters
    ----------
    direction : Direction
        α of shape (n, Q) and dα/dθ_n of shape (n, Q, D) (or None).
    U_ns : ndarray of shape (n, Q)
        ũ_ns.
    W_ts : ndarray of shape (n, Q) or None
        Ñ_{s−1} ũ_ts, the task-space part not yet explained by earlier vectors; None (no
        task part) makes the task residuals zero, and leaves them out.
    objective : {"ns", "ts", "combined"}

    Returns
    -------
    residuals : ndarray of shape (n, R)
        R = 1 for "ns", Q for "ts", Q + 1 for "combined" (1 without ``W_ts``).
    g : ndarray of shape (n, R, D) or None
        Derivative of each residual with respect to θ_n.
    """
    alpha, d_alpha = direction.alpha, direction.d_alpha
    parts, grads = [], []
    if objective in ("ns", "combined"):
        parts.append(np.einsum("nq,nq->n", alpha, U_ns)[:, None])
        if d_alpha is not None:
            grads.append(np.einsum("nq,nqd->nd", U_ns, d_alpha)[:, None, :])
    if objective in ("ts", "combined") and W_ts is not None:  # None: no task part, zero
        along = np.einsum("nq,nq->n", alpha, W_ts)
        parts.append(W_ts - alpha * along[:, None])
        if d_alpha is not None:
            # d(w − α αᵀw) = −(αᵀw) dα − α (wᵀ dα)
            w_dalpha = np.einsum("nq,nqd->nd", W_ts, d_alpha)
            grads.append(
                -along[:, None, None] * d_alpha - alpha[:, :, None] * w_dalpha[:, None, :]
            )
    residuals = np.concatenate(parts, axis=1)
    g = np.concatenate(grads, axis=1) if d_alpha is not None else None
    return residuals, g


def objective_terms(
    constraint: NDArray[np.float64],
    U_ns: NDArray[np.float64],
    U_ts: NDArray[np.float64] | None,
) -> dict[str, float]:
    """Values of eqs. (7) ``learn-n-uns``, (8) ``learn-n-uts`` and their sum for orthonormal rows.

    Parameters
    ----------
    constraint : ndarray of shape (n, S, Q)
        Orthonormal constraint vectors per sample (S may be 0).
    U_ns : ndarray of shape (n, Q)
    U_ts : ndarray of shape (n, Q) or None
        ``None`` counts as zero (no task part).

    Returns
    -------
    dict
        ``{"ns": E_ns, "ts": E_ts, "combined": E_ns + E_ts}``.
    """
    ns = float(np.sum(np.einsum("nsq,nq->ns", constraint, U_ns) ** 2))
    ts = 0.0
    if U_ts is not None:
        along = np.einsum("nsq,nq->ns", constraint, U_ts)
        remaining = U_ts - np.einsum("nsq,ns->nq", constraint, along)
        ts = float(np.sum(remaining**2))
    return {"ns": ns, "ts": ts, "combined": ns + ts}
