"""One object per constraint kind of step 2, shared by both step-2 estimators.

The three models of the constraint matrix differ in a handful of places only; each kind
owns them, so that :class:`~cclearn.ConstraintModel` (Algorithm 1) and
:class:`~cclearn.ClosedFormConstraint` never ask which kind they fit:

=====================  =========================  ==========================  =================
                       ``state_independent``      ``state_dependent``         ``selection``
=====================  =========================  ==========================  =================
features f(x)          1                          β(x) (RBFs, paper §3.4)     1
unit vectors live in   action space (Q)           action space (Q)            task space (n_task)
vector s               N_prev R â(θ)              N_prev R â(W β(x))          λ J(x), λ = B â(θ)
angles per vector      Q − 1                      Q − 1                       n_task − s
starts of vector s     principal dirs of eq. (9)  principal dirs of the fit   free task directions
searched by            all fitted, best by (9)*   screen on a subset, refine  all fitted, best cost
smooth part of ũ_ts    n_basis RBFs of its own    the fit's β(x)              (not split)
closed-form Φ(x)       I                          β(x) ⊗ I                    J(x)
=====================  =========================  ==========================  =================

(* with a task part; else by the fitted objective. Eq. (9) is (9) ``learn-n-with-tasks``,
eq. (10) ``learn-lambda``, eq. (11) ``alpha-representation`` of the paper; R is the fixed
rotation of :func:`~cclearn._directions.chart_towards`, N_prev the projection away from
the vectors fitted before, B a basis of the task directions left by the earlier rows of Λ.)

A fourth kind, ``vector_field`` (:class:`VectorField`, not in the paper), is
``state_dependent`` with the rows given as a field instead of by angles: vector s is
N_prev R v(x) normalised, v(x) = W β(x) ∈ R^Q (Q weights per vector instead of Q − 1),
so that it can follow a normal that turns all the way round (:func:`field_direction`).
The closed form has no such kind: its state-dependent rows are already a field.

A kind object is built from the estimator's parameters by :func:`make_kind`, each time it
is needed (it holds no fitted state, so a loaded model needs nothing more than its
parameters and fitted attributes).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._basis import RadialBasis
from ._directions import (
    Direction,
    chart_towards,
    complement_basis,
    framed_direction,
    orthogonalise,
    orthonormal_rows,
    orthonormal_stack,
    selection_rows,
)
from ._hypersphere import unit_vector, unit_vector_jacobian
from ._validation import check_choice, check_matrix, check_stack

__all__ = [
    "ConstraintKind",
    "Design",
    "KIND_CLASSES",
    "Selection",
    "StateDependent",
    "StateIndependent",
    "VectorField",
    "call_jacobian",
    "charted_direction",
    "field_direction",
    "make_kind",
]


@dataclass
class Design:
    """What a kind needs of the states: features and (selection) Jacobians.

    Attributes
    ----------
    features : ndarray of shape (n_samples, n_features)
        f(x_n): β(x_n) for ``"state_dependent"``, else a column of ones.
    jacobians : ndarray of shape (n_samples, n_task, n_action) or None
        J(x_n), ``"selection"`` only.
    basis : RadialBasis or None
        The fitted β (``"state_dependent"`` only).
    n_task : int
        Rows of J (n_action for the kinds without a Jacobian).
    """

    features: NDArray[np.float64]
    jacobians: NDArray[np.float64] | None
    basis: RadialBasis | None
    n_task: int


def call_jacobian(
    jacobian: Callable[[NDArray[np.float64]], ArrayLike],
    X: NDArray[np.float64],
    n_action: int,
    n_task: int | None,
) -> NDArray[np.float64]:
    """J(X) of shape (n, n_task, n_action), checked; the callable gets a copy of X."""
    try:
        raw = jacobian(X.copy())
    except Exception as exc:  # the user's callable: report what it raised
        raise ValueError(f"jacobian(X) raised {type(exc).__name__}: {exc}") from exc
    return check_stack(raw, "jacobian(X)", (X.shape[0], n_task, n_action))


def charted_direction(theta, chart, previous, derivative: bool) -> Direction:
    """α_n = normalise(N_prev,n R â(θ_n)) with its derivative (constraint vectors in
    action space, eq. (11) in the frame R). The projection N_prev keeps α orthogonal to
    the earlier vectors; it is singular only where R â(θ_n) falls into their span, which
    the angles themselves control and the fit avoids (a fixed basis of the free
    directions would instead break wherever the earlier vectors swing into it).

    Parameters
    ----------
    theta : ndarray of shape (n, Q - 1)
    chart : ndarray of shape (Q, Q)
        R.
    previous : ndarray of shape (n, S_prev, Q)
    derivative : bool
    """
    raw = unit_vector(theta) @ chart.T
    d_raw = np.einsum("qk,nkd->nqd", chart, unit_vector_jacobian(theta)) if derivative else None
    return orthogonalise(raw, d_raw, previous)


def field_direction(values, chart, previous, derivative: bool) -> Direction:
    """α_n = normalise(N_prev,n R v_n) with its derivative, for rows given as a vector
    field v(x) = W f(x) in action space instead of angles (kind ``"vector_field"``).

    A field can turn through every direction as x moves (the normals of a sphere), where
    eq. (11)'s angles cannot: θ(x) continuous over a closed surface makes â(θ(x)) a map
    that contracts to a point, which the normal map of a sphere is not (even up to sign).
    α is singular only where N_prev R v vanishes.

    Parameters
    ----------
    values : ndarray of shape (n, Q)
        v_n in the frame R.
    chart : ndarray of shape (Q, Q)
        R.
    previous : ndarray of shape (n, S_prev, Q)
    derivative : bool
    """
    raw = values @ chart.T
    d_raw = np.broadcast_to(chart, (len(values), *chart.shape)) if derivative else None
    return orthogonalise(raw, d_raw, previous)


def _leading_directions(projection: NDArray[np.float64], k: int) -> NDArray[np.float64]:
    """Orthonormal columns spanning the k leading eigenvectors of a (mean) projection."""
    _, vectors = np.linalg.eigh(projection)
    return vectors[:, ::-1][:, :k]


class _ChartedVector:
    """Vector map θ → (α, None) of the charted kinds for one frame R (see
    :func:`charted_direction`, or :func:`field_direction` for ``"vector_field"``); the
    second item is the new row of Λ for selection."""

    def __init__(self, frame, previous, direction=charted_direction):
        self.frame, self.previous, self.direction = frame, previous, direction

    def __call__(self, theta, derivative: bool = True) -> tuple[Direction, None]:
        return self.direction(theta, self.frame, self.previous, derivative), None


class _SelectionVector:
    """Vector map θ → (α, λ) of a new row λ = B â(θ) of Λ: α_n = normalise(N_prev J_nᵀ λ)
    (the rows of Λ J_n are the constraint vectors, eq. (10))."""

    def __init__(self, row_basis, jacobians, previous):
        self.row_basis, self.jacobians, self.previous = row_basis, jacobians, previous

    def __call__(self, theta, derivative: bool = True) -> tuple[Direction, NDArray]:
        row = framed_direction(theta[:1], self.row_basis, derivative=derivative)
        raw = np.einsum("ntq,t->nq", self.jacobians, row.alpha[0])
        d_raw = None
        if derivative:
            d_raw = np.einsum("ntq,td->nqd", self.jacobians, row.d_alpha[0])
        return orthogonalise(raw, d_raw, self.previous), row.alpha[0]


class ConstraintKind:
    """The interface: what either step-2 estimator asks of a constraint model.

    Parameters
    ----------
    n_basis, width_scale, linear_features, jacobian
        The estimator's parameters of the same names.
    """

    #: The ``kind`` parameter naming this class.
    name: ClassVar[str]
    #: ũ_ts is replaced by its part that varies between demonstrations, and S is chosen
    #: by the task-variation rule (see :mod:`cclearn._constraints`).
    splits_task_part: ClassVar[bool] = True
    #: Algorithm 1 compares the starts of a vector by eq. (9) (with a task part) rather
    #: than by the fitted objective, and builds them from eq. (9).
    ranks_starts: ClassVar[bool] = False
    #: Algorithm 1 screens the starts on a subset and refines the best (many weights per
    #: vector), instead of fitting every start on all rows.
    screens_starts: ClassVar[bool] = False
    #: The closed form takes its candidate rows from the task-energy fraction (with a
    #: task part) instead of from the stationary eigenproblem.
    rows_from_task_fraction: ClassVar[bool] = False
    #: The rows may turn with x, so that eq. (7) pins them only where one free direction
    #: is left (``ConstraintModel(objective="auto")``, :mod:`cclearn._constraints`).
    rows_turn: ClassVar[bool] = False
    #: How a vector's weights become its direction: :func:`charted_direction` (eq. (11))
    #: or :func:`field_direction`.
    direction: ClassVar[Callable] = staticmethod(charted_direction)

    def __init__(self, n_basis: int, width_scale: float, linear_features: bool, jacobian):
        self.n_basis = n_basis
        self.width_scale = width_scale
        self.linear_features = linear_features
        self.jacobian = jacobian

    # ------------------------------------------------------------------ states
    def fit_design(self, X: NDArray[np.float64], n_action: int, rng) -> Design:
        """The design at the training states (fits β where the kind has one)."""
        return Design(np.ones((X.shape[0], 1)), None, None, n_action)

    def design_at(self, X, basis: RadialBasis | None, n_action: int, n_task: int) -> Design:
        """The design at new states for a fitted model."""
        features = basis.transform(X) if basis is not None else np.ones((X.shape[0], 1))
        return Design(features, None, basis, n_task)

    def smooth_features(self, X, features, rng) -> NDArray[np.float64] | None:
        """Smooth functions of x that the task variation ũ_ts^⊥ is taken orthogonal to
        (None: ũ_ts is used as it is)."""
        return features

    # ----------------------------------------------------- Algorithm 1 (iterative)
    def free_directions(self, previous, rows) -> NDArray[np.float64]:
        """Orthonormal columns (width, k) of the directions still free for a new vector.

        Parameters
        ----------
        previous : ndarray of shape (n, S_prev, Q)
            The vectors fitted so far, per sample.
        rows : ndarray of shape (S_prev, n_task)
            The rows of Λ fitted so far (selection; empty otherwise).
        """
        n_action = previous.shape[2]
        mean_projection = np.eye(n_action) - np.mean(
            np.einsum("nsq,nsr->nqr", previous, previous), axis=0
        )
        return _leading_directions(mean_projection, n_action - previous.shape[1])

    def vector_starts(self, free, U_ns, W_ts, objective: str, n_restarts, rng) -> list:
        """Start directions of a vector: principal directions of an objective, then random.

        A constant α minimises αᵀ C α, C = Σ ũ_ns ũ_nsᵀ − Σ w wᵀ (w the task variation not
        yet explained), terms as in the fitting objective; kinds that rank their starts
        (:attr:`ranks_starts`) use both terms whenever there is a task part, i.e. the starts
        of eq. (9): with eq. (7) alone, the eigenvectors of a (near-)degenerate null
        eigenspace of Σ ũ_ns ũ_nsᵀ are arbitrary.
        """
        C = np.zeros((U_ns.shape[1], U_ns.shape[1]))
        by_rank = W_ts is not None and self.ranks_starts
        if objective in ("ns", "combined") or by_rank:
            C += U_ns.T @ U_ns
        if (objective in ("ts", "combined") or by_rank) and W_ts is not None:
            C -= W_ts.T @ W_ts
        _, sub = np.linalg.eigh(free.T @ C @ free)
        candidates = [free @ sub[:, i] for i in range(sub.shape[1])]
        random = rng.standard_normal((int(n_restarts), free.shape[1]))
        return candidates + [free @ r for r in random]

    def frame(self, free, start) -> NDArray[np.float64]:
        """The fixed frame of a vector fitted from ``start``: R with R e_Q ∝ start."""
        return chart_towards(start)

    def n_angles(self, free, n_action: int) -> int:
        """Angles of a vector (eq. (11)): the charted vectors use all Q − 1."""
        return n_action - 1

    def weight_rows(self, size: int) -> int:
        """Rows of the stored weights ``weights_[s]`` (padded with zeros) for vectors of
        ``size`` components."""
        return size - 1

    def start_weights(self, n_angles: int, n_features: int) -> NDArray[np.float64]:
        """W at the start: θ(x) = π/2, so that â = e_k everywhere (a quarter turn from
        every singularity of eq. (11))."""
        start = np.zeros((n_angles, n_features))
        start[:, :1] = np.pi / 2
        return start

    def vector_map(self, frame, previous, rows, jacobians) -> Callable:
        """θ → (Direction, new row of Λ or None) for a vector in ``frame``."""
        return _ChartedVector(frame, previous, self.direction)

    def fitted_rows(self, design: Design, weights, frames, selection) -> NDArray[np.float64]:
        """Orthonormal rows (n, S, Q) of a fitted :class:`~cclearn.ConstraintModel`."""
        features = design.features
        previous = np.zeros((features.shape[0], 0, frames.shape[1]))
        for s in range(weights.shape[0]):
            theta = features @ weights[s].T
            alpha = self.direction(theta, frames[s], previous, False).alpha
            previous = np.concatenate([previous, alpha[:, None, :]], axis=1)
        return previous

    def fitted_attributes(self, rows) -> dict:
        """Fitted attributes of this kind only (``selection_`` for ``"selection"``)."""
        return {}

    # ------------------------------------------------------------ closed form
    def regressors(self, design: Design) -> NDArray[np.float64]:
        """Φ(x_n): features (n, n_features), or Jacobians (n, n_task, n_action)."""
        return design.features

    def component_shape(self, regressors, n_action: int) -> tuple[int, int]:
        """Shape (n_features, n_width) of a candidate row w of the closed form."""
        return regressors.shape[1], n_action

    def lift(self, regressors, U: NDArray[np.float64]) -> NDArray[np.float64]:
        """z_n = Φ(x_n) u_n for every sample, shape (n, n_parameters)."""
        return np.einsum("nf,nq->nfq", regressors, U).reshape(U.shape[0], -1)

    def row_metric(self, regressors, n_action: int) -> NDArray[np.float64]:
        """D with wᵀ D w = Σ_n ‖wᵀ Φ(x_n)‖², shape (n_parameters, n_parameters)."""
        return np.kron(regressors.T @ regressors, np.eye(n_action))

    def nested_rows(self, regressors, components, component_weights, n_rows: int):
        """Orthonormal rows (n, n_rows, n_action) whose first S' span Ã(x) with S' rows."""
        rows = orthonormal_rows(components[:n_rows, 0, :])
        return np.broadcast_to(rows, (regressors.shape[0], *rows.shape)).copy()

    def constraint_matrix(self, estimator, X) -> NDArray[np.float64]:
        """Ã(x) of a fitted estimator (its orthonormal rows, for the charted kinds)."""
        return estimator._rows(X)


class StateIndependent(ConstraintKind):
    """A constant Ã with orthonormal rows."""

    name = "state_independent"
    ranks_starts = True

    def smooth_features(self, X, features, rng) -> NDArray[np.float64]:
        """``n_basis`` RBFs fitted here with a child of ``rng``, so that the rest of the
        fit draws the same numbers as without them."""
        try:
            child = rng.spawn(1)[0]
        except (AttributeError, TypeError, ValueError):  # a generator without a seed sequence
            child = np.random.default_rng(0)
        basis = RadialBasis(
            min(self.n_basis, X.shape[0]),
            width_scale=self.width_scale,
            linear_features=self.linear_features,
        )
        return basis.fit(X, child).transform(X)


class StateDependent(ConstraintKind):
    """Rows α̂_s(x) with angles θ_s(x) = W_s β(x) (paper §3.4)."""

    name = "state_dependent"
    screens_starts = True
    rows_from_task_fraction = True
    rows_turn = True

    def fit_design(self, X, n_action, rng) -> Design:
        n_samples = X.shape[0]
        if n_samples < self.n_basis:
            raise ValueError(
                f"need at least as many samples as basis functions: got {n_samples} "
                f"samples and n_basis={self.n_basis}."
            )
        basis = RadialBasis(
            self.n_basis, width_scale=self.width_scale, linear_features=self.linear_features
        ).fit(X, rng)
        return Design(basis.transform(X), None, basis, n_action)

    def start_weights(self, n_angles, n_features) -> NDArray[np.float64]:
        # β sums to one over the radial features: θ(x) = π/2 with those alone
        start = np.zeros((n_angles, n_features))
        start[:, : self.n_basis] = np.pi / 2
        return start

    def nested_rows(self, regressors, components, component_weights, n_rows):
        """Right singular vectors of the weighted stack [ω_k w_kᵀ Φ(x_n)]_k per sample."""
        weighted = components * component_weights[:, None, None]
        stack = np.einsum("nf,kfq->nkq", regressors, weighted)
        _, _, vh = np.linalg.svd(stack, full_matrices=False)
        return vh[:, :n_rows, :]


class VectorField(StateDependent):
    """Rows α_s(x) = normalise(N_prev R v_s(x)) with v_s(x) = W_s β(x) ∈ R^Q: a vector
    field in action space (not in the paper). Eq. (11)'s angles cannot follow a normal
    that turns all the way round (:func:`field_direction`); a field can, at the price of
    one more weight row per vector (Q instead of Q − 1). Everything else is
    ``"state_dependent"``'s."""

    name = "vector_field"
    direction = staticmethod(field_direction)

    def n_angles(self, free, n_action: int) -> int:
        return n_action

    def weight_rows(self, size: int) -> int:
        return size

    def start_weights(self, n_angles, n_features) -> NDArray[np.float64]:
        # β sums to one over the radial features: v(x) = e_Q, which R takes to the start
        start = np.zeros((n_angles, n_features))
        start[-1, : self.n_basis] = 1.0
        return start


class Selection(ConstraintKind):
    """Ã(x) = Λ J(x) for a given Jacobian, Λ with orthonormal rows (eq. (10))."""

    name = "selection"
    # Λ J(x) is not a smooth field that ũ_ts could be split in, and the arm's rule is kept
    splits_task_part = False

    def fit_design(self, X, n_action, rng) -> Design:
        jacobians = call_jacobian(self.jacobian, X, n_action, None)
        return Design(np.ones((X.shape[0], 1)), jacobians, None, jacobians.shape[1])

    def design_at(self, X, basis, n_action, n_task) -> Design:
        jacobians = call_jacobian(self.jacobian, X, n_action, n_task)
        return Design(np.ones((X.shape[0], 1)), jacobians, None, n_task)

    def smooth_features(self, X, features, rng) -> None:
        return None

    def free_directions(self, previous, rows) -> NDArray[np.float64]:
        """The task-space directions left free by the rows of Λ so far."""
        n_task = rows.shape[1]
        return _leading_directions(np.eye(n_task) - rows.T @ rows, n_task - len(rows))

    def vector_starts(self, free, U_ns, W_ts, objective, n_restarts, rng) -> list:
        """Start rows of Λ: the free task-space directions, then random ones."""
        random = rng.standard_normal((int(n_restarts), free.shape[1]))
        return [free[:, i] for i in range(free.shape[1])] + [free @ r for r in random]

    def frame(self, free, start) -> NDArray[np.float64]:
        """B R: the free directions, rotated so that the last one points along ``start``."""
        return free @ chart_towards(free.T @ start)

    def n_angles(self, free, n_action) -> int:
        return free.shape[1] - 1

    def vector_map(self, frame, previous, rows, jacobians) -> _SelectionVector:
        return _SelectionVector(complement_basis(rows[None], frame), jacobians, previous)

    def fitted_rows(self, design, weights, frames, selection) -> NDArray[np.float64]:
        return selection_rows(selection, design.jacobians)

    def fitted_attributes(self, rows) -> dict:
        return {"selection_": rows}

    def regressors(self, design) -> NDArray[np.float64]:
        return design.jacobians

    def component_shape(self, regressors, n_action) -> tuple[int, int]:
        return 1, regressors.shape[1]

    def lift(self, regressors, U) -> NDArray[np.float64]:
        return np.einsum("ntq,nq->nt", regressors, U)

    def row_metric(self, regressors, n_action) -> NDArray[np.float64]:
        return np.einsum("ntq,nsq->ts", regressors, regressors)

    def nested_rows(self, regressors, components, component_weights, n_rows):
        """The rows of Λ J(x_n), Λ = the first candidates orthonormalised, per sample."""
        rows = orthonormal_rows(components[:n_rows, 0, :])
        return orthonormal_stack(np.einsum("st,ntq->nsq", rows, regressors))

    def constraint_matrix(self, estimator, X) -> NDArray[np.float64]:
        """Λ J(x) itself (its rows are not orthonormalised)."""
        X = check_matrix(X, "X", n_columns=estimator.n_features_in_)
        if estimator.n_constraints_ == 0:
            return np.zeros((X.shape[0], 0, estimator.n_action_))
        jacobians = call_jacobian(self.jacobian, X, estimator.n_action_, estimator.n_task_)
        return np.einsum("st,ntq->nsq", estimator.selection_, jacobians)


#: The kind classes by the name of the ``kind`` parameter.
KIND_CLASSES: dict[str, type[ConstraintKind]] = {
    cls.name: cls for cls in (StateDependent, StateIndependent, Selection, VectorField)
}


def make_kind(estimator) -> ConstraintKind:
    """The kind object of a step-2 estimator, from its parameters (``kind`` checked)."""
    check_choice(estimator.kind, "kind", tuple(KIND_CLASSES))
    return KIND_CLASSES[estimator.kind](
        estimator.n_basis, estimator.width_scale, estimator.linear_features, estimator.jacobian
    )
