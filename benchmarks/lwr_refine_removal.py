"""refine_removal on the 7-joint arm: cclearn's learn Λ with and without it, trial by trial.

Run on demand:  python benchmarks/lwr_refine_removal.py [--constraint position_tilt]
    [--trials 4 5 0 1] [--removal 0.01] [--jobs 2]

Runs ``cclearn.experiments.lwr.lwr_trial`` (the trials of ``cclearn reproduce lwr``, seeded
as there: trial k of seed 0) with ``refine_removal`` 0, as published, and μ, and prints per
trial the S chosen and the NPPE of learn Λ, refined.
The default trials of ``position_tilt`` are the first two in which the published run took
a sixth row (4 and 5) and two in which it did not.
"""

from __future__ import annotations

import argparse

from joblib import Parallel, delayed

from cclearn.experiments._common import trial_seeds
from cclearn.experiments.lwr import lwr_trial


def _trial(seed: int, constraint: str, removal: float) -> tuple[int, float]:
    """S and NPPE of cclearn's learn Λ on one trial, its rank search given ``removal``."""
    result = lwr_trial(seed, constraint, refine_removal=removal)["lambda_refined"]
    return int(result["n_constraints"]), float(result["nppe"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--constraint", default="position_tilt")
    parser.add_argument("--trials", type=int, nargs="+", default=[4, 5, 0, 1])
    parser.add_argument("--removal", type=float, default=0.01)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    seeds = trial_seeds(0, max(args.trials) + 1)
    tasks = [(k, mu) for k in args.trials for mu in (0.0, args.removal)]
    results = Parallel(n_jobs=args.jobs)(
        delayed(_trial)(seeds[k], args.constraint, mu) for k, mu in tasks
    )
    found = dict(zip(tasks, results, strict=True))
    mu = f"μ = {args.removal:g}"
    print(f"| trial | S, μ = 0 | NPPE, μ = 0 | S, {mu} | NPPE, {mu} |")
    print("|---|---|---|---|---|")
    for k in args.trials:
        (s0, e0), (s1, e1) = found[(k, 0.0)], found[(k, args.removal)]
        print(f"| {k} | {s0} | {e0:.3g} | {s1} | {e1:.3g} |")


if __name__ == "__main__":
    main()
