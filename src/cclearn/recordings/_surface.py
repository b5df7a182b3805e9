"""Learning the constraint of a recording, and checking it without ground truth.

A recording made under a constant constraint with no task part (b = 0, e.g. a fingertip
sliding on a table) gives u = N π: the whole observation lies in the null space, so the
constraint is fitted directly on the velocities U (no step 1). :func:`fit_surface` chooses
the number of constraints S from the noise level (see there), and :func:`validate_surface`
gives the two checks available without ground truth: the angle to the normal of a plane
fitted to the positions, and a held-out NPOE.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._constraints import ConstraintModel
from .._validation import check_choice, check_matrix, check_nonnegative_float
from ._geometry import constraint_angle, plane_normal
from ._loading import Recording

__all__ = ["SurfaceFit", "SurfaceValidation", "fit_surface", "validate_surface"]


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
        The ``tol`` given to the model (relative to Σ‖u‖²).
    noise_energy : float
        N σ²: the energy noise alone puts along one direction.
    direction_energies : ndarray of shape (d,)
        Energy Σ(vᵀu)² along the principal directions v of U, smallest first, and in units
        of ``noise_energy`` in ``direction_energies / noise_energy``.
    """

    model: ConstraintModel
    n_constraints: int
    rule: str
    tol: float
    noise_energy: float
    direction_energies: NDArray[np.float64]


def fit_surface(
    X: ArrayLike,
    U: ArrayLike,
    noise: float | None = None,
    *,
    kind: str = "state_independent",
    n_constraints: int | None = None,
    noise_factor: float = 10.0,
    n_basis: int = 16,
    method: str = "iterative",
    random_state=0,
) -> SurfaceFit:
    """Learn a constraint from b = 0 data: the observed U is all null space.

    The rule for S (Algorithm 1 with a tolerance tied to the noise): noise of standard
    deviation σ per coordinate puts energy about N σ² along every direction, so a true
    constraint direction still "costs" about that much under eq. (7) ``learn-n-uns`` while a
    false one costs the motion along it. A vector is kept while it raises the objective by
    at most ``noise_factor`` × N σ², i.e. ``tol = noise_factor · N σ² / Σ‖u‖²``.

    σ is by default the rms of raw differences Δp/Δt minus the smoothed velocity
    (``recording.report.difference_noise``): the noise the raw signal carries, an upper
    estimate of what is left in the smoothed U when the noise is white. Tracker noise is
    often coloured and partly passes the filter, and a hand never stays exactly on a
    surface, so the motion along the true normal is well above the white-noise level; the
    factor (default 10, about 3× σ in rms) leaves room for that while staying below the
    energy of directions the hand really moves along. ``direction_energies /
    noise_energy`` shows the margin. Give ``n_constraints`` to fix S instead.

    Parameters
    ----------
    X : array-like of shape (n, n_state)
        States (positions).
    U : array-like of shape (n, d)
        Velocities.
    noise : float, optional
        σ, the noise level per coordinate of U; needed unless ``n_constraints`` is given.
    kind : {"state_independent", "state_dependent"}, default="state_independent"
    n_constraints : int, optional
    noise_factor : float, default=10.0
    n_basis : int, default=16
        For ``kind="state_dependent"``.
    method : {"iterative", "closed_form"}, default="iterative"
        :class:`~cclearn.ConstraintModel` (Algorithm 1) or
        :class:`~cclearn.ClosedFormConstraint` (Armesto et al., whose stationary case is
        exactly this b = 0 setting); ``tol`` means the same for both.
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
    if method == "closed_form":
        from .._closed_form import ClosedFormConstraint as estimator
    else:
        estimator = ConstraintModel
    energy = float(np.sum(U**2))
    direction_energies = np.linalg.eigvalsh(U.T @ U)
    if n_constraints is not None:
        model = estimator(kind, n_basis, n_constraints=n_constraints, random_state=random_state)
        model.fit(X, U)
        return SurfaceFit(
            model, model.n_constraints_, f"S = {n_constraints} given", float("nan"),
            float("nan"), direction_energies,
        )  # fmt: skip
    if noise is None:
        raise ValueError(
            "noise (σ per coordinate of U, e.g. recording.report.difference_noise) is "
            "needed to choose S from the noise level; or give n_constraints."
        )
    sigma = check_nonnegative_float(noise, "noise")
    factor = check_nonnegative_float(noise_factor, "noise_factor")
    noise_energy = U.shape[0] * sigma**2
    tol = factor * noise_energy / energy if energy > 0 else 0.0
    model = estimator(kind, n_basis, tol=tol, random_state=random_state)
    model.fit(X, U)
    rule = (
        f"keep a constraint while it raises sum (a.u)^2 by at most {factor:g} x N sigma^2 = "
        f"{factor * noise_energy:.4g} (sigma = {sigma:.3g}, the raw-difference noise; "
        f"tol = {tol:.3g})"
    )
    return SurfaceFit(model, model.n_constraints_, rule, tol, noise_energy, direction_energies)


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
        Degrees between the plane normal and the learnt constraint (mean over samples
        for a state-dependent model).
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
    heldout_fit: SurfaceFit
    heldout_npoe: float
    heldout_floor: float
    n_train: int
    n_test: int


def _mean_angle(model: ConstraintModel, X: NDArray, normal: NDArray) -> float:
    rows = model.predict_constraint(X if model.kind == "state_dependent" else X[:1])
    return float(np.mean([constraint_angle(r, normal) for r in rows]))


def validate_surface(
    recording: Recording, *, train_fraction: float = 0.7, **fit_options
) -> SurfaceValidation:
    """Fit the constraint of a recording and check it without ground truth.

    (a) The angle between the learnt constraint and the normal of the plane fitted by
    total least squares to the cleaned positions (stationary samples included). (b) A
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
    full = fit_surface(recording.X, recording.U, sigma, **fit_options)
    normal, centre, rms = plane_normal(recording.positions)
    angle = _mean_angle(full.model, recording.X, normal)
    # samples are in file order, each trajectory in time order: the first part is earlier
    train, test = np.arange(n_train), np.arange(n_train, n)
    heldout = fit_surface(recording.X[train], recording.U[train], sigma, **fit_options)
    U_test = recording.U[test]
    projection = heldout.model.predict_projection(recording.X[test])
    error = npoe(projection, U_test, np.zeros_like(U_test), U_test)
    S = heldout.n_constraints
    lowest = np.linalg.eigvalsh(U_test.T @ U_test)[:S].sum()
    floor = float(lowest / (U_test.shape[0] * total_variance(U_test)))
    return SurfaceValidation(
        fit=full, normal=normal, centre=centre, plane_rms=rms, angle=angle,
        heldout_fit=heldout, heldout_npoe=error, heldout_floor=floor,
        n_train=int(train.size), n_test=int(test.size),
    )  # fmt: skip
