"""Loading a recording: read, clean, differentiate, drop stationary samples.

:func:`load_recording` runs the steps listed in :mod:`cclearn.recordings` through the
modules that do each one (:mod:`._reading`, :mod:`._cleaning`, :mod:`._velocity`), drops
the stationary samples (step 7) and returns a :class:`Recording` with its
:class:`~cclearn.recordings.CleaningReport`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .._validation import check_choice, check_nonnegative_float, check_positive_int
from ._cleaning import clean_trajectory
from ._reading import TIME_UNITS, column_names, read_trajectories
from ._report import CleaningReport
from ._velocity import VelocityEstimate, differentiate, pool_noise

__all__ = ["Recording", "load_recording"]


@dataclass(frozen=True)
class Recording:
    """A cleaned recording.

    Attributes
    ----------
    X : ndarray of shape (n, d)
        Positions (glitches repaired, not smoothed) of the moving samples: the states.
    U : ndarray of shape (n, d)
        Their velocities: the actions.
    trajectory : ndarray of shape (n,)
        Trajectory index of each moving sample (0, 1, …, in file order).
    time : ndarray of shape (n,)
        Seconds since the first sample of the sample's file.
    positions, velocities, times, trajectories : ndarray
        The same for every cleaned sample, stationary ones included.
    moving : ndarray of bool of shape (n_cleaned,)
        Which cleaned samples are in ``X``.
    columns : tuple of str
        Names of the position columns.
    sources : tuple of str
        Per trajectory index, ``"file[:id][:piece]"``.
    report : CleaningReport
    """

    X: NDArray[np.float64]
    U: NDArray[np.float64]
    trajectory: NDArray[np.int64]
    time: NDArray[np.float64]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    times: NDArray[np.float64]
    trajectories: NDArray[np.int64]
    moving: NDArray[np.bool_]
    columns: tuple[str, ...]
    sources: tuple[str, ...]
    report: CleaningReport


def load_recording(
    paths: str | os.PathLike | Sequence[str | os.PathLike],
    positions: Sequence[str] | str = ("x", "y", "z"),
    time: str = "rosbagTimestamp",
    *,
    time_unit: str = "auto",
    trajectory: str | None = None,
    gap: float | None = 5.0,
    window: float = 0.2,
    polyorder: int = 3,
    jump_threshold: float = 30.0,
    max_spike: int = 5,
    repair_sign_flips: bool = True,
    stationary: float = 3.0,
    min_samples: int | None = None,
) -> Recording:
    """Load position trajectories from CSV files, clean them and estimate velocities.

    See :mod:`cclearn.recordings` for the steps.

    Parameters
    ----------
    paths : path or sequence of paths
        CSV files with a header row; each file holds one or more trajectories.
    positions : sequence of str or comma-separated str, default=("x", "y", "z")
        Position columns. A repeated header name means its first occurrence; address a
        later one as ``name.k`` (``x.1`` is the second ``x``) or as ``#k`` (k-th column,
        from 1).
    time : str, default="rosbagTimestamp"
        Time column.
    time_unit : {"auto", "s", "ms", "us", "ns"}, default="auto"
        See :func:`to_seconds`.
    trajectory : str, optional
        Column of trajectory ids: rows with equal id form one trajectory (in file order).
    gap : float or None, default=5.0
        Split a trajectory where the time step exceeds ``gap`` times its median step;
        ``None`` never splits.
    window : float, default=0.2
        Savitzky–Golay window in seconds (see :func:`estimate_velocity`).
    polyorder : int, default=3
    jump_threshold : float, default=30.0
        Robust z-score above which an increment is a jump. Hand motion is heavy-tailed
        in these residuals (on the surface recording in the data folder the largest
        normal ones reach about 16 robust scales, while its glitches exceed 600), hence a
        threshold well above a Gaussian's 5–8.
    max_spike : int, default=5
        Longest run of samples dropped as one spike.
    repair_sign_flips : bool, default=True
        Negate back stretches the tracker reports as −p. Meaningful only in the tracker's
        own frame (the flip is about its origin); turn off for transformed data.
    stationary : float, default=3.0
        Drop samples slower than ``stationary`` × σ_v √d (0 keeps all).
    min_samples : int, optional
        Shortest piece kept; default ``polyorder + 2``.

    Returns
    -------
    Recording

    Raises
    ------
    ValueError
        For a missing file or column, a malformed row (with its line number), bad
        options, or when nothing usable remains.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("paths must name at least one CSV file; got none.")
    names = column_names(positions, "positions")
    if not isinstance(time, str) or not time.strip():
        raise ValueError(f"time must be a column name; got {time!r}.")
    if trajectory is not None and (not isinstance(trajectory, str) or not trajectory.strip()):
        raise ValueError(f"trajectory must be a column name or None; got {trajectory!r}.")
    check_choice(time_unit, "time_unit", ("auto", *TIME_UNITS))
    if gap is not None and check_nonnegative_float(gap, "gap") <= 1:
        raise ValueError(
            f"gap must be above 1 (a multiple of the median step) or None; got {gap}."
        )
    if check_nonnegative_float(window, "window") == 0:
        raise ValueError("window must be positive (seconds); got 0.")
    polyorder = check_positive_int(polyorder, "polyorder")
    if check_nonnegative_float(jump_threshold, "jump_threshold") == 0:
        raise ValueError("jump_threshold must be positive; got 0.")
    max_spike = check_positive_int(max_spike, "max_spike")
    stationary = check_nonnegative_float(stationary, "stationary")
    min_samples = check_positive_int(min_samples, "min_samples", allow_none=True)
    min_samples = max(min_samples or polyorder + 2, polyorder + 2)

    counts = dict.fromkeys(
        ("n_rows", "nan", "duplicate_time", "time_reversal", "sign_flip", "spike",
         "too_short", "gaps", "steps"),
        0,
    )  # fmt: skip
    pieces: list[tuple[str, NDArray, NDArray, VelocityEstimate]] = []
    units: set[str] = set()
    for path in paths:
        unit, trajectories = read_trajectories(path, time, names, trajectory, time_unit, counts)
        units.add(unit)
        for tag, t, P in trajectories:
            pieces += [
                (name, tp, Pp, differentiate(tp, Pp, window, polyorder))
                for name, tp, Pp in clean_trajectory(
                    t, P, tag, counts, gap=gap, repair_sign_flips=repair_sign_flips,
                    jump_threshold=jump_threshold, max_spike=max_spike, min_samples=min_samples,
                )
            ]  # fmt: skip

    if not pieces:
        raise ValueError(
            f"no trajectory with at least {min_samples} usable samples remains in "
            f"{', '.join(map(str, paths))} after cleaning."
        )
    sigma_p, sigma_v, sigma_d = pool_noise([p[3] for p in pieces])
    d = len(names)
    # stationary: slower than `stationary` times the speed noise alone would give
    threshold = stationary * sigma_v * np.sqrt(d)

    times = np.concatenate([p[1] for p in pieces])
    cleaned = np.concatenate([p[2] for p in pieces])
    velocities = np.concatenate([p[3].velocities for p in pieces])
    ids_all = np.repeat(np.arange(len(pieces)), [p[1].size for p in pieces])
    moving = np.linalg.norm(velocities, axis=1) >= threshold
    # renumber the trajectories that keep moving samples 0, 1, ...
    used = np.unique(ids_all[moving])
    if used.size == 0:
        raise ValueError(
            f"every sample is slower than the stationary threshold {threshold:.3g}; "
            "lower `stationary` (0 keeps all samples)."
        )
    renumber = np.full(len(pieces), -1)
    renumber[used] = np.arange(used.size)
    dts = [p[3].dt for p in pieces]
    report = CleaningReport(
        **counts,
        stationary=int((~moving).sum()),
        n_kept=int(moving.sum()),
        n_trajectories=int(used.size),
        time_unit="/".join(sorted(units)),
        dt=float(np.median(dts)),
        window=int(np.median([p[3].window for p in pieces])),
        polyorder=polyorder,
        position_noise=sigma_p,
        velocity_noise=sigma_v,
        speed_threshold=float(threshold),
        difference_noise=sigma_d,
    )
    return Recording(
        X=cleaned[moving],
        U=velocities[moving],
        trajectory=renumber[ids_all[moving]],
        time=times[moving],
        positions=cleaned,
        velocities=velocities,
        times=times,
        trajectories=ids_all,
        moving=moving,
        columns=tuple(names),
        sources=tuple(pieces[i][0] for i in used),
        report=report,
    )
