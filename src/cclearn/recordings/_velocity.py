"""Differentiating recorded positions: velocities by a Savitzky–Golay filter, and their noise.

Step 6 of :func:`~cclearn.recordings.load_recording`. A motion tracker logs positions, not
the actions u of the paper; the action is the velocity u = dp/dt, estimated here with
``scipy.signal.savgol_filter`` (:func:`estimate_velocity`). :func:`pool_noise` combines the
noise estimates of several trajectories into one level per coordinate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import check_matrix, check_nonnegative_float, check_positive_int

__all__ = ["VelocityEstimate", "differentiate", "estimate_velocity", "pool_noise"]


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


def differentiate(
    times: NDArray[np.float64], P: NDArray[np.float64], window: float, polyorder: int
) -> VelocityEstimate:
    """:func:`estimate_velocity` on checked input: ``times`` (n,) strictly increasing,
    ``P`` (n, d), ``window`` in seconds."""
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
    return differentiate(t, P, float(window), polyorder)


def pool_noise(estimates: Sequence[VelocityEstimate]) -> tuple[float, float, float]:
    """Noise levels per coordinate pooled over trajectories.

    Parameters
    ----------
    estimates : sequence of VelocityEstimate
        One per trajectory, each over n_k samples of the same d coordinates.

    Returns
    -------
    position_noise : float
        σ_p from the pooled residual sum of squares and degrees of freedom.
    velocity_noise : float
        σ_v = σ_p √g, g the velocity noise gain averaged with weights n_k.
    difference_noise : float
        Rms of raw differences minus the smoothed velocity over all Σ(n_k − 1) d of them.
    """
    residual_ss = sum(e.residual_ss for e in estimates)
    dof = sum(e.residual_dof for e in estimates)
    sizes = np.array([e.positions.shape[0] for e in estimates], dtype=np.float64)
    gain = float(np.sum(sizes * [e.velocity_gain for e in estimates]) / sizes.sum())
    sigma_p = float(np.sqrt(residual_ss / dof))
    sigma_v = sigma_p * np.sqrt(gain)
    d = estimates[0].positions.shape[1]
    n_differences = sum(e.positions.shape[0] - 1 for e in estimates) * d
    sigma_d = float(np.sqrt(sum(e.difference_ss for e in estimates) / n_differences))
    return sigma_p, float(sigma_v), sigma_d
