"""S and the normals learnt from simulated fingertip recordings, case by case.

``cclearn reproduce surfaces`` cycles its trials through the cases (surface, strokes,
tracker noise level); this runs every case ``--seeds`` times with the same trial function
(:func:`cclearn.experiments.surfaces.surface_trial`) and prints one row per case and fit:

* ``S right``: recordings with S = 1 (a finger on a surface has one constraint);
* ``true°``: median over recordings of the median angle between the learnt constraint and
  the surface's true normals at the samples (S = 1 fits only);
* ``quadric°``, ``plane°``: the same against the normals of the quadric and of the plane
  fitted to the positions (what a user without ground truth sees).

    python benchmarks/surface_recordings.py [--seeds 5] [--jobs 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cclearn.experiments._common import run_trials, trial_seeds
from cclearn.experiments.surfaces import CASES, FITS, surface_trial


def _median(values: list[float]) -> str:
    return f"{np.median(values):8.2f}" if values else "     n/a"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    started = time.perf_counter()
    seeds = trial_seeds(0, args.seeds)
    tasks = [(index, seed) for index in range(len(CASES)) for seed in seeds]
    results = run_trials(surface_trial, tasks, n_jobs=args.jobs, desc="recordings")
    print(
        f"{'surface':8s} {'strokes':7s} {'noise':7s} {'fit':31s} {'S right':>7s}  "
        f"{'S found':16s} {'true°':>8s} {'quadric°':>8s} {'plane°':>8s}"
    )
    for index, (surface, strokes, level) in enumerate(CASES):
        chosen = results[index * len(seeds) : (index + 1) * len(seeds)]
        for label in FITS:
            entries = [r[label] for r in chosen]
            found = [e["n_constraints"] for e in entries]
            angles = {
                key: [e[key] for e in entries if key in e]
                for key in ("true_angle", "quadric_angle", "plane_angle")
            }
            print(
                f"{surface:8s} {strokes:7s} {level:7s} {label:31s} "
                f"{sum(s == 1 for s in found):>3d}/{len(found):<3d}  {str(found):16s} "
                f"{_median(angles['true_angle'])} {_median(angles['quadric_angle'])} "
                f"{_median(angles['plane_angle'])}"
            )
    print(f"total {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
