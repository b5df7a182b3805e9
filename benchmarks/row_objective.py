"""Which objective should Algorithm 1 fit each state-dependent row with?

Run on demand:  python benchmarks/row_objective.py [--seeds 3] [--jobs 2]

``ConstraintModel`` fits each row with ``objective`` (eq. (7) ``learn-n-uns`` is
``"ns"``, the paper's) and decides S with ``rank_objective`` (default ``"combined"``,
eq. (9)).
With two or more free directions step 1's ũ_ns shrinks (the limitations guide), and then
eq. (7) alone barely pins a row that may turn with x (``kind="state_dependent"``, the
default): at each x any row orthogonal to ũ_ns(x) zeroes it. A constant row has to be
orthogonal to ũ_ns(x) at every x at once, which fixes it. So on planes the default kind's
first row lands tilted, leaves task variation behind, and eq. (9) keeps more rows
(``benchmarks/noise_contrast.py --groups grid``).

This benchmark fits, from the same data and seeds, ``objective="ns"``,
``objective="combined"`` (rows fitted with eq. (9) itself) and ``objective="auto"`` (the
default, which chooses between them) on:

* planes (``make_point_on_surface``, 30 trajectories, noise-free) with (Q, S) = (4, 1),
  (5, 2), (7, 3), and with one free direction (S = Q − 1) (3, 2), (5, 4), (7, 6), the
  default kind; NPPE on the training states;
* the three-link arm (50 training and 50 test trajectories, 100 basis functions), each
  constraint; NPPE on the test trajectories.

Prints per case and objective: S per seed, the median NPPE and the seconds per fit.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from joblib import Parallel, delayed

from cclearn import ProjectionLearner
from cclearn.metrics import nppe
from cclearn.systems import make_arm, make_point_on_surface

PLANES = ((4, 1), (5, 2), (7, 3), (3, 2), (5, 4), (7, 6))
N_BASIS = {3: 16, 4: 20, 5: 24, 7: 32}
OBJECTIVES = ("ns", "combined", "auto")


def one(case: str, size, objective: str, seed: int):
    """S, NPPE and seconds of one fit."""
    warnings.simplefilter("ignore")  # the warnings are not what is measured here
    if case == "planes":
        n_action, n_constraints = size
        train = make_point_on_surface(30, n_action, n_constraints=n_constraints,
                                      random_state=seed)  # fmt: skip
        test, n_basis = train, N_BASIS[n_action]
    else:
        train = make_arm(size, n_trajectories=50, random_state=seed)
        test = make_arm(size, n_trajectories=50, random_state=1000 + seed)
        n_basis = 100
    start = time.perf_counter()
    model = ProjectionLearner(n_basis=n_basis, objective=objective, random_state=seed)
    model.fit(train.X, train.U)
    seconds = time.perf_counter() - start
    error = nppe(test.N, model.predict_projection(test.X), test.Pi, test.U)
    return model.n_constraints_, error, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=1, help="fits at once")
    args = parser.parse_args()
    cases = [("planes", size, size[1]) for size in PLANES]
    cases += [("arm", constraint, 2) for constraint in ("xz", "xtheta", "ztheta")]
    blocks = [(case, size, true_s, objective) for case, size, true_s in cases
              for objective in OBJECTIVES]  # fmt: skip
    jobs = [(case, size, objective, seed) for case, size, _, objective in blocks
            for seed in range(args.seeds)]  # fmt: skip
    results = Parallel(n_jobs=args.jobs)(delayed(one)(*job) for job in jobs)
    print("| case | true S | objective | S per seed | NPPE median | NPPE per seed | s per fit |")
    print("|---|---|---|---|---|---|---|")
    for index, (case, size, true_s, objective) in enumerate(blocks):
        block = results[index * args.seeds : (index + 1) * args.seeds]
        found = [s for s, _, _ in block]
        errors = [e for _, e, _ in block]
        label = f"planes, Q = {size[0]}" if case == "planes" else f"arm, {size}"
        print(
            f"| {label} | {true_s} | {objective} | {found} | {np.median(errors):.2g} | "
            + " ".join(f"{e:.2g}" for e in errors)
            + f" | {np.mean([t for _, _, t in block]):.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
