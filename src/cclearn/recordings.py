"""Real recordings: position trajectories from a CSV file, cleaned and differentiated, and
the constraint learnt from them.

A motion tracker logs positions, not the actions u of the paper. Here the action is the
velocity u = dp/dt, estimated with a Savitzky–Golay differentiator, and a recording made
under a constant constraint with no task part (b = 0, e.g. a fingertip sliding on a
table) gives u = N π: the whole observation lies in the null space, so the constraint
is fitted directly on U (no step 1).

Loading (:func:`load_recording`) does, per file and trajectory:

1. read the time, position (and optional trajectory-id) columns in one streaming pass;
   a row with a missing (empty) or NaN cell in these columns is dropped ("nan");
2. convert the time to seconds (``time_unit``, see :func:`to_seconds`);
3. drop samples whose timestamp repeats an earlier one ("duplicate time") or goes back
   behind it ("time reversal"), and split the trajectory where the spacing exceeds
   ``gap`` times its median ("gap");
4. repair sign flips ("sign flip"): an electromagnetic tracker such as the Trakstar
   cannot tell its two hemispheres apart and may report −p for a stretch of samples.
   A jump (see 5) after which −p continues the path smoothly toggles the sign; samples
   on the minority side are negated back;
5. drop isolated jumps ("spike"): increments are compared with the median of their
   neighbours (window of 7); a residual longer than ``jump_threshold`` (default 30) robust
   scales is a jump, the scale being the median residual length over √d (at least 1 % of
   a typical step, so that noise-free smooth motion has no jumps). A jump followed by
   another within ``max_spike`` samples (or near an end of the trajectory) encloses a
   spike, whose samples are dropped; a jump with no return is a step, and the trajectory
   is split there ("step");
6. estimate velocities with :func:`estimate_velocity`; trajectories with too few samples
   to differentiate are dropped ("too short");
7. drop stationary samples ("stationary"): speed below ``stationary`` times the speed
   noise alone would give, σ_v √d, with σ_v the velocity noise estimated from the data.

What was touched and why is counted in a :class:`CleaningReport`.

Learning (:func:`fit_surface`) chooses the number of constraints S from the noise level
(see there), and :func:`validate_surface` gives the two checks available without ground
truth: the angle to the normal of a plane fitted to the positions, and a held-out NPOE.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._constraints import ConstraintModel
from ._tabular import read_csv_table
from ._validation import (
    check_choice,
    check_matrix,
    check_nonnegative_float,
    check_positive_int,
)

__all__ = [
    "CleaningReport",
    "Recording",
    "SurfaceFit",
    "SurfaceValidation",
    "VelocityEstimate",
    "TIME_UNITS",
    "constraint_angle",
    "estimate_velocity",
    "fit_surface",
    "load_recording",
    "plane_normal",
    "to_seconds",
    "validate_surface",
]

#: Seconds per unit of the time column.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
_NEIGHBOURS = 3  # increments on each side for the local median of the jump test
_MIN_SCALE = 0.01  # floor of the jump test's noise scale, as a share of a typical step


# ----------------------------------------------------------------------- report
@dataclass(frozen=True)
class CleaningReport:
    """How many samples the loader touched, and why.

    Counts are samples (rows), except ``gaps`` and ``steps`` which count splits.
    """

    n_rows: int = 0
    nan: int = 0
    duplicate_time: int = 0
    time_reversal: int = 0
    sign_flip: int = 0
    spike: int = 0
    too_short: int = 0
    stationary: int = 0
    gaps: int = 0
    steps: int = 0
    n_kept: int = 0
    n_trajectories: int = 0
    time_unit: str = "s"
    dt: float = float("nan")
    window: int = 0
    polyorder: int = 0
    position_noise: float = float("nan")
    velocity_noise: float = float("nan")
    speed_threshold: float = float("nan")
    difference_noise: float = float("nan")

    @property
    def dropped(self) -> int:
        """Samples removed (NaN, time faults, spikes, too-short pieces, stationary)."""
        return (
            self.nan
            + self.duplicate_time
            + self.time_reversal
            + self.spike
            + self.too_short
            + self.stationary
        )

    @property
    def touched(self) -> int:
        """Samples dropped or repaired."""
        return self.dropped + self.sign_flip

    def lines(self) -> list[str]:
        """The report as short human-readable lines."""
        reasons = [
            ("missing or NaN value", self.nan, "dropped"),
            ("duplicate timestamp", self.duplicate_time, "dropped"),
            ("timestamp going back", self.time_reversal, "dropped"),
            ("sign flip (tracker hemisphere)", self.sign_flip, "repaired: negated back"),
            ("isolated jump (spike)", self.spike, "dropped"),
            ("piece too short to differentiate", self.too_short, "dropped"),
            ("stationary (speed below threshold)", self.stationary, "dropped"),
        ]
        out = [
            f"read {self.n_rows} rows; kept {self.n_kept} moving samples in "
            f"{self.n_trajectories} trajectory(ies); touched {self.touched} "
            f"({self.dropped} dropped, {self.sign_flip} repaired)"
        ]
        out += [f"  {n:>7}  {reason}: {what}" for reason, n, what in reasons if n]
        if self.gaps or self.steps:
            out.append(
                f"  splits: {self.gaps} at time gaps, {self.steps} at unexplained jumps (steps)"
            )
        out.append(
            f"  time unit {self.time_unit}; dt {self.dt:.4g} s; Savitzky-Golay window "
            f"{self.window} samples, polyorder {self.polyorder}"
        )
        out.append(
            f"  noise: position {self.position_noise:.3g}, velocity {self.velocity_noise:.3g} "
            f"(white-noise model) per coordinate; stationary below speed "
            f"{self.speed_threshold:.3g}; raw differences minus smoothed velocity: rms "
            f"{self.difference_noise:.3g} per coordinate"
        )
        return out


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


# ------------------------------------------------------------------------- time
def to_seconds(values: ArrayLike, time_unit: str = "auto") -> tuple[NDArray[np.float64], str]:
    """Convert a time column to seconds since its first finite value.

    Parameters
    ----------
    values : array-like of shape (n,)
        Raw timestamps (NaN allowed; they stay NaN).
    time_unit : {"auto", "s", "ms", "us", "ns"}, default="auto"
        ``"auto"`` tells nanoseconds (e.g. ROS time) from seconds: the column is in
        nanoseconds if its median positive spacing exceeds 1000 (one sample per 17
        minutes, were it seconds) or its magnitude exceeds 1e12 (after the year 33000,
        were it seconds); otherwise in seconds. Milliseconds and microseconds are never
        guessed: give them explicitly.

    Returns
    -------
    seconds : ndarray of shape (n,)
    unit : str
        The unit used.
    """
    check_choice(time_unit, "time_unit", ("auto", *TIME_UNITS))
    raw = np.array(values, dtype=np.float64).ravel()
    finite = raw[np.isfinite(raw)]
    if finite.size == 0:
        return raw, ("s" if time_unit == "auto" else time_unit)
    unit = time_unit
    if unit == "auto":
        steps = np.diff(finite)
        steps = steps[steps > 0]
        spacing = float(np.median(steps)) if steps.size else 0.0
        unit = "ns" if spacing > 1e3 or float(np.max(np.abs(finite))) > 1e12 else "s"
    # subtract the origin before scaling: large epochs keep their spacing exactly
    return (raw - finite[0]) * TIME_UNITS[unit], unit


# --------------------------------------------------------------- differentiation
@dataclass(frozen=True)
class VelocityEstimate:
    """Result of :func:`estimate_velocity`.

    Attributes
    ----------
    positions : ndarray of shape (n, d)
        Smoothed positions at the sample times.
    velocities : ndarray of shape (n, d)
        Velocities at the sample times.
    dt : float
        Spacing of the uniform grid the filter ran on.
    window : int
        Filter window in samples of that grid.
    position_noise, velocity_noise : float
        Estimated standard deviation of the position noise, and of the noise it leaves in
        each velocity coordinate if white (see :func:`estimate_velocity`).
    difference_noise : float
        Rms per coordinate of raw differences Δp/Δt minus the smoothed velocity (see
        :func:`estimate_velocity`).
    """

    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    dt: float
    window: int
    position_noise: float
    velocity_noise: float
    difference_noise: float
    difference_ss: float = field(default=0.0, repr=False)
    # pooled estimate: Σ residual², its degrees of freedom, velocity noise gain Σc₁²/dt²
    residual_ss: float = field(default=0.0, repr=False)
    residual_dof: float = field(default=0.0, repr=False)
    velocity_gain: float = field(default=0.0, repr=False)


def _window_samples(window: float, dt: float, n: int, polyorder: int) -> int:
    samples = int(round(window / dt)) | 1  # odd
    samples = max(samples, polyorder + 2 + (polyorder % 2))  # > polyorder, odd
    if samples > n:
        samples = n if n % 2 else n - 1
    return samples


def _differentiate(
    times: NDArray[np.float64], P: NDArray[np.float64], window: float, polyorder: int
) -> VelocityEstimate:
    from scipy.interpolate import CubicSpline
    from scipy.signal import savgol_coeffs, savgol_filter

    steps = np.diff(times)
    dt = float(np.median(steps))
    uniform = bool(np.max(np.abs(steps - dt)) <= 1e-6 * dt)
    if uniform:
        grid, G = times, P
    else:
        # resample the (possibly jittered, holed) samples onto a uniform grid
        n_grid = int(round((times[-1] - times[0]) / dt)) + 1
        grid = times[0] + dt * np.arange(n_grid)
        G = CubicSpline(times, P, axis=0)(grid)
    w = _window_samples(window, dt, grid.size, polyorder)
    if w <= polyorder or P.shape[0] < polyorder + 2:
        raise ValueError(
            f"{P.shape[0]} samples are too few for a Savitzky-Golay filter of polyorder "
            f"{polyorder}; need at least {polyorder + 2}."
        )
    smooth = savgol_filter(G, w, polyorder, deriv=0, axis=0, mode="interp")
    velocity = savgol_filter(G, w, polyorder, deriv=1, delta=dt, axis=0, mode="interp")
    if not uniform:
        smooth = CubicSpline(grid, smooth, axis=0)(times)
        velocity = CubicSpline(grid, velocity, axis=0)(times)
    # noise: the residual of an LS smoothing filter has variance σ²(1 − c₀[centre]); the
    # derivative filter passes σ² Σc₁² / dt² of it to each velocity coordinate
    centre = float(savgol_coeffs(w, polyorder)[w // 2])
    gain = float(np.sum(savgol_coeffs(w, polyorder, deriv=1, delta=dt) ** 2))
    residual_ss = float(np.sum((P - smooth) ** 2))
    dof = P.size * max(1.0 - centre, 1e-12)
    sigma_p = float(np.sqrt(residual_ss / dof))
    # raw differences against the smoothed velocity at the midpoints
    raw = np.diff(P, axis=0) / np.diff(times)[:, None]
    difference_ss = float(np.sum((raw - 0.5 * (velocity[1:] + velocity[:-1])) ** 2))
    return VelocityEstimate(
        positions=smooth,
        velocities=velocity,
        dt=dt,
        window=w,
        position_noise=sigma_p,
        velocity_noise=sigma_p * np.sqrt(gain),
        difference_noise=float(np.sqrt(difference_ss / raw.size)),
        difference_ss=difference_ss,
        residual_ss=residual_ss,
        residual_dof=dof,
        velocity_gain=gain,
    )


def estimate_velocity(
    times: ArrayLike, positions: ArrayLike, *, window: float = 0.2, polyorder: int = 3
) -> VelocityEstimate:
    """Velocities of one trajectory by a Savitzky–Golay differentiator.

    The samples are interpolated (cubic spline) onto a uniform grid at their median
    spacing unless already uniform, filtered there with
    ``scipy.signal.savgol_filter(deriv=1, delta=dt)`` and interpolated back to the
    sample times; holes of a few dropped samples are bridged by the spline.

    Defaults: a cubic fitted over ``window`` = 0.2 s (11 samples at 50 Hz). A cubic's
    derivative is exact for motion up to third order over the window, so curvature does
    not bias it, while the 0.2 s window (cut-off near 9 Hz at 50 Hz) passes hand motion
    (≲ 2–3 Hz) and removes most sensor noise above it.

    The noise is estimated from the residual between the raw and the smoothed positions,
    divided by 1 − c₀ (c₀ the centre weight of the smoothing filter, the share of the
    noise the fit keeps), giving σ_p; each velocity coordinate then carries noise of
    standard deviation σ_v = σ_p √(Σ c₁²), c₁ the derivative filter's weights. This
    assumes white noise and motion the cubic follows.

    Parameters
    ----------
    times : array-like of shape (n,)
        Strictly increasing, in seconds.
    positions : array-like of shape (n, d)
    window : float, default=0.2
        Filter length in seconds (rounded to an odd number of samples > polyorder,
        shortened to the trajectory if longer).
    polyorder : int, default=3

    Returns
    -------
    VelocityEstimate
    """
    P = check_matrix(positions, "positions", min_rows=2)
    t = check_matrix(np.asarray(times, dtype=np.float64).reshape(-1, 1), "times")[:, 0]
    if t.size != P.shape[0]:
        raise ValueError(
            f"times must have one entry per row of positions ({P.shape[0]}); got {t.size}."
        )
    if not np.all(np.diff(t) > 0):
        raise ValueError("times must be strictly increasing; sort them or drop duplicates.")
    if check_nonnegative_float(window, "window") == 0:
        raise ValueError("window must be positive (seconds); got 0.")
    polyorder = check_positive_int(polyorder, "polyorder")
    return _differentiate(t, P, float(window), polyorder)


# ------------------------------------------------------------------ glitches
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


# ----------------------------------------------------------------------- loader
def _as_names(value, name: str) -> list[str]:
    if isinstance(value, str):
        value = value.split(",")
    try:
        names = [str(v).strip() for v in value]
    except TypeError:
        raise ValueError(f"{name} must be a sequence of column names; got {value!r}.") from None
    if not names or any(not n for n in names):
        raise ValueError(f"{name} must name at least one column; got {value!r}.")
    return names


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

    See the module docstring for the cleaning steps.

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
    names = _as_names(positions, "positions")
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
        if not path.is_file():
            raise ValueError(f"no such data file: {str(path)!r}.")
        columns = [time, *names] + ([trajectory] if trajectory else [])
        table = read_csv_table(path, columns, empty_as_nan=True)
        counts["n_rows"] += table.shape[0]
        seconds, unit = to_seconds(table[:, 0], time_unit)
        units.add(unit)
        P_all = table[:, 1 : 1 + len(names)]
        ids = table[:, -1] if trajectory else np.zeros(table.shape[0])
        valid = np.isfinite(seconds) & np.isfinite(P_all).all(axis=1) & np.isfinite(ids)
        counts["nan"] += int((~valid).sum())
        seconds, P_all, ids = seconds[valid], P_all[valid], ids[valid]
        labels, first = np.unique(ids, return_index=True)
        for label in labels[np.argsort(first)]:
            rows = ids == label
            t, P = seconds[rows], P_all[rows]
            tag = f"{path.name}:{label:g}" if trajectory else path.name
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
            for a, b in zip(bounds[:-1], bounds[1:], strict=True):
                pieces += _clean_piece(
                    t[a:b], P[a:b], tag, counts, repair_sign_flips, jump_threshold,
                    max_spike, min_samples, window, polyorder,
                )  # fmt: skip

    if not pieces:
        raise ValueError(
            f"no trajectory with at least {min_samples} usable samples remains in "
            f"{', '.join(map(str, paths))} after cleaning."
        )
    residual_ss = sum(p[3].residual_ss for p in pieces)
    dof = sum(p[3].residual_dof for p in pieces)
    sizes = np.array([p[1].size for p in pieces], dtype=np.float64)
    gain = float(np.sum(sizes * [p[3].velocity_gain for p in pieces]) / sizes.sum())
    sigma_p = float(np.sqrt(residual_ss / dof))
    sigma_v = sigma_p * np.sqrt(gain)
    n_differences = sum(p[1].size - 1 for p in pieces) * len(names)
    sigma_d = float(np.sqrt(sum(p[3].difference_ss for p in pieces) / n_differences))
    d = len(names)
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
        velocity_noise=float(sigma_v),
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


def _clean_piece(
    t, P, tag, counts, repair_sign_flips, threshold, max_spike, min_samples, window, polyorder
) -> list[tuple[str, NDArray, NDArray, VelocityEstimate]]:
    """Repair flips, drop spikes, split at steps and differentiate one time-contiguous piece."""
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
        out.append((tag + suffix, tp, Pp, _differentiate(tp, Pp, window, polyorder)))
    return out


# ------------------------------------------------------------------- learning
def plane_normal(positions: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Total-least-squares plane through points: its unit normal, centre and rms distance.

    Parameters
    ----------
    positions : array-like of shape (n, 3) (or (n, d): a hyperplane)

    Returns
    -------
    normal : ndarray of shape (d,)
        The right singular vector of the centred points with the smallest singular value,
        signed so that its largest component is positive.
    centre : ndarray of shape (d,)
    rms : float
        Root-mean-square distance of the points from the plane.
    """
    P = check_matrix(positions, "positions", min_rows=3)
    if P.shape[1] < 2:
        raise ValueError(f"positions must have at least 2 columns; got shape {P.shape}.")
    centre = P.mean(axis=0)
    _, singular, Vt = np.linalg.svd(P - centre, full_matrices=False)
    normal = Vt[-1]
    normal = normal * np.sign(normal[np.argmax(np.abs(normal))])
    rms = float(singular[-1] / np.sqrt(P.shape[0])) if singular.size == P.shape[1] else 0.0
    return normal, centre, rms


def constraint_angle(rows: ArrayLike, normal: ArrayLike) -> float:
    """Angle in degrees between a direction and the span of constraint rows.

    Parameters
    ----------
    rows : array-like of shape (S, d)
        Constraint vectors (any basis of the constraint's row space).
    normal : array-like of shape (d,)

    Returns
    -------
    float
        In [0, 90]; NaN when S = 0 (no constraint was learnt).
    """
    normal = check_matrix(np.asarray(normal, dtype=np.float64).reshape(1, -1), "normal")[0]
    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != normal.size:
        raise ValueError(f"rows must have shape (S, {normal.size}); got {rows.shape}.")
    if rows.shape[0] == 0:
        return float("nan")
    basis = np.linalg.svd(rows, full_matrices=False)[2]
    unit = normal / np.linalg.norm(normal)
    inside = float(np.linalg.norm(basis @ unit))
    outside = float(np.linalg.norm(unit - basis.T @ (basis @ unit)))
    return float(np.degrees(np.arctan2(outside, inside)))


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
    constraint direction still "costs" about that much under eq. ``learn-n-uns`` while a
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
        from ._closed_form import ClosedFormConstraint as estimator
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
    from .metrics import npoe, total_variance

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
