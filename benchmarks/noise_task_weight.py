"""Step 1's ``task_weight`` on the noisy limit-cycle toy (the protocol of Fig. 6, right).

For each noise level and task weight, fits ``ProjectionLearner("state_independent", 16,
task_weight=τ)`` (refined) on the toy's trials
(``cclearn reproduce sweep-noise``'s seeds, 150 training and 150 noise-free test points)
and prints how often S = 1 and the mean and median NPPE and mean NNCE.

    python benchmarks/noise_task_weight.py [--trials 20] [--levels 0 0.02 0.05]
        [--task-weights 0 auto 0.1]
"""

from __future__ import annotations

import argparse

import numpy as np

from cclearn import ProjectionLearner, metrics
from cclearn.experiments._common import projection_errors, split_seed, trial_seeds
from cclearn.systems import make_toy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--levels", type=float, nargs="+", default=[0.0, 0.01, 0.02, 0.05, 0.1])
    parser.add_argument(
        "--task-weights",
        nargs="+",
        type=lambda text: text if text == "auto" else float(text),
        default=[0.0, "auto", 0.1],
    )
    args = parser.parse_args()
    print(f"{'noise':>6s} {'τ':>6s}  S = 1   NPPE mean   NPPE median   NNCE mean")
    for level in args.levels:
        for weight in args.task_weights:
            right, nppe, nnce = 0, [], []
            for seed in trial_seeds(0, args.trials):
                train_seed, test_seed, model_seed = split_seed(seed, 3)
                train = make_toy(150, "limit_cycle", noise=level, random_state=train_seed)
                test = make_toy(
                    150, "limit_cycle", theta=train.info["theta"], random_state=test_seed
                )
                model = ProjectionLearner(
                    "state_independent", 16, task_weight=weight, random_state=model_seed
                ).fit(train.X, train.U)
                right += model.n_constraints_ == 1
                nppe.append(projection_errors(model.predict_projection(test.X), test)["nppe"])
                nnce.append(metrics.nnce(test.U_ns, model.predict_null_space(test.X), test.U))
            print(
                f"{level:6.2f} {weight!s:>6s}  {right:2d}/{args.trials}  {np.mean(nppe):10.3g}"
                f"  {np.median(nppe):12.3g}  {np.mean(nnce):10.3g}",
                flush=True,
            )


if __name__ == "__main__":
    main()
