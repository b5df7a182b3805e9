"""Cleaning one recorded trajectory: time faults, gaps, sign flips and spikes.

Steps 3 to 5 of :func:`~cclearn.recordings.load_recording` (listed with their reasons in
:mod:`cclearn.recordings`), per trajectory: drop samples whose time repeats or goes back and
split at time gaps; negate back the stretches an electromagnetic tracker reports as −p (it
cannot tell its two hemispheres apart); drop isolated jumps (spikes) and split at jumps with
no return (steps). The jump test compares each increment with the median of its
``2 * 3`` neighbours, in robust scales of the residual lengths. Pieces too short to
differentiate are dropped.

Every sample touched is counted under its reason in the ``counts`` dict passed in (the
fields of :class:`~cclearn.recordings.CleaningReport`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["clean_trajectory"]

_NEIGHBOURS = 3  # increments on each side for the local median of the jump test
_MIN_SCALE = 0.01  # floor of the jump test's noise scale, as a share of a typical step


def clean_trajectory(
    t: NDArray[np.float64],
    P: NDArray[np.float64],
    tag: str,
    counts: dict[str, int],
    *,
    gap: float | None,
    repair_sign_flips: bool,
    jump_threshold: float,
    max_spike: int,
    min_samples: int,
) -> list[tuple[str, NDArray[np.float64], NDArray[np.float64]]]:
    """Steps 3 to 5 on one trajectory (options as in
    :func:`~cclearn.recordings.load_recording`).

    Parameters
    ----------
    t : ndarray of shape (n,)
        Times in seconds, in file order.
    P : ndarray of shape (n, d)
        Positions.
    tag : str
        Name of the trajectory, ``"file[:id]"``; a piece after a split gets ``":k"``.
    counts : dict of str to int
        Increased by the samples dropped or repaired and the splits, by reason.

    Returns
    -------
    list of (str, ndarray of shape (n_k,), ndarray of shape (n_k, d))
        The clean time-contiguous pieces: tag, times (strictly increasing), positions.
    """
    # timestamps must increase: drop repeats and samples going back
    if t.size > 1:
        latest = np.maximum.accumulate(t)[:-1]
        ok = np.concatenate([[True], t[1:] > latest])
        counts["duplicate_time"] += int(np.sum(t[1:] == latest))
        counts["time_reversal"] += int(np.sum(t[1:] < latest))
        t, P = t[ok], P[ok]
    starts = [0]
    if gap is not None and t.size > 2:
        steps = np.diff(t)
        starts += list(np.flatnonzero(steps > gap * np.median(steps)) + 1)
        counts["gaps"] += len(starts) - 1
    bounds = [*starts, t.size]
    pieces = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        pieces += _clean_piece(
            t[a:b], P[a:b], tag, counts, repair_sign_flips, jump_threshold, max_spike,
            min_samples,
        )  # fmt: skip
    return pieces


def _clean_piece(
    t, P, tag, counts, repair_sign_flips, threshold, max_spike, min_samples
) -> list[tuple[str, NDArray, NDArray]]:
    """Repair flips, drop spikes and split at steps one time-contiguous piece."""
    if t.size < min_samples:
        counts["too_short"] += t.size
        return []
    if repair_sign_flips:
        P, flipped = _repair_flips(P, threshold)
        counts["sign_flip"] += flipped
    drop, splits = _spikes(P, threshold, max_spike)
    counts["steps"] += len(splits)
    bounds = [0, *splits, t.size]
    out = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        keep = ~drop[a:b]
        counts["spike"] += int((~keep).sum())
        tp, Pp = t[a:b][keep], P[a:b][keep]
        if tp.size < min_samples:
            counts["too_short"] += tp.size
            continue
        suffix = f":{len(out) + 1}" if len(bounds) > 2 else ""
        out.append((tag + suffix, tp, Pp))
    return out


def _local_median(D: NDArray[np.float64], before_only: bool) -> NDArray[np.float64]:
    """Median of each row's neighbours (both sides, or the preceding ones)."""
    h = _NEIGHBOURS
    padded = np.pad(D, ((h, h), (0, 0)), mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * h + 1, axis=0)
    if before_only:
        windows = windows[..., :h]
    return np.median(windows, axis=-1)


def _jumps(P: NDArray[np.float64], threshold: float):
    """Jump test on increments: (is_jump (n−1,), preceding median increment, σ)."""
    D = np.diff(P, axis=0)
    residual = D - _local_median(D, before_only=False)
    size = np.linalg.norm(residual, axis=1)
    # robust scale per coordinate from the residual *lengths*: a median over all entries
    # is ~0 when one coordinate is noise-free and smooth (and every sample then "jumps")
    sigma = float(np.median(size)) / np.sqrt(P.shape[1])
    typical = float(np.median(np.linalg.norm(D, axis=1)))
    # noise-free data: smooth motion leaves residuals of a fraction of a step where the
    # local median is not the centre value; a jump must exceed ~30 % of a typical step
    sigma = max(sigma, _MIN_SCALE * typical, 1e-300)
    z = size / sigma
    return z > threshold, _local_median(D, before_only=True), sigma


def _repair_flips(P: NDArray[np.float64], threshold: float) -> tuple[NDArray, int]:
    """Negate back the stretches reported as −p; returns (positions, samples negated)."""
    if P.shape[0] < 3:
        return P, 0
    jump, before, sigma = _jumps(P, threshold)
    # a jump is a flip if −p continues the path: −p[j+1] − p[j] is a normal increment
    continued = -P[1:] - P[:-1]
    flip = jump & (np.linalg.norm(continued - before, axis=1) <= threshold * sigma)
    if not flip.any():
        return P, 0
    parity = np.concatenate([[0], np.cumsum(flip) % 2]).astype(bool)
    negate = parity if parity.sum() <= parity.size / 2 else ~parity
    out = P.copy()
    out[negate] *= -1.0
    return out, int(negate.sum())


def _spikes(P: NDArray[np.float64], threshold: float, max_spike: int):
    """Samples to drop as spikes and split points (sample indices starting a new piece)."""
    n = P.shape[0]
    drop = np.zeros(n, dtype=bool)
    splits: list[int] = []
    if n < 3:
        return drop, splits
    jump, _, _ = _jumps(P, threshold)
    events = np.flatnonzero(jump)  # jump between samples j and j + 1
    k = 0
    while k < events.size:
        j = int(events[k])
        if k + 1 < events.size and events[k + 1] - j <= max_spike:
            drop[j + 1 : events[k + 1] + 1] = True
            k += 2
        elif n - 1 - j <= max_spike:  # no return before the end: drop the tail
            drop[j + 1 :] = True
            k += 1
        elif j + 1 <= max_spike and not splits:  # a bad start
            drop[: j + 1] = True
            k += 1
        else:
            splits.append(j + 1)
            k += 1
    return drop, splits
