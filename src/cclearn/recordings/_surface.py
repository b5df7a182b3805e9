"""Learning the constraint of a recording, and checking it without ground truth.

A recording made under a constant constraint with no task part (b = 0, e.g. a fingertip
sliding on a table) gives u = N π: the whole observation lies in the null space, so the
constraint is fitted directly on the velocities U (no step 1). :func:`fit_surface` chooses
the number of constraints S by a held-out rule (see there), and :func:`validate_surface`
gives the checks available without ground truth: the angles to the normals of a plane and
of a quadric fitted to the positions, and a held-out NPOE.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._constraints import ConstraintModel
from .._step2 import IdentifiabilityWarning
from .._validation import (
    check_choice,
    check_matrix,
    check_nonnegative_float,
    check_positive_int,
)
from ._geometry import QuadricSurface, fit_quadric, plane_normal
from ._loading import Recording

__all__ = [
    "HELDOUT_SHARE",
    "SurfaceFit",
    "SurfaceValidation",
    "fit_surface",
    "heldout_shares",
    "validate_surface",
]


@dataclass(frozen=True)
class SurfaceFit:
    """Result of :func:`fit_surface`.

    Attributes
    ----------
    model : ConstraintModel or ClosedFormConstraint
    n_constraints : int
        S.
    rule : str
        How S was chosen, in words.
    tol : float
        The ``tol`` given to the model (relative to Σ‖u‖²) by ``rule="noise"``, else NaN.
    noise_energy : float
        N σ²: the energy noise alone puts along one direction (NaN unless ``noise`` given).
    direction_energies : ndarray of shape (d,)
        Energy Σ(vᵀu)² along the principal directions v of U, smallest first, and in units
        of ``noise_energy`` in ``direction_energies / noise_energy``.
    heldout_shares : ndarray of shape (d - 1,) or None
        ``rule="heldout"``: the held-out energy along each learnt constraint vector, in
        units of an average direction's (Σ‖u‖²/d); see :func:`fit_surface`.
    share : float
        The threshold on ``heldout_shares`` (NaN for the other rules).
    uncertain : bool
        True when a share that decided S (the last kept, the first rejected) lies within a
        factor 1.5 of the threshold: S rests on a thin margin (a warning said so).
    """

    model: ConstraintModel
    n_constraints: int
    rule: str
    tol: float
    noise_energy: float
    direction_energies: NDArray[np.float64]
    heldout_shares: NDArray[np.float64] | None = None
    share: float = float("nan")
    uncertain: bool = False


#: ``rule="heldout"``'s default threshold: a constraint vector carries at most half the
#: held-out energy of an average direction. Measured on the simulated recordings of
#: ``benchmarks/surface_recordings.py`` (plane, sphere, cylinder, saddle; circles and free
#: strokes) true normals carry 0.01–0.3 of it and free directions 1.1–2.1.
HELDOUT_SHARE = 0.5


def _folds(groups: NDArray | None, n: int, n_folds: int) -> tuple[NDArray, str]:
    """Fold of each sample: whole trajectories when there are enough, else time blocks."""
    if groups is not None:
        ids, inverse = np.unique(groups, return_inverse=True)
        if ids.size >= n_folds:
            return inverse % n_folds, f"{n_folds} folds of whole trajectories"
    return np.minimum(np.arange(n) * n_folds // n, n_folds - 1), (
        f"{n_folds} consecutive blocks of samples"
    )


def heldout_shares(
    X: NDArray, U: NDArray, make_model, folds: NDArray, n_folds: int
) -> NDArray[np.float64]:
    """Held-out energy along each of d − 1 nested constraint vectors, per average direction.

    For each fold, d − 1 vectors are fitted on the other folds (Algorithm 1 adds them one at
    a time, so the first k are the model with S = k); on the fold, the energy Σ(q_k(x)ᵀu)²
    along the k-th of their orthonormalised rows is summed. Pooled over folds and divided by
    Σ‖u‖²/d, the shares of all d directions sum to d; a direction nothing moves along scores
    0, isotropic motion scores 1 everywhere.
    """
    d = U.shape[1]
    along = np.zeros(d - 1)
    total = 0.0
    for fold in range(n_folds):
        train, test = folds != fold, folds == fold
        model = make_model(d - 1).fit(X[train], U[train])
        rows = model.predict_constraint(X[test])
        q = np.linalg.qr(np.transpose(rows, (0, 2, 1)))[0]  # (n, d, d-1), Gram–Schmidt order
        along += np.sum(np.einsum("nds,nd->ns", q, U[test]) ** 2, axis=0)
        total += float(np.sum(U[test] ** 2))
    return along / (total / d) if total > 0 else np.zeros(d - 1)


def fit_surface(
    X: ArrayLike,
    U: ArrayLike,
    noise: float | None = None,
    *,
    kind: str = "state_independent",
    n_constraints: int | None = None,
    rule: str = "heldout",
    share: float = HELDOUT_SHARE,
    groups: ArrayLike | None = None,
    n_folds: int = 3,
    noise_factor: float = 10.0,
    n_basis: int = 16,
    method: str = "iterative",
    random_state=0,
) -> SurfaceFit:
    """Learn a constraint from b = 0 data: the observed U is all null space.

    With no task part the rank cannot use the task term of eq. (9)
    ``learn-n-with-tasks``; a constraint is a direction the motion does not take. Two rules
    for S:

    * ``rule="heldout"`` (default): a constraint must hold on motion it was not fitted to.
      The samples are split into ``n_folds`` folds (whole trajectories, by ``groups``, when
      there are at least ``n_folds`` of them; else consecutive blocks); on each, d − 1
      vectors fitted to the rest are scored by the held-out energy along each (see
      :func:`heldout_shares`), in units of an average direction's. Vectors are kept while
      that share is at most ``share`` (default 0.5). A true normal carries only noise and
      the finger's wobble off the surface; a spurious one, which a state-dependent model can
      fit to strokes that pass each place in one direction only, picks up the motion of the
      strokes it did not see. For ``kind="state_dependent"`` the share is the lower of the
      state-dependent and the constant model's (a constant constraint is a state-dependent
      one with constant weights; on noisy flat recordings the flexible fit holds less well
      on held-out motion than the constant one). The rule is scale-free: no noise level is
      needed. When a
      share that decided S (the last kept, the first rejected) lies within a factor 1.5 of
      the threshold an :class:`IdentifiabilityWarning` says that S rests on a thin margin.
    * ``rule="noise"``: Algorithm 1 with a tolerance tied to the noise: noise of standard
      deviation σ per coordinate puts energy about N σ² along every direction, so a vector
      is kept while it raises eq. (7) ``learn-n-uns`` by at most ``noise_factor`` × N σ²,
      i.e. ``tol = noise_factor · N σ² / Σ‖u‖²``. σ is typically the rms of raw
      differences Δp/Δt minus the smoothed velocity (``recording.report.difference_noise``),
      an upper estimate of the white noise left in the smoothed U; motion slower than a few
      σ is then taken for constraint (on simulated free strokes this rule finds S = 3).

    Give ``n_constraints`` to fix S instead.

    Parameters
    ----------
    X : array-like of shape (n, n_state)
        States (positions).
    U : array-like of shape (n, d)
        Velocities.
    noise : float, optional
        σ, the noise level per coordinate of U; needed by ``rule="noise"``.
    kind : {"state_independent", "state_dependent"}, default="state_independent"
    n_constraints : int, optional
    rule : {"heldout", "noise"}, default="heldout"
    share : float, default=0.5
        ``rule="heldout"``'s threshold, in (0, 1].
    groups : array-like of shape (n,), optional
        Trajectory id of each sample (``recording.trajectory``), for the folds.
    n_folds : int, default=3
    noise_factor : float, default=10.0
        ``rule="noise"``'s factor.
    n_basis : int, default=16
        For ``kind="state_dependent"``.
    method : {"iterative", "closed_form"}, default="iterative"
        :class:`~cclearn.ConstraintModel` (Algorithm 1) or
        :class:`~cclearn.ClosedFormConstraint` (Armesto et al., whose stationary case is
        exactly this b = 0 setting).
    random_state : default=0

    Returns
    -------
    SurfaceFit
    """
    X = check_matrix(X, "X", min_rows=2)
    U = check_matrix(U, "U", min_rows=2)
    if U.shape[0] != X.shape[0]:
        raise ValueError(f"X and U must have the same rows; got {X.shape[0]} and {U.shape[0]}.")
    check_choice(kind, "kind", ("state_independent", "state_dependent"))
    check_choice(method, "method", ("iterative", "closed_form"))
    check_choice(rule, "rule", ("heldout", "noise"))
    if method == "closed_form":
        from .._closed_form import ClosedFormConstraint as estimator
    else:
        estimator = ConstraintModel

    def make_model(**options):
        return estimator(kind, n_basis, random_state=random_state, **options)

    energy = float(np.sum(U**2))
    direction_energies = np.linalg.eigvalsh(U.T @ U)
    nan = float("nan")
    if n_constraints is not None:
        model = make_model(n_constraints=n_constraints).fit(X, U)
        return SurfaceFit(
            model, model.n_constraints_, f"S = {n_constraints} given", nan, nan,
            direction_energies,
        )  # fmt: skip
    if rule == "heldout":
        share = check_nonnegative_float(share, "share")
        if not 0 < share <= 1:
            raise ValueError(f"share must be in (0, 1]; got {share!r}.")
        n_folds = check_positive_int(n_folds, "n_folds")
        if n_folds < 2 or X.shape[0] < 2 * n_folds:
            raise ValueError(
                f"n_folds must be at least 2 and leave 2 samples per fold of {X.shape[0]}; "
                f"got {n_folds}."
            )
        if groups is not None:
            groups = np.asarray(groups).reshape(-1)
            if groups.shape[0] != X.shape[0]:
                raise ValueError(
                    f"groups must have one id per sample ({X.shape[0]}); got {groups.shape[0]}."
                )
        folds, how = _folds(groups, X.shape[0], n_folds)
        shares = heldout_shares(X, U, lambda S: make_model(n_constraints=S), folds, n_folds)
        if kind == "state_dependent":
            # a constant constraint is a state-dependent one with constant weights: where
            # the constant model holds on held-out motion the constraint is there, even
            # when the flexible fit, chasing noise, holds less well there
            constant = heldout_shares(
                X,
                U,
                lambda S: estimator(
                    "state_independent", n_basis, n_constraints=S, random_state=random_state
                ),
                folds,
                n_folds,
            )
            shares = np.minimum(shares, constant)
            how += "; the lower of the state-dependent and the constant model's"
        S = int(np.argmax(shares > share)) if np.any(shares > share) else shares.size
        # the shares that decided S: the last one kept and the first one rejected
        decisive = shares[max(S - 1, 0) : S + 1]
        uncertain = bool(np.any((decisive > share / 1.5) & (decisive < share * 1.5)))
        listed = ", ".join(f"{r:.3g}" for r in shares)
        text = (
            f"keep a constraint while its held-out share of the motion is at most {share:g} "
            f"of an average direction's (shares {listed}; {how})"
        )
        if uncertain:
            message = (
                f"the number of constraints S = {S} rests on a thin margin: held-out shares "
                f"{listed} against the threshold {share:g} (within a factor 1.5). Check the "
                "fit (e.g. validate_surface) or give n_constraints."
            )
            warnings.warn(IdentifiabilityWarning(message, "thin margin"), stacklevel=2)
        model = make_model(n_constraints=S).fit(X, U)
        return SurfaceFit(
            model, S, text, nan, nan, direction_energies, shares, share, uncertain
        )  # fmt: skip
    if noise is None:
        raise ValueError(
            'rule="noise" needs noise (σ per coordinate of U, e.g. '
            "recording.report.difference_noise); or give n_constraints."
        )
    sigma = check_nonnegative_float(noise, "noise")
    factor = check_nonnegative_float(noise_factor, "noise_factor")
    noise_energy = U.shape[0] * sigma**2
    tol = factor * noise_energy / energy if energy > 0 else 0.0
    model = make_model(tol=tol).fit(X, U)
    text = (
        f"keep a constraint while it raises sum (a.u)^2 by at most {factor:g} x N sigma^2 = "
        f"{factor * noise_energy:.4g} (sigma = {sigma:.3g}, the raw-difference noise; "
        f"tol = {tol:.3g})"
    )
    return SurfaceFit(model, model.n_constraints_, text, tol, noise_energy, direction_energies)


@dataclass(frozen=True)
class SurfaceValidation:
    """Result of :func:`validate_surface`.

    Attributes
    ----------
    fit : SurfaceFit
        Fitted on all moving samples.
    normal, centre : ndarray of shape (d,)
        The plane fitted to the cleaned positions.
    plane_rms : float
        Rms distance of the positions from it.
    angle : float
        Degrees between the plane normal and the learnt constraint (median over samples
        for a state-dependent model).
    quadric : QuadricSurface
        The quadric height field fitted to the cleaned positions (see
        :func:`~cclearn.recordings.fit_quadric`): the smooth surface a curved recording is
        checked against.
    quadric_angle : float
        Median over the moving samples of the degrees between the quadric's normal there
        and the learnt constraint.
    heldout_fit : SurfaceFit
        Fitted on the first ``train_fraction`` of the samples.
    heldout_npoe : float
        Σ‖Ñu − u‖² / (N σ²_u) on the rest (σ²_u the total variance of those U). With
        b = 0 this is the share of the test motion along the learnt constraint; S = 0
        scores 0, so read it against ``heldout_floor``.
    heldout_floor : float
        The same for the best constant constraint of the same S fitted to the test part
        itself (its S least-energy directions): no constant model of that S does better.
    n_train, n_test : int
    """

    fit: SurfaceFit
    normal: NDArray[np.float64]
    centre: NDArray[np.float64]
    plane_rms: float
    angle: float
    quadric: QuadricSurface
    quadric_angle: float
    heldout_fit: SurfaceFit
    heldout_npoe: float
    heldout_floor: float
    n_train: int
    n_test: int


def _median_angle(model: ConstraintModel, X: NDArray, normals: NDArray) -> float:
    """Median over samples of the degrees between the span of the learnt constraint rows
    at X and normals of shape (n, d) (:func:`~cclearn.recordings.constraint_angle`,
    vectorised); NaN if S = 0."""
    if model.kind == "state_dependent":
        rows = model.predict_constraint(X)
    else:
        first = model.predict_constraint(X[:1])[0]
        rows = np.broadcast_to(first, (X.shape[0],) + first.shape)
    if rows.shape[1] == 0:
        return float("nan")
    basis = np.linalg.qr(np.swapaxes(rows, 1, 2))[0]  # (n, d, S): orthonormal span
    unit = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    along = np.einsum("nds,nd->ns", basis, unit)
    outside = unit - np.einsum("nds,ns->nd", basis, along)
    angles = np.arctan2(np.linalg.norm(outside, axis=1), np.linalg.norm(along, axis=1))
    return float(np.degrees(np.median(angles)))


def validate_surface(
    recording: Recording, *, train_fraction: float = 0.7, **fit_options
) -> SurfaceValidation:
    """Fit the constraint of a recording and check it without ground truth.

    (a) The angle between the learnt constraint and the normal of the plane fitted by
    total least squares to the cleaned positions (stationary samples included), and the
    median angle to the normals of a quadric fitted to them (:func:`fit_quadric`): on a
    curved surface a state-dependent model should follow the quadric, not the plane. (b) A
    held-out NPOE: fit on the first ``train_fraction`` of the moving samples (in time
    order, so the test part is later motion, not interleaved neighbours), and on the rest
    report Σ‖Ñu − u‖² / (N σ²_u), which is :func:`cclearn.metrics.npoe` with U_ns = U and
    U_ts = 0 (with b = 0 the whole observation is null space).

    Parameters
    ----------
    recording : Recording
    train_fraction : float, default=0.7
    **fit_options
        Passed to :func:`fit_surface` (``kind``, ``n_constraints``, ``noise_factor``, …).

    Returns
    -------
    SurfaceValidation
    """
    from ..metrics import npoe, total_variance

    if not isinstance(recording, Recording):
        raise ValueError(f"recording must be a Recording; got {type(recording).__name__}.")
    fraction = check_nonnegative_float(train_fraction, "train_fraction")
    n = recording.X.shape[0]
    n_train = int(round(fraction * n))
    if not 0 < fraction < 1 or n_train < 2 or n - n_train < 2:
        raise ValueError(
            f"train_fraction must leave at least 2 samples on each side of {n}; got "
            f"{train_fraction!r}."
        )
    sigma = recording.report.difference_noise
    groups = recording.trajectory
    full = fit_surface(recording.X, recording.U, sigma, groups=groups, **fit_options)
    normal, centre, rms = plane_normal(recording.positions)
    angle = _median_angle(full.model, recording.X, np.broadcast_to(normal, recording.X.shape))
    quadric = fit_quadric(recording.positions)
    quadric_angle = _median_angle(full.model, recording.X, quadric.normals(recording.X))
    # samples are in file order, each trajectory in time order: the first part is earlier
    train, test = np.arange(n_train), np.arange(n_train, n)
    heldout = fit_surface(
        recording.X[train], recording.U[train], sigma, groups=groups[train], **fit_options
    )
    U_test = recording.U[test]
    projection = heldout.model.predict_projection(recording.X[test])
    error = npoe(projection, U_test, np.zeros_like(U_test), U_test)
    S = heldout.n_constraints
    lowest = np.linalg.eigvalsh(U_test.T @ U_test)[:S].sum()
    floor = float(lowest / (U_test.shape[0] * total_variance(U_test)))
    return SurfaceValidation(
        fit=full, normal=normal, centre=centre, plane_rms=rms, angle=angle,
        quadric=quadric, quadric_angle=quadric_angle,
        heldout_fit=heldout, heldout_npoe=error, heldout_floor=floor,
        n_train=int(train.size), n_test=int(test.size),
    )  # fmt: skip
