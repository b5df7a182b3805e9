"""Step 1's settings against its time and accuracy, on the arm of §4.3.

For each setting of :class:`~cclearn.NullSpaceComponent` tried while building it, the fit
time and the test NNCE (mean, median and worst over seeds) per constraint, on the paper's
protocol (50 training and 50 test trajectories of 50 steps, dt 0.05 s, 100 basis
functions). The default is the first row.

Run on demand (about 10 minutes here):  python benchmarks/step1_tradeoff.py [--seeds 6]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cclearn import NullSpaceComponent, metrics
from cclearn.systems import make_arm

SETTINGS = {
    "defaults (5 folds, growth 1.3, first_rcond 1e-3)": {},
    "3 folds": {"n_folds": 3},
    "8 folds": {"n_folds": 8},
    "growth 1.6 (fewer stages)": {"growth": 1.6},
    "first_rcond 1e-2 (coarser first stage)": {"first_rcond": 1e-2},
    "max_iter 20 per stage": {"max_iter": 20},
    "n_restarts 0 (regression start only)": {"n_restarts": 0},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6)
    args = parser.parse_args()
    rows = []
    for label, options in SETTINGS.items():
        for constraint in ("xz", "xtheta", "ztheta"):
            errors, seconds = [], []
            for seed in range(args.seeds):
                train = make_arm(constraint, 50, random_state=seed)
                test = make_arm(constraint, 50, random_state=1000 + seed)
                started = time.perf_counter()
                model = NullSpaceComponent(100, random_state=seed, **options)
                model.fit(train.X, train.U)
                seconds.append(time.perf_counter() - started)
                errors.append(metrics.nnce(test.U_ns, model.predict(test.X), test.U))
            rows.append(
                [
                    label,
                    constraint,
                    f"{np.median(seconds):.2f}",
                    f"{np.mean(errors):.2e}",
                    f"{np.median(errors):.2e}",
                    f"{np.max(errors):.2e}",
                ]
            )
            print(" | ".join(rows[-1]), flush=True)
    header = ["setting", "constraint", "median s", "NNCE mean", "NNCE median", "NNCE worst"]
    print("\n| " + " | ".join(header) + " |\n|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
