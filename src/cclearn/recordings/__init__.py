"""Real recordings: position trajectories from a CSV file, cleaned and differentiated, and
the constraint learnt from them.

A motion tracker logs positions, not the actions u of the paper. Here the action is the
velocity u = dp/dt, estimated with a Savitzky–Golay differentiator, and a recording made
under a constant constraint with no task part (b = 0, e.g. a fingertip sliding on a
table) gives u = N π: the whole observation lies in the null space, so the constraint
is fitted directly on U (no step 1).

Loading (:func:`load_recording`, in :mod:`._loading`) does, per file and trajectory:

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

Learning (:func:`fit_surface`, in :mod:`._surface`) chooses the number of constraints S
by a held-out rule (a constraint must hold on motion it was not fitted to; see there), and
:func:`validate_surface` gives the checks available without ground truth: the angles to
the normals of a plane and of a quadric fitted to the positions, and a held-out NPOE.

Each private module does one job:

=====================  ============================================================  =====
module                 job                                                            steps
=====================  ============================================================  =====
:mod:`._reading`       CSV columns, time units, trajectory ids                        1–2
:mod:`._cleaning`      time faults, gaps, sign flips, spikes, too-short pieces        3–6
:mod:`._velocity`      Savitzky–Golay differentiation and the noise it leaves         6
:mod:`._loading`       :func:`load_recording`: the steps in order, stationary parts   7
:mod:`._report`        :class:`CleaningReport`
:mod:`._geometry`      planes and quadrics through positions, angles
:mod:`._surface`       :func:`fit_surface`, :func:`validate_surface`
:mod:`._figure`        the 3-D figure of ``cclearn fit-recording --figure``
=====================  ============================================================  =====
"""

from ._geometry import QuadricSurface, constraint_angle, fit_quadric, plane_normal
from ._loading import Recording, load_recording
from ._reading import TIME_UNITS, to_seconds
from ._report import CleaningReport
from ._surface import (
    HELDOUT_SHARE,
    SurfaceFit,
    SurfaceValidation,
    fit_surface,
    heldout_shares,
    validate_surface,
)
from ._velocity import VelocityEstimate, estimate_velocity

__all__ = [
    "HELDOUT_SHARE",
    "CleaningReport",
    "QuadricSurface",
    "Recording",
    "SurfaceFit",
    "SurfaceValidation",
    "VelocityEstimate",
    "TIME_UNITS",
    "constraint_angle",
    "estimate_velocity",
    "fit_quadric",
    "fit_surface",
    "heldout_shares",
    "load_recording",
    "plane_normal",
    "to_seconds",
    "validate_surface",
]
