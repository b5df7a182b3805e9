"""Whether the constraint rows of a whole fit stand out of the noise.

Notation (paper → code)
-----------------------
u_n                 ``U[n]``                           actions
Ã(x_n)              ``rows[n]``                        learnt constraint rows, S × Q
Ñ_k(x_n)            -                                  projection onto the complement of
                                                       rows 1 … k (Ñ_S = Ñ, Ñ_0 = I)
β(x)                ``smooth`` (orthonormal columns)   step 1's smooth functions of x
E(v)                ``non_smooth_energy``              Σ‖v − Π_β v‖², the motion of v that
                                                       is not a smooth function of x
ũ_ts^⊥              ``variation``                      Algorithm 1's task variation: ũ_ts
                                                       less its smooth part
S, Q                ``n_constraints``, ``n_action``

Both rules for S (eq. (9) in Algorithm 1, and the refinement's with ``refine="rank"``)
keep a row for the motion it takes out that is not a smooth function of the state: the
task motion, which differs between demonstrations through the same states. Noise differs
too, and in every direction alike, so on noisy data both rules can take noise for task
motion and return rows too many without a word (``benchmarks/noise_contrast.py``).

The check compares two rates of non-smooth motion: what row k takes out once the rows
before it have, E(Ñ_{k−1} u) − E(Ñ_k u), and what is left per free direction,
E(Ñ u) / (Q − S). Their ratio is row k's *noise contrast* ρ_k (:func:`row_contrasts`).
With noise of variance σ² in every direction and task motion of variance τ² along the
row, ρ_k ≈ (τ² + σ²) / σ² = 1 + τ²/σ²: a row of pure noise has ρ_k ≈ 1 (a little more, as
the fit turns it towards the largest noise), and ρ_k < :data:`NOISE_CONTRAST` = 2 means
task motion weaker than the noise. Motion that the smooth functions miss passes for
noise in E, so a row below the threshold is weighed again on :data:`RICHER_BASIS` times
as many functions, which explain such motion and cannot explain noise
(:func:`within_noise`).

``ProjectionLearner`` weighs the rows this way where ``refine="rank"`` chose S: that rule
keeps a row only for its non-smooth motion, which must then stand out of the noise. A row
below the threshold on both bases raises an :class:`~cclearn.IdentifiabilityWarning`
(reason ``"rows within the noise"``). The row that rule rejected is weighed too, from the
rule's own E: a rejected row within the noise is no sign that S is too low.

Algorithm 1 (``ConstraintModel``, where it chose S under the task-variation rule) keeps a
row for the task variation v = ũ_ts^⊥ it carries (eq. (9) on v, see
:mod:`cclearn._constraints`), and its rows are weighed on that: row k's *task contrast*
is Σ_n (f_k · v_n)², the variation along the k-th direction of the rows' span, over
Σ_n ‖Ñ v_n‖² / (Q − S), that left per free direction (:func:`task_contrasts`). Noise
varies in every direction alike, so rows of noise score about 1. Each row is weighed,
and a fit warns when its *weakest* row is below :data:`NOISE_CONTRAST`. This rule never
keeps a row that carries no task variation (b = 0 along a row does not lower eq. (9) on
v), so a weak row is one the noise may have set. (Kind ``"selection"`` keeps its own
rule, which also keeps rows along which nothing moves, as the table's normal in the
wiping experiment; it is not weighed.) Below the threshold, S may be too high (noisy
free motion: S = 1 to 4 where S = 0; a row of noise beside true rows on noisy planes),
or the rows are far from the constraint, which leaves its task motion in the free
directions (the toy with 6 or 8 basis functions, S right: NPPE medians 1.7 and 0.43;
``benchmarks/noise_contrast.py``). Rows too many beside true ones on noise-free data
carry task variation of their own (the shrunken ũ_ns of the limitations guide) and
pass. :class:`~cclearn.ClosedFormConstraint` weighs its rows the same way.

Where step 2 measured how the task variation spreads over local directions
(``task_span_``, :func:`cclearn._step2.task_span_spectrum`: the runs of
``objective="auto"`` that need it), the S returned is also held against it
(:func:`warn_if_rows_beyond_task_span`): where even the weakest direction carries
:data:`NOISY_SPAN_SHARE` of the variation, so that something moves along every direction
alike, a row beyond the directions that carry ``TASK_SPAN_CONTRAST`` times the weakest's
share is one the noise may have set. Where none stands out, the check is silent: rows
that turn with x spread the smoothed moments over every direction too (a sphere in R^3,
noise-free). On the noisy planes of ``benchmarks/noise_contrast.py --groups grid --seeds
2`` the S-th strongest direction of every fit with S right carried at least 5.7 times
the weakest's share, of every fit with S too high at most 4.5 times (all but one below
4; that one its task contrast flags), and of the nine wrong fits that the task contrasts
passed at most 1.84 times; no noise-free fit or fit at σ = 0.01 keeps more rows than its
standing directions (``benchmarks/task_span_grid.py``).

``ProjectionLearner``, where it refines (the default) and chose S, goes one step further
(:func:`task_span_cap`): where S is above the standing directions under such noise, it
keeps the first rows only, as many as stand out, and warns that it did
(:func:`warn_of_task_span_cap`, same reason). On the noisy planes of the grid with seeds
0 to 3 that took S right from 47 to 118 of 128 fits, 58 of 64 on seeds 2 and 3, which
took no part in setting the check (``python benchmarks/noise_contrast.py --groups grid
--seeds 4``); 119 and 59 with :data:`NOISY_SPAN_SHARE`, lowered since for one fit of
seed 3. It costs rows along which the task never moves (b = 0), which noise hides
in the same way; the warning says so.

Without such noise (the weakest direction below :data:`NOISY_SPAN_SHARE`) the same cap
applies only where the actions move along the rows beyond the standing directions, by
:data:`QUIET_MOTION_SHARE` of their energy per row (:func:`motion_beyond`): motion that
is the same in every demonstration through the same states is null-space motion (or a
task part fixed by the state, which the data cannot tell from it), while along a row
with b = 0 nothing moves, and such a row is kept. Its warning gives the reason ``"task
part fixed by the state"``. On the grid's 256 plane fits it lowered one, the only
noise-free fit with S wrong (R^5, S = 2, 100 trajectories, seed 3: a row of step 1's
error carrying 0.16 % of the task variation, along which the actions carry 21 % of
their energy; S = 3 to 2).

Every fit that chose S is checked for S = Q: a fit that took every direction for a
constraint leaves no null space (Ñ = 0), and when step 1 found null-space motion carrying
at least :data:`NULL_SPACE_SHARE` of the action energy it contradicts it (reason ``"no
null space left"``). Apart from ``ProjectionLearner``'s cap above, the choice of S is not
changed: the warnings say S may be too high, and why.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable

import numpy as np
from numpy.typing import NDArray

from ._linalg import null_space_projection
from ._refine import non_smooth_energy, rbf_smooth_functions, refinement_smooth_functions
from ._step2 import (
    TASK_PART_FIXED,
    TASK_SPAN_CONTRAST,
    IdentifiabilityWarning,
    task_span_rank,
)
from ._threads import single_threaded_blas

__all__ = [
    "NOISE_CONTRAST",
    "NOISY_SPAN_SHARE",
    "NULL_SPACE_SHARE",
    "QUIET_MOTION_SHARE",
    "RICHER_BASIS",
    "ROWS_WITHIN_NOISE",
    "motion_beyond",
    "noise_contrast",
    "rejected_row_contrast",
    "row_contrasts",
    "smooth_bases",
    "task_contrasts",
    "task_span_cap",
    "warn_if_rows_beyond_task_span",
    "warn_of_task_span_cap",
    "warn_if_task_variation_within_noise",
    "warn_if_no_null_space",
    "warn_if_rows_within_noise",
    "within_noise",
]

#: ρ below which the rows are said to be within the noise: task motion along a row
#: weaker than the noise per direction (ρ ≈ 1 + τ²/σ², see the module notes).
NOISE_CONTRAST = 2.0

#: With S = Q, the share of Σ‖u‖² in step 1's ũ_ns from which Ñ = 0 contradicts it.
NULL_SPACE_SHARE = 0.01

#: :func:`task_span_cap`: the share of the task variation that the weakest local
#: direction must carry for the noise to be taken to move along every direction. On the
#: 256 plane fits of ``benchmarks/noise_contrast.py --groups grid --seeds 4`` the weakest
#: carried at most 0.00026 noise-free, from 0.0025 at σ = 0.05 of RMS(u), and up to
#: 0.0029 at σ = 0.01; the share sits 7.7 times above the noise-free fits (a row with
#: b = 0 is kept there) and below every fit at σ = 0.05. Anywhere from 0.0005 to 0.004 it
#: lowers the same one fit of those 256 (R^5, S = 3, σ = 0.05, weakest 0.0045: S = 4 to
#: 3, right) and changes no other (``benchmarks/task_span_grid.py`` prints the shares).
#: Where one direction is free (the arm of Table 2, noise-free) it holds step 1's error,
#: up to 0.0031 over 9 fits (``benchmarks/cap_cases.py``, which also prints both fits
#: named here), above this share; S stays there because both rows stand out
#: (:data:`TASK_SPAN_CONTRAST`).
NOISY_SPAN_SHARE = 0.002

#: :func:`task_span_cap` below :data:`NOISY_SPAN_SHARE`: the least share of Σ‖u‖², per
#: row, along the rows beyond the standing directions (outside the span of those kept)
#: for them to be dropped. Along a constraint row with b = 0 the actions never move
#: (noise-free: 0; at σ = 0.01 of RMS(u), noise of 1e-4 per direction), along a row of
#: step 1's error they carry null-space motion: 0.21 on the one plane of the grid's 256
#: fits where such a row passed (R^5, S = 2, 100 trajectories, noise-free, seed 3).
QUIET_MOTION_SHARE = 0.01

#: Rows below :data:`NOISE_CONTRAST` on the fit's smooth functions are weighed again on
#: this many times as many RBFs (at most a quarter of the rows): smooth motion those
#: functions miss passes for noise in E, and a richer basis explains it, as it cannot
#: explain noise.
RICHER_BASIS = 4


def row_contrasts(
    rows: NDArray[np.float64], U: NDArray[np.float64], smooth: NDArray[np.float64]
) -> NDArray[np.float64]:
    """ρ_k of each constraint row on the training data (the module notes).

    Rows are taken in their order: ρ_k is E(Ñ_{k−1} u) − E(Ñ_k u), the non-smooth motion
    that row k takes out once rows 1 … k − 1 have, over E(Ñ_S u) / (Q − S), the non-smooth
    motion left per free direction (Ñ_k the projection onto the complement of rows
    1 … k at each sample).

    Parameters
    ----------
    rows : ndarray of shape (n_samples, S, Q)
        The constraint rows Ã(x_n) (any basis of their span).
    U : ndarray of shape (n_samples, Q)
    smooth : ndarray of shape (n_samples, k)
        Orthonormal smooth functions of the states (step 1's).

    Returns
    -------
    ndarray of shape (S,)
        Empty for S = 0 or S = Q (nothing to compare with); inf where Ñ_S u is smooth.
    """
    n_rows, n_action = rows.shape[1:]
    if not 0 < n_rows < n_action:
        return np.zeros(0)
    frame, _ = np.linalg.qr(np.swapaxes(rows, 1, 2))  # (n, Q, S): spans rows 1 … k
    along = np.einsum("nqs,nq->ns", frame, U)
    left = np.array(U, dtype=np.float64)
    energies = [non_smooth_energy(smooth, left)]
    for k in range(n_rows):  # rows, not samples: S ≤ Q − 1 passes
        left -= frame[:, :, k] * along[:, k : k + 1]
        energies.append(non_smooth_energy(smooth, left))
    falls = -np.diff(energies)
    per_free = energies[-1] / (n_action - n_rows)
    if per_free <= 0:
        return np.full(n_rows, np.inf)
    return falls / per_free


#: The reason (``IdentifiabilityWarning.reason``) of both row checks.
ROWS_WITHIN_NOISE = "rows within the noise"

#: Why rows of noise pass for constraints, in the warnings' words.
_NOISE_PASSES = (
    "Noise varies between demonstrations in every direction alike, as task motion does "
    "along constraint rows only, so rows of noise look like constraints to the rule for S."
)


def _warn(message: str, reason: str, stacklevel: int) -> str:
    """Raise the :class:`~cclearn.IdentifiabilityWarning` of a ``warn_if_*`` function
    (``stacklevel`` as that function's) and return its reason."""
    warnings.warn(IdentifiabilityWarning(message, reason), stacklevel=stacklevel + 2)
    return reason


def task_contrasts(
    rows: NDArray[np.float64], variation: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Each row's task contrast on Algorithm 1's task variation (the module notes).

    Parameters
    ----------
    rows : ndarray of shape (n_samples, S, Q)
        The constraint rows Ã(x_n), in their order (any basis of each leading span).
    variation : ndarray of shape (n_samples, Q)
        v = ũ_ts^⊥, the task motion that varies between demonstrations through the same
        states (:func:`~cclearn._step2.varying_task_part`).

    Returns
    -------
    ndarray of shape (S,)
        Σ_n (f_k · v_n)² over Σ_n ‖Ñ v_n‖² / (Q − S), f_k the k-th direction of the rows'
        span after the rows before it; empty for S = 0 or S = Q, inf where Ñ v = 0.
    """
    n_rows, n_action = rows.shape[1:]
    if not 0 < n_rows < n_action:
        return np.zeros(0)
    frame, _ = np.linalg.qr(np.swapaxes(rows, 1, 2))  # (n, Q, S)
    along = np.sum(np.einsum("nqs,nq->ns", frame, variation) ** 2, axis=0)
    left = max(float(np.sum(variation**2)) - float(np.sum(along)), 0.0)
    per_free = left / (n_action - n_rows)
    if per_free <= 0:
        return np.full(n_rows, np.inf)
    return along / per_free


def warn_if_task_variation_within_noise(
    contrasts: NDArray[np.float64], stacklevel: int = 2
) -> str | None:
    """Warn (:class:`~cclearn.IdentifiabilityWarning`) when a row that Algorithm 1 kept
    carries less than :data:`NOISE_CONTRAST` times the task variation left per free
    direction (the weakest row; the module notes).

    Parameters
    ----------
    contrasts : ndarray of shape (S,)
        The kept rows' :func:`task_contrasts`, in their order (empty: nothing to weigh).
    stacklevel : int, default=2
        Of the warning, as for :func:`warnings.warn` from the caller.

    Returns
    -------
    str or None
        ``"rows within the noise"`` when the warning was raised, else None.
    """
    if not contrasts.size or not np.min(contrasts) < NOISE_CONTRAST:
        return None
    weak = np.flatnonzero(contrasts < NOISE_CONTRAST)
    if weak.size == contrasts.size:
        which = (
            f"no constraint row carries more than {np.max(contrasts):.2g} times the task variation"
        )
    else:
        listed = ", ".join(str(k + 1) for k in weak)
        several = weak.size > 1
        which = (
            f"constraint row{'s' if several else ''} {listed} (in the order kept, each "
            f"after those before it) {'carry as little as' if several else 'carries only'} "
            f"{np.min(contrasts):.2g} times the task variation"
        )
    message = (
        f"S = {contrasts.size} may be too high, or the rows far from the constraint (rows "
        f"within the noise): {which} left per free direction of Ñ(x) (the motion of ũ_ts "
        "that differs between demonstrations through the same states; each row must show "
        f"{NOISE_CONTRAST:g} times). {_NOISE_PASSES} Rows far from the constraint leave its "
        "task motion in the free directions too. Check the noise level of the data, try "
        "more basis functions for step 1, or give n_constraints."
    )
    return _warn(message, ROWS_WITHIN_NOISE, stacklevel)


def task_span_cap(
    n_constraints: int,
    spectrum: NDArray[np.float64] | None,
    motion: Callable[[int], float] | None = None,
) -> int | None:
    """The number of local directions that stand out of the task variation, where
    ``n_constraints`` rows are more than they and that variation moves along every
    direction, or (given ``motion``) where the actions move along the rows beyond them;
    else None (the module notes).

    Parameters
    ----------
    n_constraints : int
        S as a fit found it.
    spectrum : ndarray of shape (n_action,) or None
        Step 2's ``task_span_`` (:func:`cclearn._step2.task_span_spectrum`); None: no
        measure, so None.
    motion : callable or None, default=None
        ``motion(k)``: the share of Σ‖u‖² per row along the rows beyond the first ``k``
        (:func:`motion_beyond`). Where the weakest direction carries less than
        :data:`NOISY_SPAN_SHARE`, those rows are dropped only where it is at least
        :data:`QUIET_MOTION_SHARE`: they carry motion that does not vary between
        demonstrations, not a row with b = 0, along which nothing moves. None: no cap
        there.

    Returns
    -------
    int or None
        ``task_span_rank(spectrum)``, from 1 to ``n_constraints`` − 1, or None.
    """
    if spectrum is None or spectrum.size < 2:
        return None
    standing = task_span_rank(spectrum)
    if n_constraints <= standing or standing == 0:
        # none standing out says nothing: noise alone (the task contrasts weigh that), or
        # rows that turn with x, whose smoothed moments spread over every direction (a
        # sphere in R^3 with S = 1, noise-free: the weakest carries 0.14–0.2)
        return None
    if spectrum[0] >= NOISY_SPAN_SHARE:
        return standing  # noise moves along every direction: rows beyond are noise
    if motion is not None and motion(standing) >= QUIET_MOTION_SHARE:
        return standing  # no noise: the rows beyond carry motion the task does not vary
    return None


def motion_beyond(rows: NDArray[np.float64], U: NDArray[np.float64], kept: int) -> float:
    """The share of Σ‖u‖², per row, along rows ``kept`` + 1 to S outside the span of the
    first ``kept`` (per sample, summed).

    Parameters
    ----------
    rows : ndarray of shape (n_samples, S, n_action)
        Ã(x_n) (``predict_constraint``).
    U : ndarray of shape (n_samples, n_action)
    kept : int
        From 0 to S − 1.

    Returns
    -------
    float
    """
    n_rows = rows.shape[1]
    if not 0 <= kept < n_rows:
        raise ValueError(f"kept must be from 0 to {n_rows - 1}; got {kept!r}.")
    # N_k − N_S (eq. (3) of the first k rows and of all) projects onto the rows beyond,
    # outside the first k, and ‖(N_k − N_S) u‖² = ‖N_k u‖² − ‖N_S u‖² as N_S N_k = N_S
    with single_threaded_blas():
        free_first = np.einsum("nqr,nr->nq", null_space_projection(rows[:, :kept, :]), U)
        free_all = np.einsum("nqr,nr->nq", null_space_projection(rows), U)
    total = max(float(np.sum(U**2)), 1e-300)
    beyond = max(float(np.sum(free_first**2)) - float(np.sum(free_all**2)), 0.0)
    return beyond / total / (n_rows - kept)


def warn_if_rows_beyond_task_span(
    n_constraints: int, spectrum: NDArray[np.float64] | None, stacklevel: int = 2
) -> str | None:
    """Warn (:class:`~cclearn.IdentifiabilityWarning`) when a fit keeps more rows than the
    local directions that stand out of the task variation, where that variation moves
    along every direction (the module notes).

    Parameters
    ----------
    n_constraints : int
        S as the fit returns it.
    spectrum : ndarray of shape (n_action,) or None
        Step 2's ``task_span_`` (:func:`cclearn._step2.task_span_spectrum`); None: no
        check.
    stacklevel : int, default=2
        As in :func:`warn_if_task_variation_within_noise`, and so is what it returns.
    """
    standing = task_span_cap(n_constraints, spectrum)
    if standing is None:
        return None
    message = (
        f"S = {n_constraints} may be too high (rows within the noise): the task variation "
        f"moves along every local direction (the weakest carries {spectrum[0]:.2g} of it), "
        f"and only {standing} of them carry {TASK_SPAN_CONTRAST:g} times the weakest's "
        f"share, fewer than the rows kept. {_NOISE_PASSES} Check the noise level of the "
        "data, record more demonstrations, or give n_constraints."
    )
    return _warn(message, ROWS_WITHIN_NOISE, stacklevel)


def warn_of_task_span_cap(
    found: int,
    kept: int,
    spectrum: NDArray[np.float64],
    stacklevel: int = 2,
    motion: float | None = None,
) -> str:
    """Warn (:class:`~cclearn.IdentifiabilityWarning`) that a fit kept ``kept`` of the
    ``found`` rows, those of the local directions that stand out of the task variation
    (:func:`task_span_cap`); returns the reason, ``"rows within the noise"``, or
    ``"task part fixed by the state"`` where the weakest direction carries less than
    :data:`NOISY_SPAN_SHARE`.

    Parameters
    ----------
    found, kept : int
        S before and after the cap.
    spectrum : ndarray of shape (n_action,)
        Step 2's ``task_span_``.
    stacklevel : int, default=2
        As in :func:`warn_if_task_variation_within_noise`.
    motion : float or None, default=None
        :func:`motion_beyond` of the rows dropped, named in the message without noise.
    """
    if spectrum[0] < NOISY_SPAN_SHARE:
        moved = "" if motion is None else f" ({motion:.2g} of their energy per row)"
        message = (
            f"S = {kept}, lowered from the {found} rows found (task part fixed by the "
            f"state): the task variation stands out along {kept} local directions only, "
            f"and the actions move along the rows beyond them{moved} in the same way in "
            "every demonstration through the same states. That is null-space motion, or a "
            "task part b(x) that is the same function of the state in every "
            "demonstration, which eq. (5) learn-uns cannot tell apart; the rows the task "
            f"variation shows are kept. If the other {found - kept} are constraints, give "
            "n_constraints, or record demonstrations whose targets differ along them."
        )
        return _warn(message, TASK_PART_FIXED, stacklevel)
    message = (
        f"S = {kept}, lowered from the {found} rows found (rows within the noise): the task "
        f"variation moves along every local direction (the weakest carries "
        f"{spectrum[0]:.2g} of it), and only {kept} of them carry {TASK_SPAN_CONTRAST:g} "
        f"times the weakest's share; the rows beyond them were taken for noise. "
        f"{_NOISE_PASSES} With noise this large S can still be off by a row, and a "
        "constraint row along which the task never moves (b = 0 in every demonstration) "
        "looks like noise too: check the noise level of the data, record more "
        "demonstrations, or give n_constraints."
    )
    return _warn(message, ROWS_WITHIN_NOISE, stacklevel)


def noise_contrast(
    rows: NDArray[np.float64],
    U: NDArray[np.float64],
    smooth: NDArray[np.float64],
    weakest: bool = True,
) -> float:
    """ρ of the module notes: the smallest of :func:`row_contrasts` (``weakest``) or their
    mean, the rows' span weighed as a whole; NaN for S = 0 or S = Q.

    Parameters
    ----------
    rows : ndarray of shape (n_samples, S, Q)
    U : ndarray of shape (n_samples, Q)
    smooth : ndarray of shape (n_samples, k)
    weakest : bool, default=True

    Returns
    -------
    float
    """
    contrasts = row_contrasts(rows, U, smooth)
    if not contrasts.size:
        return float("nan")
    return float(np.min(contrasts) if weakest else np.mean(contrasts))


def rejected_row_contrast(rank_costs, n_kept: int, n_action: int) -> float:
    """ρ of the row the refinement's rule for S rejected after keeping ``n_kept``, from
    the rule's own trace: (E(S) − E(S + 1)) / (E(S + 1) / (Q − S − 1)), S = ``n_kept``.

    Parameters
    ----------
    rank_costs : sequence of float
        E(0), E(1), … of the rows tried (a refinement's ``rank_costs``).
    n_kept, n_action : int
        S, and Q.

    Returns
    -------
    float
        NaN if no row was rejected; inf where the rejected row left no free direction or
        no non-smooth motion.
    """
    costs = np.asarray(rank_costs, dtype=float)
    if len(costs) <= n_kept + 1:
        return float("nan")
    left = costs[n_kept + 1]
    free = n_action - n_kept - 1
    if free <= 0 or left <= 0:
        return float("inf")
    return float((costs[n_kept] - left) / (left / free))


def smooth_bases(null_space, X, U, refine_basis, linear_features, random_state):
    """The rows a refinement uses, and an iterator over smooth functions on them for
    :func:`within_noise`: the refinement's own (``refine_basis`` RBFs, or step 1's;
    :func:`~cclearn._refine.refinement_smooth_functions`), then :data:`RICHER_BASIS`
    times as many RBFs (at most a quarter of the rows), built only if asked for.

    Returns
    -------
    X : ndarray of shape (m, n_state)
    U : ndarray of shape (m, n_action)
    bases : iterator of ndarray of shape (m, k)
    """
    X, U, smooth = refinement_smooth_functions(
        null_space, X, U, refine_basis, linear_features, random_state
    )

    def bases():
        yield smooth
        richer = min(RICHER_BASIS * smooth.shape[1], len(X) // 4)
        if richer > smooth.shape[1]:
            with single_threaded_blas():
                yield rbf_smooth_functions(X, richer, linear_features, random_state)

    return X, U, bases()


def within_noise(
    rows: NDArray[np.float64],
    U: NDArray[np.float64],
    smooth_bases: Iterable[NDArray[np.float64]],
) -> list[float] | None:
    """ρ of the weakest row (:func:`noise_contrast`) on each of ``smooth_bases`` in turn
    while it stays below :data:`NOISE_CONTRAST`: the list of them if it does on every
    basis, else None.

    The bases are taken lazily (an iterator may build the next, richer one only when the
    last did not settle it): motion that a small basis misses passes for noise, but
    unlike noise it is explained by a richer one.
    """
    contrasts = []
    for smooth in smooth_bases:
        contrast = noise_contrast(rows, U, smooth)
        if not contrast < NOISE_CONTRAST:  # NaN (S = 0 or Q) and inf pass
            return None
        contrasts.append(contrast)
    return contrasts


def warn_if_rows_within_noise(
    rows: NDArray[np.float64],
    U: NDArray[np.float64],
    smooth_bases: Iterable[NDArray[np.float64]],
    stacklevel: int = 2,
) -> str | None:
    """Warn (:class:`~cclearn.IdentifiabilityWarning`) when the weakest row of a fit is
    within the noise on every one of ``smooth_bases`` (:func:`within_noise`).

    Parameters
    ----------
    rows : ndarray of shape (n_samples, S, Q)
        The fit's constraint rows Ã(x_n) on its training states, in their order.
    U : ndarray of shape (n_samples, Q)
        The training actions.
    smooth_bases : iterable of ndarray of shape (n_samples, k)
        Orthonormal smooth functions of the training states, the fit's own first, then
        richer ones (:func:`smooth_bases`).
    stacklevel : int, default=2
        Of the warning, as for :func:`warnings.warn` from the caller.

    Returns
    -------
    str or None
        ``"rows within the noise"`` when the warning was raised, else None.
    """
    contrasts = within_noise(rows, U, smooth_bases)
    if contrasts is None:
        return None
    listed = " and ".join(f"{value:.2g}" for value in contrasts)
    message = (
        f"S = {rows.shape[1]} may be too high, and the rows are set by noise more than by "
        "task motion (rows within the noise): the weakest constraint row takes out only "
        f"{listed} times the motion "
        "that is not a smooth function of x left per free direction of Ñ(x) (on the fit's "
        "smooth functions, then on richer ones; rows must show "
        f"{NOISE_CONTRAST:g} times). {_NOISE_PASSES} Check the noise level of the data, "
        "record demonstrations whose task targets differ more, or give n_constraints."
    )
    return _warn(message, ROWS_WITHIN_NOISE, stacklevel)


def warn_if_no_null_space(
    n_constraints: int, n_action: int, null_space_share: float, stacklevel: int = 2
) -> str | None:
    """Warn (:class:`~cclearn.IdentifiabilityWarning`) when a fit took every direction
    for a constraint (S = Q, Ñ = 0) although step 1 found null-space motion.

    Parameters
    ----------
    n_constraints, n_action : int
        The fit's S, and Q.
    null_space_share : float
        Σ‖ũ_ns‖² / Σ‖u‖² of step 1's fit (before any refinement); from
        :data:`NULL_SPACE_SHARE` on, Ñ = 0 contradicts it.
    stacklevel : int, default=2
        Of the warning, as for :func:`warnings.warn` from the caller.

    Returns
    -------
    str or None
        ``"no null space left"`` when the warning was raised, else None.
    """
    if n_constraints < n_action or null_space_share < NULL_SPACE_SHARE:
        return None
    message = (
        f"S = {n_action} may be too high (no null space left): every direction was "
        "taken for a constraint, so Ñ(x) = 0 and the model explains all motion as task "
        f"motion, yet step 1 found null-space motion carrying {null_space_share:.0%} of "
        f"the action energy. {_NOISE_PASSES} Check the noise level of the data, or give "
        f"n_constraints (at most {n_action - 1} leaves a null space)."
    )
    return _warn(message, "no null space left", stacklevel)
