"""Step 1's ``task_weight`` on the paper's three-link arm (Table 2's protocol).

Runs ``cclearn reproduce arm``'s trial function (its seeds, 50 training and 50 test
trajectories, 100 basis functions, the refined variant) with step 1's ``task_weight`` at
each given value, and prints per constraint the mean and median of NNCE and of the NPPE of
learn α and learn Λ, and how many trials gave exactly the same errors as with τ = 0. The
arm's null space has one dimension, where the term has nothing to choose between.

    python benchmarks/arm_task_weight.py [--trials 12] [--task-weights 0 auto]
"""

from __future__ import annotations

import argparse

import numpy as np

from cclearn.experiments._common import run_trials, trial_seeds
from cclearn.experiments.arm import CONSTRAINTS, arm_trial


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument(
        "--task-weights",
        nargs="+",
        type=lambda text: text if text == "auto" else float(text),
        default=[0.0, "auto"],
    )
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    seeds = trial_seeds(0, args.trials)
    print(f"{'constraint':10s} {'τ':6s} {'error':12s} {'mean':>10s} {'median':>10s}  same as τ=0")
    for constraint in CONSTRAINTS:
        reference = None
        for weight in args.task_weights:
            results = run_trials(
                arm_trial,
                seeds,
                n_jobs=args.jobs,
                desc=f"arm {constraint} τ={weight}",
                progress=False,
                constraint=constraint,
                task_weight=weight,
            )
            errors = {
                "NNCE": [r["refined"]["nnce"] for r in results],
                "learn α NPPE": [r["refined"]["alpha"]["nppe"] for r in results],
                "learn Λ NPPE": [r["refined"]["lambda"]["nppe"] for r in results],
            }
            if weight == 0:
                reference = errors
            for name, values in errors.items():
                same = "-"
                if reference is not None and weight != 0:
                    equal = sum(a == b for a, b in zip(values, reference[name], strict=True))
                    same = f"{equal}/{len(values)}"
                print(
                    f"{constraint:10s} {weight!s:6s} {name:12s} {np.mean(values):10.3g} "
                    f"{np.median(values):10.3g}  {same}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
