"""What the two step-2 estimators, :class:`~cclearn.ConstraintModel` and
:class:`~cclearn.ClosedFormConstraint`, share besides their kind objects
(:mod:`cclearn._kinds`): the checks of their common parameters and of the (X, ũ_ns, ũ_ts)
they are fitted on, their predictions, and the task variation ũ_ts^⊥ with the warning
raised when it cannot reveal S and the lower bound on S it gives."""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.utils.validation import check_is_fitted

from ._kinds import ConstraintKind, make_kind
from ._linalg import column_space, null_space_projection
from ._threads import single_threaded_blas
from ._validation import (
    check_actions,
    check_choice,
    check_matrix,
    check_nonnegative_float,
    check_positive_int,
    check_same_rows,
)

__all__ = [
    "KINDS",
    "NO_TASK_VARIATION",
    "ConstraintPredictions",
    "IdentifiabilityWarning",
    "TASK_SPAN_CONTRAST",
    "TASK_PART_FIXED",
    "TASK_SPAN_SHARE",
    "check_common_params",
    "check_components",
    "task_span_rank",
    "task_span_spectrum",
    "task_variation",
    "varying_task_part",
    "warn_if_unidentifiable",
]

#: Constraint models of :class:`~cclearn.ConstraintModel` (the closed form has all but
#: ``"vector_field"``: :data:`~cclearn.CLOSED_FORM_KINDS`).
KINDS = ("state_dependent", "state_independent", "selection", "vector_field")


def check_common_params(estimator, kinds: Sequence[str]) -> None:
    """Check ``kind``, ``n_basis``, ``tol``, ``width_scale``, ``n_constraints`` and that a
    ``jacobian`` is given exactly when ``kind="selection"``."""
    check_choice(estimator.kind, "kind", kinds)
    check_positive_int(estimator.n_basis, "n_basis")
    check_nonnegative_float(estimator.tol, "tol")
    if check_nonnegative_float(estimator.width_scale, "width_scale") == 0:
        raise ValueError("width_scale must be positive; got 0.")
    n_constraints = estimator.n_constraints
    if n_constraints is not None and (
        isinstance(n_constraints, bool)
        or not isinstance(n_constraints, (int, np.integer))
        or n_constraints < 0
    ):
        raise ValueError(
            f"n_constraints must be None or a non-negative integer; got {n_constraints!r}."
        )
    if estimator.kind == "selection":
        if not callable(estimator.jacobian):
            raise ValueError(
                "kind='selection' needs jacobian=f, a callable mapping states of shape "
                "(n, n_state) to Jacobians of shape (n, n_task, n_action); "
                f"got {estimator.jacobian!r}."
            )
    elif estimator.jacobian is not None:
        raise ValueError(
            f"jacobian is used only with kind='selection'; got kind={estimator.kind!r}. "
            "Drop the jacobian or choose kind='selection'."
        )


def check_components(
    X: ArrayLike, U_ns: ArrayLike, U_ts: ArrayLike | None
) -> tuple[NDArray, NDArray, NDArray | None, float, float]:
    """Validate the data of a step-2 fit.

    Returns
    -------
    X, U_ns, U_ts : ndarray
        Checked float64 copies (U_ts None if not given).
    energy_ns, energy_ts : float
        Σ‖ũ_ns‖² and Σ‖ũ_ts‖² (0 without U_ts).

    Raises
    ------
    ValueError
        On missing or malformed arrays, fewer than 2 action columns, mismatched rows, or
        an all-zero U_ns (no null space to learn from).
    """
    X = check_matrix(X, "X")
    if U_ns is None:
        check_actions(U_ns, "U_ns")  # raises: U_ns is required
    U_ns = check_matrix(U_ns, "U_ns")  # all-zero U_ns is reported as fully constrained below
    if U_ns.shape[1] < 2:
        raise ValueError(
            f"U_ns must have at least 2 columns (action dimensions); got shape {U_ns.shape}."
        )
    if U_ts is not None:
        U_ts = check_matrix(U_ts, "U_ts", n_columns=U_ns.shape[1])
        check_same_rows(X=X, U_ns=U_ns, U_ts=U_ts)
    else:
        check_same_rows(X=X, U_ns=U_ns)
    energy_ns = float(np.sum(U_ns**2))
    energy_ts = float(np.sum(U_ts**2)) if U_ts is not None else 0.0
    if energy_ns <= 1e-20 * max(energy_ns + energy_ts, 1e-300):
        raise ValueError(
            "U_ns is numerically zero everywhere: the data look fully constrained "
            "(S = n_action), which leaves no null space to learn from."
        )
    return X, U_ns, U_ts, energy_ns, energy_ts


class ConstraintPredictions:
    """``predict_constraint`` and ``predict_projection`` of a fitted step-2 estimator.

    The estimator provides ``_rows(X)``, orthonormal constraint rows at each state of shape
    (n, S, n_action) (checking that it is fitted and that X is valid); its kind object
    gives Ã(x) itself (:meth:`~cclearn._kinds.ConstraintKind.constraint_matrix`).
    """

    def predict_constraint(self, X: ArrayLike) -> NDArray[np.float64]:
        """Predict the constraint matrix Ã(x).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)

        Returns
        -------
        ndarray of shape (n_samples, S, n_action)
            Orthonormal rows for the ``state_*`` kinds; Λ J(x) for ``"selection"``.
            Ã is defined only up to its row space: compare projections, not raw rows.
        """
        check_is_fitted(self, "n_constraints_")
        with single_threaded_blas():  # the same bits whatever the thread count
            return make_kind(self).constraint_matrix(self, X)

    def predict_projection(self, X: ArrayLike) -> NDArray[np.float64]:
        """Predict the null-space projection Ñ(x) = I − Ã⁺Ã.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_state)

        Returns
        -------
        ndarray of shape (n_samples, n_action, n_action)
            Symmetric, idempotent, of rank n_action − S.
        """
        with single_threaded_blas():  # the same bits whatever the thread count
            rows = self._rows(X)
            return null_space_projection(rows, orthonormal_rows=True)


class IdentifiabilityWarning(UserWarning):
    """The data cannot identify the number of constraints S; the message says why.

    Parameters
    ----------
    message : str
    reason : str or None, default=None
        The reason in a few words (``"no task part"``, ``"task part fixed by the
        state"``, ``"rank rule undecided"``, ``"rows within the noise"``, ``"no null
        space left"``; ``"thin margin"`` from :func:`cclearn.recordings.fit_surface`), as
        the fitted constraint's ``identifiability_`` records it: a caught warning's
        ``message.reason``.
    """

    def __init__(self, message: str, reason: str | None = None):
        super().__init__(message)
        self.reason = reason


#: Below this share of the action energy Σ‖u‖², the part of ũ_ts that varies between
#: demonstrations at the same state is taken for absent (see :func:`task_variation`).
NO_TASK_VARIATION = 5e-4


def varying_task_part(kind: ConstraintKind, X, U_ts, features, rng) -> NDArray[np.float64] | None:
    """ũ_ts^⊥ for a step-2 estimator's task terms (both estimators' one copy of the rule).

    ũ_ts less its projection onto the kind's smooth functions of x
    (:meth:`~cclearn._kinds.ConstraintKind.smooth_features`); ``U_ts`` itself for a kind
    without them (``"selection"``: Λ J(x) is not a smooth field to split in), and None
    without U_ts.
    """
    if U_ts is None:
        return None
    smooth = kind.smooth_features(X, features, rng)
    if smooth is None:
        return U_ts
    with single_threaded_blas():
        return task_variation(smooth, U_ts)


def task_variation(features: NDArray[np.float64], U_ts: NDArray[np.float64]) -> NDArray:
    """The part of ũ_ts that is not a function of the state: ũ_ts − Π_β ũ_ts.

    Π_β is the least-squares projection onto the span of the features β(x_n) (per action
    column, over the samples). What remains is the task motion that differs between
    demonstrations passing through the same states, which is what tells a constraint apart
    from null-space motion: any smooth part of ũ_ts could equally be null-space motion that
    eq. (5) ``learn-uns`` left out of ũ_ns (with two or more free directions that equation is
    exactly solved by every ũ = P(x) u_ns, P a projection onto part of the null space).

    Parameters
    ----------
    features : ndarray of shape (n_samples, n_features)
    U_ts : ndarray of shape (n_samples, n_action)

    Returns
    -------
    ndarray of shape (n_samples, n_action)
    """
    basis = column_space(features)
    return U_ts - basis @ (basis.T @ U_ts)


#: :func:`task_span_rank`: the share of the task variation that a local direction must
#: carry to count. Measured with ``benchmarks/task_span.py`` for the second-weakest
#: direction: at least 0.015 on the arm of Table 2 (S = Q − 1, 20 trials of each
#: constraint); on noise-free planes with S < Q − 1, where it holds only step 1's error,
#: at most 0.00089.
TASK_SPAN_SHARE = 0.005

#: :func:`task_span_rank`: how many times the weakest direction's share a direction must
#: carry to count. Noise moves along every direction alike: on planes with S < Q − 1 and
#: noise of σ = 0.05 the second-weakest carried at most 3.0 times the weakest; on the
#: arm, at least 7.9 times (``benchmarks/task_span.py``).
TASK_SPAN_CONTRAST = 4.0

#: :func:`task_span_rank` with this share instead of :data:`TASK_SPAN_SHARE`: the
#: directions that carry so much of the task variation that no error of step 1 passes for
#: them, a floor under the S that the refinement chooses where step 2's two runs disagree
#: (:class:`cclearn.ProjectionLearner`). Measured on the 32 noise-free plane fits of the
#: grid of ``benchmarks/noise_contrast.py`` (``benchmarks/task_span_grid.py``): an error
#: direction of step 1's ũ_ns carried at most 0.013 (R^5, S = 1, where ũ_ns shrinks), a
#: constraint direction at least 0.044 (the third of R^7 with S = 3 from 30 trajectories,
#: which the refinement's rule drops; 0.069 on the other seed); at σ = 0.01, 0.015 and
#: 0.045. The share sits between the two, about 2 times from each.
STRONG_TASK_SHARE = 0.025


def task_span_spectrum(
    variation: NDArray[np.float64], features: NDArray[np.float64]
) -> NDArray[np.float64]:
    """How the task variation spreads over directions at each state, summed over samples.

    The task variation v = ũ_ts^⊥ lies in the row space of A(x) (up to its smooth part,
    where the rows turn with x), so its second moment at a state, M(x) = E[v vᵀ | x], has
    rank at most S. M(x) is estimated by least squares of
    the outer products v_n v_nᵀ on the smooth functions ``features`` (vectorised over
    samples); its eigenvalues at each training state, clipped at zero and sorted in
    ascending order, are summed over the samples and divided by their total.

    Parameters
    ----------
    variation : ndarray of shape (n_samples, n_action)
        ũ_ts^⊥ (:func:`task_variation`).
    features : ndarray of shape (n_samples, n_features)
        Smooth functions of the states (e.g. RBFs).

    Returns
    -------
    ndarray of shape (n_action,)
        Shares of the task variation, weakest local direction first (zeros where there is
        no variation).
    """
    n_samples, n_action = variation.shape
    with single_threaded_blas():
        basis = column_space(features)
        outer = (variation[:, :, None] * variation[:, None, :]).reshape(n_samples, -1)
        moment = (basis @ (basis.T @ outer)).reshape(n_samples, n_action, n_action)
        eigenvalues = np.linalg.eigvalsh(0.5 * (moment + moment.transpose(0, 2, 1)))
    totals = np.clip(eigenvalues, 0.0, None).sum(axis=0)
    whole = float(totals.sum())
    return totals / whole if whole > 0 else totals


def task_span_rank(spectrum: NDArray[np.float64], share: float = TASK_SPAN_SHARE) -> int:
    """A lower bound on S from the task variation: the local directions it moves along.

    ũ_ts^⊥ lies in the row space of A(x), so every direction of ``spectrum`` (of
    :func:`task_span_spectrum`) that carries task variation is a constraint direction.
    A direction counts where its share is at least ``share`` and
    :data:`TASK_SPAN_CONTRAST` times the weakest direction's (noise moves along every
    direction alike). The weakest direction never counts, so the bound is at most Q − 1.
    Smoothing over states where the rows turn can make a few rows look like more (on a
    sphere in R^5, 3 directions for its one row), so this is a check, not an estimate.
    """
    if spectrum.size < 2:
        return 0
    floor = max(share, TASK_SPAN_CONTRAST * float(spectrum[0]))
    return int(np.count_nonzero(spectrum[1:] >= floor))


#: The reason of :func:`warn_if_unidentifiable` where the task part does not vary between
#: demonstrations (also :func:`cclearn._noise_check.warn_of_task_span_cap`'s without noise).
TASK_PART_FIXED = "task part fixed by the state"


def warn_if_unidentifiable(
    U: NDArray[np.float64],
    energy_variation: float,
    first_row: NDArray[np.float64] | None,
    tol: float,
) -> str | None:
    """Warn (:class:`IdentifiabilityWarning`) when the task part cannot reveal S.

    Parameters
    ----------
    U : ndarray of shape (n_samples, n_action)
        The actions u = ũ_ns + ũ_ts.
    energy_variation : float
        Σ‖ũ_ts − Π_β ũ_ts‖², the task motion that varies between demonstrations; below
        ``NO_TASK_VARIATION`` × Σ‖u‖² it is taken for absent.
    first_row : ndarray of shape (n_samples, n_action) or None
        The first constraint vector fitted (None if none was).
    tol : float
        The estimator's ``tol``: a direction carrying at most this share of Σ‖u‖² (a
        constant one, or ``first_row``) is one that u never moves along, as under a
        constraint with b = 0; otherwise u moves in every direction.

    Returns
    -------
    str or None
        The reason given (``"no task part"`` or ``"task part fixed by the state"``), or None
        when no warning was raised.
    """
    energy_u = float(np.sum(U**2))
    if energy_variation > NO_TASK_VARIATION * energy_u:
        return None
    share = energy_variation / max(energy_u, 1e-300)
    quiet = float(np.linalg.eigvalsh(U.T @ U)[0])
    if first_row is not None:
        quiet = min(quiet, float(np.sum(np.einsum("nq,nq->n", first_row, U) ** 2)))
    if quiet <= tol * energy_u:
        reason = "no task part"
        message = (
            "S is not identifiable from these data (no task part): the actions never move "
            f"along some direction, yet only {share:.2g} of their energy varies between "
            "demonstrations, as if b = 0. Eq. (9) learn-n-with-tasks then has no task term to "
            "reward a constraint. For data with b = 0, fit the constraint on U alone without "
            "U_ts (ConstraintModel(...).fit(X, U) or ClosedFormConstraint, with tol set from "
            "the noise level; on the command line `cclearn fit --no-task-part`), or give "
            "n_constraints."
        )
    else:
        reason = TASK_PART_FIXED
        message = (
            "S is not identifiable from these data (task part fixed by the state): only "
            f"{share:.2g} of the action energy varies between demonstrations through the "
            "same states, so u is one smooth function of the state. Either there is no "
            "constraint, or its task part b(x) is the same function of the state in every "
            "demonstration, which eq. (5) learn-uns cannot tell from null-space motion (S = 0 "
            "comes out either way). Record demonstrations whose task targets differ (e.g. a "
            "target drawn per trajectory) through the same states, or give n_constraints."
        )
    warnings.warn(IdentifiabilityWarning(message, reason), stacklevel=3)
    return reason
