"""S and the normals learnt from simulated fingertip recordings on flat and curved surfaces.

Each case simulates a tracker recording (``cclearn.systems.make_surface_recording``: six
trajectories of 12 s at 50 Hz, white and coloured tracker noise, the finger pressing into and
off the surface, sign flips, dropped samples), writes it to CSV, loads it through
``cclearn.recordings.load_recording`` (cleaning, Savitzky–Golay velocities) and runs
``validate_surface``. One row per surface, strokes, noise level, kind and rule:

* ``S right``: seeds with S = 1 (a finger on a surface has one constraint);
* ``true°``: median over seeds of the median angle between the learnt constraint and the
  surface's true normals at the samples (S = 1 fits only);
* ``quadric°``, ``plane°``: the same against the normals of the quadric and of the plane
  fitted to the positions (what a user without ground truth sees).

    python benchmarks/surface_recordings.py [--seeds 5] [--out FOLDER]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from cclearn import recordings
from cclearn.recordings._surface import _median_angle
from cclearn.systems import RECORDING_STROKES, RECORDING_SURFACES, make_surface_recording

#: tracker settings: the simulator's defaults, and three times their noise
NOISE_LEVELS = {
    "default": {},
    "noisy": {"noise": 0.0015, "coloured_noise": 0.003, "press": 0.003},
}


def run_case(surface, strokes, level, kind, rule, seeds, folder):
    found, true, quadric, plane = [], [], [], []
    for seed in range(seeds):
        data = make_surface_recording(surface, strokes, random_state=seed, **NOISE_LEVELS[level])
        path = data.write_csv(Path(folder) / f"{surface}_{strokes}_{level}_{seed}.csv")
        recording = recordings.load_recording(path, time="time_ns", trajectory="trajectory")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            check = recordings.validate_surface(recording, kind=kind, rule=rule)
        found.append(check.fit.n_constraints)
        if check.fit.n_constraints == 1:
            model = check.fit.model
            true.append(_median_angle(model, recording.X, data.normals(recording.X)))
            quadric.append(check.quadric_angle)
            plane.append(check.angle)
    return found, true, quadric, plane


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--rules", nargs="+", default=["heldout", "noise"])
    parser.add_argument("--levels", nargs="+", default=list(NOISE_LEVELS))
    args = parser.parse_args()
    header = (
        f"{'surface':8s} {'strokes':7s} {'noise':7s} {'kind':17s} {'rule':7s} "
        f"{'S right':>7s}  {'S found':16s} {'true°':>6s} {'quadric°':>8s} {'plane°':>6s} {'s':>4s}"
    )
    print(header)
    with tempfile.TemporaryDirectory() as folder:
        for surface in RECORDING_SURFACES:
            for strokes in RECORDING_STROKES:
                for level in args.levels:
                    for kind in ("state_independent", "state_dependent"):
                        for rule in args.rules:
                            started = time.perf_counter()
                            found, true, quadric, plane = run_case(
                                surface, strokes, level, kind, rule, args.seeds, folder
                            )
                            right = sum(s == 1 for s in found)

                            def median(values):
                                return f"{np.median(values):6.2f}" if values else "   n/a"

                            print(
                                f"{surface:8s} {strokes:7s} {level:7s} {kind:17s} {rule:7s} "
                                f"{right:>3d}/{len(found):<3d}  {str(found):16s} "
                                f"{median(true)} {median(quadric):>8s} {median(plane)} "
                                f"{time.perf_counter() - started:4.0f}",
                                flush=True,
                            )


if __name__ == "__main__":
    main()
