"""Simulated tracker recordings of a fingertip sliding on a plane, sphere, cylinder or saddle.

These stand in for the recordings of :mod:`cclearn.recordings` when the truth must be known:
the surface, and so the one constraint n(x)ᵀu = 0 a finger on it obeys (S = 1, b = 0), are
given, and the recording carries what a real tracker adds (white and coloured noise, the
finger pressing a little into and off the surface, sign flips, dropped samples, jittered
timestamps).

Notation and variable names::

    (c₁, c₂)     chart      coordinates of the stroke on the surface's chart, in metres
    p(c)         positions  the surface point of chart point c, placed in the tracker frame
    n(p)         normals    unit surface normal at p: the constraint row A(x) = n(x)ᵀ
    u = ṗ        -          velocity, tangent to the surface: n(p)ᵀ u = 0

Surfaces (radius ``radius``, a patch of half-width ``extent`` of chart coordinates)
--------------------------------------------------------------------------------
* ``"plane"``: p = (c₁, c₂, 0).
* ``"sphere"``: p = R (c₁, c₂, R) / ‖(c₁, c₂, R)‖, a cap of the sphere of radius R about
  the origin; n = p / R.
* ``"cylinder"``: p = (c₁, R sin(c₂/R), R cos(c₂/R)), axis along the first coordinate.
* ``"saddle"``: p = (c₁, c₂, (c₁² − c₂²) / (2R)), principal curvatures ±1/R at the centre.

Each is then rotated by a random rotation and moved to ``origin`` (the tracker frame; the
default lies away from the tracker's origin, as a real tracker's does, so that a sign flip
p → −p is a jump). Strokes are ``"circles"`` (several laps of a circle of random centre,
radius and speed per trajectory) or ``"free"`` (a smooth random path: a sum of slow
sinusoids in the chart).
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._atomic import atomic_output
from .._validation import (
    check_choice,
    check_matrix,
    check_nonnegative_float,
    check_positive_int,
    check_positive_real,
    make_rng,
)

__all__ = [
    "RECORDING_STROKES",
    "RECORDING_SURFACES",
    "SurfaceRecordingData",
    "make_surface_recording",
    "surface_normals",
]

RECORDING_SURFACES = ("plane", "sphere", "cylinder", "saddle")
RECORDING_STROKES = ("circles", "free")


def _chart_to_surface(surface: str, chart: NDArray, radius: float) -> NDArray:
    c1, c2 = chart[:, 0], chart[:, 1]
    if surface == "plane":
        return np.column_stack([c1, c2, np.zeros_like(c1)])
    if surface == "sphere":
        ray = np.column_stack([c1, c2, np.full_like(c1, radius)])
        return radius * ray / np.linalg.norm(ray, axis=1, keepdims=True)
    if surface == "cylinder":
        return np.column_stack([c1, radius * np.sin(c2 / radius), radius * np.cos(c2 / radius)])
    return np.column_stack([c1, c2, (c1**2 - c2**2) / (2.0 * radius)])


def _local_normals(surface: str, local: NDArray, radius: float) -> NDArray:
    # gradients of the implicit forms: ‖p‖ − R, ‖(p₂, p₃)‖ − R, p₃ − (p₁² − p₂²)/(2R)
    if surface == "plane":
        gradient = np.tile([0.0, 0.0, 1.0], (local.shape[0], 1))
    elif surface == "sphere":
        gradient = local.copy()
    elif surface == "cylinder":
        gradient = np.column_stack([np.zeros(local.shape[0]), local[:, 1], local[:, 2]])
    else:
        gradient = np.column_stack(
            [-local[:, 0] / radius, local[:, 1] / radius, np.ones(local.shape[0])]
        )
    return gradient / np.linalg.norm(gradient, axis=1, keepdims=True)


def surface_normals(
    surface: str, positions: ArrayLike, rotation: ArrayLike, origin: ArrayLike, radius: float
) -> NDArray[np.float64]:
    """Unit normals of a simulated surface at (or near) tracker-frame positions.

    Parameters
    ----------
    surface : {"plane", "sphere", "cylinder", "saddle"}
    positions : array-like of shape (n, 3)
        Points in the tracker frame (the gradient of the surface's implicit form is taken
        there; for points within millimetres of the surface that is the normal of the
        nearest surface point to within a fraction of a degree).
    rotation : array-like of shape (3, 3)
        Surface frame to tracker frame.
    origin : array-like of shape (3,)
        Where the surface frame's origin lies in the tracker frame.
    radius : float

    Returns
    -------
    ndarray of shape (n, 3)
        Unit normals, oriented so that the surface's own third axis is positive.
    """
    check_choice(surface, "surface", RECORDING_SURFACES)
    P = check_matrix(positions, "positions")
    R = check_matrix(rotation, "rotation")
    if P.shape[1] != 3 or R.shape != (3, 3):
        raise ValueError(
            f"positions must have 3 columns and rotation shape (3, 3); got {P.shape} and "
            f"{R.shape}."
        )
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    local = (P - o) @ R  # rows are Rᵀ(p − o)
    return _local_normals(surface, local, float(radius)) @ R.T


def _random_rotation(rng: np.random.Generator, max_tilt: float) -> NDArray:
    """A rotation tilting the third axis by up to ``max_tilt`` radians, any heading."""
    tilt = rng.uniform(0.0, max_tilt)
    heading, spin = rng.uniform(0.0, 2.0 * np.pi, size=2)
    axis = np.array([np.cos(heading), np.sin(heading), 0.0])
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    tilt_rotation = np.eye(3) + np.sin(tilt) * K + (1.0 - np.cos(tilt)) * (K @ K)
    c, s = np.cos(spin), np.sin(spin)
    return tilt_rotation @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _stroke(rng: np.random.Generator, strokes: str, t: NDArray, extent: float) -> NDArray:
    """Chart coordinates (n, 2) of one trajectory at times t."""
    if strokes == "circles":
        radius = rng.uniform(0.25, 0.5) * extent
        centre = rng.uniform(-1.0, 1.0, size=2) * (extent - radius)
        rate = rng.uniform(0.5, 1.0) * rng.choice([-1.0, 1.0])  # laps per second
        # the speed drifts like a hand's: a slow modulation of the angular rate
        wobble = rng.uniform(0.1, 0.3)
        phase = rng.uniform(0.0, 2.0 * np.pi)
        angle = phase + 2.0 * np.pi * rate * (t + wobble / 0.7 * np.sin(0.7 * t))
        r = radius * (1.0 + 0.08 * np.sin(0.45 * t + phase))
        return centre + r[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
    n_terms = 4
    frequencies = rng.uniform(0.08, 0.35, size=(n_terms, 2))
    phases = rng.uniform(0.0, 2.0 * np.pi, size=(n_terms, 2))
    weights = 1.0 / np.arange(1, n_terms + 1)
    waves = np.sin(2.0 * np.pi * frequencies[None] * t[:, None, None] + phases[None])
    path = np.einsum("k,nkd->nd", weights, waves) / weights.sum()
    return 0.9 * extent * path


def _coloured(rng: np.random.Generator, n: int, dt: float, sigma: float, tau: float) -> NDArray:
    """AR(1) noise in 3-D, stationary standard deviation ``sigma``, time constant ``tau``."""
    if sigma == 0.0 or n == 0:
        return np.zeros((n, 3))
    rho = np.exp(-dt / tau)
    shocks = rng.normal(0.0, sigma * np.sqrt(1.0 - rho**2), size=(n, 3))
    shocks[0] = rng.normal(0.0, sigma, size=3)
    from scipy.signal import lfilter

    return lfilter([1.0], [1.0, -rho], shocks, axis=0)


@dataclass(frozen=True)
class SurfaceRecordingData:
    """A simulated recording and its ground truth.

    Attributes
    ----------
    time : ndarray of shape (n,)
        Timestamps in nanoseconds (int64), jittered, per trajectory increasing.
    positions : ndarray of shape (n, 3)
        What the tracker reported, NaN where a cell dropped out.
    trajectory : ndarray of shape (n,)
        Trajectory id of each row.
    true_positions : ndarray of shape (n, 3)
        The fingertip on the surface, before pressing, noise and glitches.
    flipped : ndarray of bool of shape (n,)
        Rows reported as −p (a tracker sign flip).
    surface : str
    radius : float
    rotation : ndarray of shape (3, 3)
    origin : ndarray of shape (3,)
    """

    time: NDArray[np.int64]
    positions: NDArray[np.float64]
    trajectory: NDArray[np.int64]
    true_positions: NDArray[np.float64]
    flipped: NDArray[np.bool_]
    surface: str
    radius: float
    rotation: NDArray[np.float64]
    origin: NDArray[np.float64]

    def normals(self, positions: ArrayLike) -> NDArray[np.float64]:
        """True unit normals at positions of shape (n, 3); see :func:`surface_normals`."""
        return surface_normals(self.surface, positions, self.rotation, self.origin, self.radius)

    def write_csv(self, path: str | os.PathLike) -> Path:
        """Write the recording as a tracker CSV (``time_ns,trajectory,x,y,z``), atomically.

        A dropped-out cell is written empty, as a logger that lost it would.
        """
        path = Path(path)

        with atomic_output(path, "w") as handle:
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(["time_ns", "trajectory", "x", "y", "z"])
            for stamp, index, row in zip(self.time, self.trajectory, self.positions, strict=True):
                cells = ["" if np.isnan(v) else repr(float(v)) for v in row]
                writer.writerow([int(stamp), int(index), *cells])
        return path


def make_surface_recording(
    surface: str = "sphere",
    strokes: str = "circles",
    *,
    n_trajectories: int = 6,
    duration: float = 12.0,
    rate: float = 50.0,
    radius: float = 0.25,
    extent: float = 0.15,
    noise: float = 0.0005,
    coloured_noise: float = 0.001,
    press: float = 0.001,
    flips_per_minute: float = 3.0,
    dropout: float = 0.01,
    origin: ArrayLike = (-0.05, -0.38, 0.10),
    max_tilt: float = 0.6,
    random_state=None,
) -> SurfaceRecordingData:
    """Simulate a tracker recording of a fingertip drawing on a surface.

    Parameters
    ----------
    surface : {"sphere", "plane", "cylinder", "saddle"}, default="sphere"
    strokes : {"circles", "free"}, default="circles"
    n_trajectories : int, default=6
    duration : float, default=12.0
        Seconds per trajectory.
    rate : float, default=50.0
        Samples per second (timestamps jitter by 2 % of a step).
    radius : float, default=0.25
        Radius of the sphere and cylinder, curvature radius of the saddle (metres).
    extent : float, default=0.15
        Half-width of the drawn patch in chart coordinates (metres).
    noise : float, default=0.0005
        White tracker noise per coordinate (metres).
    coloured_noise : float, default=0.001
        Slowly varying tracker error per coordinate (AR(1), time constant 0.3 s).
    press : float, default=0.001
        The finger's slow motion into and off the surface (along the normal, AR(1) with a
        time constant of 0.5 s).
    flips_per_minute : float, default=3.0
        Expected sign flips (stretches of 3 to 20 samples reported as −p) per minute.
    dropout : float, default=0.01
        Share of rows lost: half of them removed (a gap in the timestamps), half written
        with one empty cell.
    origin : array-like of shape (3,), default=(-0.05, -0.38, 0.10)
        Centre of the surface's frame in the tracker frame (metres).
    max_tilt : float, default=0.6
        Largest tilt (radians) of the surface's third axis away from the tracker's.
    random_state : None, int, RandomState or Generator

    Returns
    -------
    SurfaceRecordingData
    """
    check_choice(surface, "surface", RECORDING_SURFACES)
    check_choice(strokes, "strokes", RECORDING_STROKES)
    n_trajectories = check_positive_int(n_trajectories, "n_trajectories")
    duration = check_positive_real(duration, "duration")
    rate = check_positive_real(rate, "rate")
    radius = check_positive_real(radius, "radius")
    extent = check_positive_real(extent, "extent")
    if surface in ("sphere", "cylinder") and extent >= radius:
        raise ValueError(
            f"extent must be below radius for a {surface} (the chart covers less than a "
            f"quarter turn); got extent={extent!r}, radius={radius!r}."
        )
    noise = check_nonnegative_float(noise, "noise")
    coloured_noise = check_nonnegative_float(coloured_noise, "coloured_noise")
    press = check_nonnegative_float(press, "press")
    flips_per_minute = check_nonnegative_float(flips_per_minute, "flips_per_minute")
    dropout = check_nonnegative_float(dropout, "dropout")
    if dropout >= 0.5:
        raise ValueError(f"dropout must be below 0.5; got {dropout!r}.")
    max_tilt = check_nonnegative_float(max_tilt, "max_tilt")
    origin = np.asarray(origin, dtype=np.float64).reshape(-1)
    if origin.shape != (3,) or not np.all(np.isfinite(origin)):
        raise ValueError(f"origin must be 3 finite numbers; got {origin!r}.")
    rng = make_rng(random_state, stream="data")
    rotation = _random_rotation(rng, max_tilt)

    dt = 1.0 / rate
    n_steps = int(round(duration * rate))
    times, rows, truth, ids, flips = [], [], [], [], []
    start = 1_500_000_000.0  # seconds, like a ROS timestamp
    for index in range(n_trajectories):
        t = np.arange(n_steps) * dt
        local = _chart_to_surface(surface, _stroke(rng, strokes, t, extent), radius)
        true_p = local @ rotation.T + origin
        normal = _local_normals(surface, local, radius) @ rotation.T
        pressing = _coloured(rng, n_steps, dt, press, 0.5)[:, :1]
        observed = true_p + pressing * normal + _coloured(rng, n_steps, dt, coloured_noise, 0.3)
        observed = observed + rng.normal(0.0, noise, size=observed.shape)
        flipped = np.zeros(n_steps, dtype=bool)
        n_flips = rng.poisson(flips_per_minute * duration / 60.0)
        for begin in rng.integers(5, max(6, n_steps - 25), size=n_flips):
            flipped[begin : begin + rng.integers(3, 21)] = True
        observed[flipped] *= -1.0
        stamps = start + t + rng.normal(0.0, 0.02 * dt, size=n_steps)
        times.append(np.sort(stamps))
        rows.append(observed)
        truth.append(true_p)
        ids.append(np.full(n_steps, index))
        flips.append(flipped)
        start += duration + 2.0
    time = np.round(np.concatenate(times) * 1e9).astype(np.int64)
    positions = np.concatenate(rows)
    true_positions = np.concatenate(truth)
    trajectory = np.concatenate(ids)
    flipped = np.concatenate(flips)
    n = time.size
    lost = rng.random(n) < dropout
    blank = lost & (rng.random(n) < 0.5)
    positions[np.flatnonzero(blank), rng.integers(0, 3, size=int(blank.sum()))] = np.nan
    keep = ~(lost & ~blank)
    keep[0] = True
    return SurfaceRecordingData(
        time=time[keep],
        positions=positions[keep],
        trajectory=trajectory[keep],
        true_positions=true_positions[keep],
        flipped=flipped[keep],
        surface=surface,
        radius=radius,
        rotation=rotation,
        origin=origin,
    )
