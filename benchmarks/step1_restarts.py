"""More random restarts in step 1, screened on fewer samples: accuracy against time.

Run on demand:  python benchmarks/step1_restarts.py [--trials 8]

Fits NullSpaceComponent alone (eq. learn-uns) with the default settings and with more
restarts screened on a smaller random subset (``SCREEN_SAMPLES``), on the arm (50 training
and 50 test trajectories, 100 basis functions, each constraint) and the toy system (150
points, 16 basis functions, each policy), and prints test NNCE (mean, median, max) and the
mean fit time. Seeds follow the experiments: trial k of ``SeedSequence(0)``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cclearn.null_space as null_space
from cclearn import NullSpaceComponent, metrics
from cclearn.experiments._common import split_seed, trial_seeds
from cclearn.systems import SELECTION_MATRICES, TOY_POLICIES, make_arm, make_toy

#: label → (NullSpaceComponent keywords, screening subset size)
SETTINGS = {
    "default (5 restarts, screen on <= 5000)": ({}, 5000),
    "15 restarts, screen on <= 800": ({"n_restarts": 15}, 800),
    "30 restarts, screen on <= 800": ({"n_restarts": 30}, 800),
}


def _problems():
    for constraint in SELECTION_MATRICES:
        yield f"arm {constraint}", lambda s, c=constraint: make_arm(c, 50, random_state=s), 100
    for policy in TOY_POLICIES:
        yield f"toy {policy}", lambda s, p=policy: make_toy(150, p, random_state=s), 16


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=8)
    args = parser.parse_args()
    default_subset = null_space.SCREEN_SAMPLES
    print("| problem | step 1 | mean NNCE | median NNCE | max NNCE | mean fit s |")
    print("|---|---|---|---|---|---|")
    try:
        for name, make, n_basis in _problems():
            for label, (options, subset) in SETTINGS.items():
                null_space.SCREEN_SAMPLES = subset
                errors, seconds = [], []
                for seed in trial_seeds(0, args.trials):
                    train_seed, test_seed, model_seed = split_seed(seed, 3)
                    train = make(train_seed)
                    test = make(test_seed)
                    if name.startswith("toy"):  # the test set shares the training constraint
                        test = make_toy(
                            150, name[4:], theta=train.info["theta"], random_state=test_seed
                        )
                    model = NullSpaceComponent(
                        n_basis,
                        linear_features=name == "toy linear",
                        random_state=model_seed,
                        **options,
                    )
                    start = time.perf_counter()
                    model.fit(train.X, train.U)
                    seconds.append(time.perf_counter() - start)
                    errors.append(metrics.nnce(test.U_ns, model.predict(test.X), test.U))
                e = np.asarray(errors)
                print(
                    f"| {name} | {label} | {e.mean():.3g} | {np.median(e):.3g} | {e.max():.3g} "
                    f"| {np.mean(seconds):.3f} |"
                )
    finally:
        null_space.SCREEN_SAMPLES = default_subset


if __name__ == "__main__":
    main()
