"""The three-link arm (Table 2's data) with constraint rows by angles or as a field.

Run on demand:  python benchmarks/field_kind_arm.py [--seeds 3]

Fits ``ProjectionLearner(kind, 100)`` (defaults otherwise: refinement "auto") for
``kind="state_dependent"`` (eq. (11)'s angles, the default) and ``"vector_field"`` on
``make_arm(constraint, 50, random_state=seed)`` and prints S and NPPE on
``make_arm(constraint, 50, random_state=seed + 100)`` with the seconds of each fit.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from cclearn import ProjectionLearner, metrics
from cclearn.systems import make_arm

KINDS = ("state_dependent", "vector_field")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    print("| constraint | seed | " + " | ".join(f"{k}: S, NPPE, s" for k in KINDS) + " |")
    print("|---|---|" + "---|" * len(KINDS))
    errors = {kind: [] for kind in KINDS}
    for constraint in ("xz", "xtheta", "ztheta"):
        for seed in range(args.seeds):
            train = make_arm(constraint, n_trajectories=50, random_state=seed)
            test = make_arm(constraint, n_trajectories=50, random_state=seed + 100)
            cells = []
            for kind in KINDS:
                started = time.perf_counter()
                model = ProjectionLearner(kind, 100, random_state=seed).fit(train.X, train.U)
                seconds = time.perf_counter() - started
                error = metrics.nppe(test.N, model.predict_projection(test.X), test.Pi, test.U)
                errors[kind].append(error)
                cells.append(f"{model.n_constraints_}, {error:.3g}, {seconds:.1f}")
            print(f"| {constraint} | {seed} | " + " | ".join(cells) + " |", flush=True)
    for kind in KINDS:
        values = np.array(errors[kind])
        print(
            f"\n{kind}: NPPE median {np.median(values):.3g}, "
            f"range {values.min():.3g}–{values.max():.3g}"
        )


if __name__ == "__main__":
    main()
